"""The provenance and output of result rows, for the studies and the benchmark scripts: git
commit, host, device and package versions, JSON lines and a text table.

Nothing here imports jax at module level (`device_info` imports it when called), so a study can
set XLA flags after importing this module and before importing jax.
"""

from __future__ import annotations

import datetime
import importlib.metadata
import json
import os
import pathlib
import platform
import shlex
import sys

from dockgrasp_mjx.provenance import git_sha


def timestamp() -> str:
  """Current UTC time, ISO 8601 with seconds."""
  return datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")


def cpu_model() -> str:
  """The host CPU's model name from /proc/cpuinfo (platform.processor() elsewhere)."""
  try:
    with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as f:
      for line in f:
        if line.lower().startswith("model name"):
          return line.split(":", 1)[1].strip()
  except OSError:
    pass
  return platform.processor() or "unknown"


def cpu_count() -> int:
  """CPU cores this process may run on (sched affinity), else os.cpu_count()."""
  try:
    return len(os.sched_getaffinity(0))
  except (AttributeError, OSError):
    return os.cpu_count() or 1


def dist_version(name: str) -> str | None:
  """The installed version of distribution `name`, None where it is not installed."""
  try:
    return importlib.metadata.version(name)
  except importlib.metadata.PackageNotFoundError:
    return None


def versions() -> dict:
  """Versions of python and the numerical packages (None where a package is not installed)."""
  out = {"python": platform.python_version()}
  for name in ("jax", "jaxlib", "mujoco", "mujoco-mjx", "numpy"):
    out[name] = dist_version(name)
  # The accelerator plugin, if any (jax-cuda12-plugin, jax-cuda13-plugin, ...).
  for dist in importlib.metadata.distributions():
    n = (dist.metadata["Name"] or "").lower()
    if n.startswith("jax-cuda") and n.endswith("plugin"):
      out[n] = dist.version
  return out


def loadavg() -> float | None:
  """The host's 1-minute load average (2 decimals), None where the OS gives none."""
  try:
    return round(os.getloadavg()[0], 2)
  except (AttributeError, OSError):
    return None


def device_info() -> dict:
  """JAX's default device (platform, kind, count) and the host CPU (model, cores). Imports jax."""
  import jax  # deliberately late: callers set XLA_FLAGS first

  dev = jax.devices()[0]
  return {
    "platform": dev.platform,
    "device_kind": dev.device_kind,
    "device_count": jax.device_count(),
    "cpu_model": cpu_model(),
    "cpu_count": cpu_count(),
    "hostname": platform.node(),
    "loadavg_1min": loadavg(),  # other load on the host at the start (shared machines)
  }


def study_command(name: str, argv: list[str]) -> str:
  """The command line that reruns study `name` with `argv`: `dockgrasp study NAME ARGS...`."""
  return shlex.join(["dockgrasp", "study", name, *argv])


def row_head(benchmark: str, dev: dict, command: str) -> dict:
  """Fields every JSON line starts with: benchmark, git sha, UTC time, device, versions, command."""
  return {
    "benchmark": benchmark,
    "git_sha": git_sha(),
    "time": timestamp(),
    "device": dev,
    "versions": versions(),
    "command": command,
  }


def append_jsonl(path: str | os.PathLike, records: list[dict]) -> None:
  """Appends one compact JSON line per record to `path` (creating its folder)."""
  p = pathlib.Path(path)
  p.parent.mkdir(parents=True, exist_ok=True)
  with open(p, "a", encoding="utf-8") as f:
    for r in records:
      f.write(json.dumps(r, sort_keys=False, separators=(",", ":")) + "\n")


def finish(path, rows: list[dict], dev: dict) -> None:
  """Appends the rows to the JSON-lines file and prints the device line every run ends with."""
  append_jsonl(path, rows)
  print(
    f"device: {dev['platform']} {dev['device_kind']} ({dev['cpu_model']}, {dev['cpu_count']} "
    f"cores); appended {len(rows)} lines to {path}"
  )


def format_table(rows: list[dict], columns: list[tuple[str, str, str]]) -> str:
  """Fixed-width text table. columns: (key, header, format spec); None values print as '-'."""
  cells = [[h for _, h, _ in columns]]
  for r in rows:
    line = []
    for key, _, spec in columns:
      v = r.get(key)
      line.append("-" if v is None else format(v, spec))
    cells.append(line)
  widths = [max(len(c[i]) for c in cells) for i in range(len(columns))]
  out = []
  for k, line in enumerate(cells):
    out.append(
      "  ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(line, widths)))
    )
    if k == 0:
      out.append("  ".join("-" * w for w in widths))
  return "\n".join(out)


def eprint(*args) -> None:
  """print to stderr, flushed (progress lines)."""
  print(*args, file=sys.stderr, flush=True)
