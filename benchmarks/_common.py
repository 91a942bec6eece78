"""Shared helpers of the benchmark scripts: the provenance and output of result rows (git, host,
versions, JSON lines, tables: dockgrasp_mjx/studies/report.py, reached here as _common.NAME), the
script's own command line and compile times.

Nothing here imports jax at module level, so a script can set XLA_FLAGS after importing this
module and before importing jax.
"""

from __future__ import annotations

import pathlib
import sys

from dockgrasp_mjx.studies.report import (  # noqa: F401 - the scripts reach them as _common.NAME
  append_jsonl,
  cpu_count,
  cpu_model,
  device_info,
  eprint,
  finish,
  format_table,
  git_sha,
  loadavg,
  row_head as row_head_with,
  timestamp,
  versions,
)

REPO = pathlib.Path(__file__).resolve().parents[1]


def command() -> str:
  """The benchmark's own command line, repository-relative (`benchmarks/x.py --envs 8 ...`)."""
  script = pathlib.Path(sys.argv[0]).resolve()
  name = str(script.relative_to(REPO)) if script.is_relative_to(REPO) else sys.argv[0]
  return " ".join([name, *sys.argv[1:]])


def row_head(benchmark: str, dev: dict) -> dict:
  """Fields every JSON line starts with (studies.report.row_head), with this script's command."""
  return row_head_with(benchmark, dev, command())


class CompileTimes:
  """Seconds jax spends tracing, lowering and compiling while active (jax.monitoring's duration
  events), summed per stage, with the number of backend compiles (one per program, the small
  eager ops' included):

    with _common.CompileTimes() as ct:
      run()
    ct.summary()  # {"trace_s": ..., "lower_s": ..., "backend_compile_s": ..., "compiles": n}
  """

  EVENTS = {
    "/jax/core/compile/jaxpr_trace_duration": "trace_s",
    "/jax/core/compile/jaxpr_to_mlir_module_duration": "lower_s",
    "/jax/core/compile/backend_compile_duration": "backend_compile_s",
  }

  def __init__(self):
    self.seconds = {v: 0.0 for v in self.EVENTS.values()}
    self.compiles = 0

  def _listen(self, event: str, duration: float, **_) -> None:
    name = self.EVENTS.get(event)
    if name:
      self.seconds[name] += duration
      self.compiles += name == "backend_compile_s"

  def __enter__(self):
    import jax.monitoring

    jax.monitoring.register_event_duration_secs_listener(self._listen)
    return self

  def __exit__(self, *exc):
    import jax.monitoring

    jax.monitoring.unregister_event_duration_listener(self._listen)

  def summary(self) -> dict:
    return {**{k: round(v, 2) for k, v in self.seconds.items()}, "compiles": self.compiles}
