"""Where the first minute of `dockgrasp train` goes: each phase from process start to the end of
the first epoch and its evaluation, with an empty compile cache and with the cache it left.

  python benchmarks/startup_profile.py --preset fast                 # GPU: cold, then warm
  python benchmarks/startup_profile.py --preset smoke                # CPU, small
  python benchmarks/startup_profile.py --table benchmarks/results.jsonl --preset fast  # markdown

Each run is a fresh process (`--child`) that does what `dockgrasp train --preset P` does up to
the end of its first epoch's evaluation, in the order of dockgrasp_mjx/run/loop.py `train()`,
through the same public pieces: the CLI's XLA flags, the imports, the preset parsed by tyro and
validated, the devices (`trainer.usable_devices`: the first touch of jax's backend), the scene
check, `trainer.Trainer` (its DockGraspEnv: the MJCF loaded and compiled by MuJoCo, then
`mjx.put_model` / `put_data`), `tr.init`, `tr.epoch.lower(ts).compile()`, the run's logger, the
first epoch and the first evaluation (run/train_eval.py). Every phase ends with `block_until_ready` (or a host value). The
env's parts are timed by wrapping `scene_params.load` and `mjx.put_model` / `put_data` in the
child process (nothing in the package changes); `trainer` is the Trainer's construction without
them. `python_start` is the time from the parent's spawn to the child's first line; `other` what
the phases leave out of `total` (spawn to the end of the first evaluation). After the total the
child also times the evaluation and the epoch once more (compiled; not in the total).

The runs share one compile cache (JAX_COMPILATION_CACHE_DIR, as the CLI keeps it): a fresh
temporary folder unless `--compile-cache DIR`, so the first run is cold and the second finds what
the first left (labels `cold` / `warm` from the entries found before each run). Per phase the
child also sums jax.monitoring's events: programs compiled or loaded, seconds of tracing,
lowering and XLA compilation, persistent-cache hits and misses. One JSON line per run (_common's
row head: git sha, device, versions, command; then config, phases_s, total_s, the events).
"""

from __future__ import annotations

import time

T_ENTER = time.time()  # first line of the process: the end of `python_start`

import argparse  # noqa: E402
import contextlib  # noqa: E402
import json  # noqa: E402
import os  # noqa: E402
import pathlib  # noqa: E402
import shutil  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import _common  # noqa: E402

SPAWN_ENV = "DOCKGRASP_STARTUP_PROFILE_SPAWN"  # the parent's time.time() at the child's spawn

# The phases of the total, in the order of a run, with what each holds (the table's second column).
PHASES = (
  ("python_start", "interpreter start (spawn to the script's first line)"),
  ("import_jax", "`import jax`"),
  ("import_dockgrasp", "dockgrasp_mjx (run.loop, trainer, env), tyro, tqdm"),
  ("config", "preset, tyro parse of TrainConfig, validate"),
  ("backend_init", "`trainer.usable_devices`: the first `jax.devices()` (backend, GPU client)"),
  ("model_scene", "MJCF load + MuJoCo compile of the scene (`scene_params.load`)"),
  ("model_put", "`mjx.put_model` + `mjx.put_data`"),
  ("model_rest", "rest of `DockGraspEnv` / `Sim` construction, scene check"),
  ("trainer", "rest of `Trainer(cfg)`: networks, replay check, jit wrappers"),
  ("state_init", "`tr.init(key)`: networks, optimisers, replay buffers"),
  ("epoch_lower", "`tr.epoch.lower(ts)`: trace + lower the epoch"),
  ("epoch_compile", "`.compile()`: XLA compile (or cache load) of the epoch"),
  ("logger", "run logger (metrics.jsonl, TensorBoard writer)"),
  ("epoch_run", "first epoch, metrics to the host"),
  ("eval_first", "first evaluation: trace + compile + run"),
  ("other", "between the phases"),
)
EXTRAS = (
  ("eval_again", "the evaluation again, compiled (same key)"),
  ("epoch_again", "second epoch, compiled"),
)
EVENTS = {  # jax.monitoring names -> the row's keys (durations summed, others counted)
  "/jax/core/compile/jaxpr_trace_duration": "trace_s",
  "/jax/core/compile/jaxpr_to_mlir_module_duration": "lower_s",
  "/jax/core/compile/backend_compile_duration": "backend_compile_s",
  "/jax/compilation_cache/cache_retrieval_time_sec": "cache_retrieval_s",
  "/jax/compilation_cache/cache_hits": "cache_hits",
  "/jax/compilation_cache/cache_misses": "cache_misses",
}


class Profiler:
  """Exclusive wall time per named phase (a nested phase's time is taken out of its parent's)
  and jax.monitoring's events per innermost phase."""

  def __init__(self, clock=time.perf_counter):
    self.clock = clock
    self.seconds: dict[str, float] = {}
    self.events: dict[str, dict[str, float]] = {}
    self._stack: list[list] = []  # [name, start, seconds of nested phases]

  @contextlib.contextmanager
  def phase(self, name: str):
    frame = [name, self.clock(), 0.0]
    self._stack.append(frame)
    try:
      yield
    finally:
      self._stack.pop()
      spent = self.clock() - frame[1]
      self.seconds[name] = self.seconds.get(name, 0.0) + spent - frame[2]
      if self._stack:
        self._stack[-1][2] += spent

  def wrap(self, owner, attr: str, name: str) -> bool:
    """Replaces owner.attr (a callable) by one timed as phase `name`; False if it is missing."""
    fn = getattr(owner, attr, None)
    if fn is None:
      return False

    def timed(*args, **kwargs):
      with self.phase(name):
        return fn(*args, **kwargs)

    setattr(owner, attr, timed)
    return True

  def _bucket(self) -> dict[str, float]:
    return self.events.setdefault(self._stack[-1][0] if self._stack else "other", {})

  def on_event(self, event: str, **_) -> None:
    key = EVENTS.get(event)
    if key:
      b = self._bucket()
      b[key] = b.get(key, 0) + 1

  def on_duration(self, event: str, duration: float, **_) -> None:
    key = EVENTS.get(event)
    if key:
      b = self._bucket()
      b[key] = b.get(key, 0.0) + duration
      if key == "backend_compile_s":
        b["programs"] = b.get("programs", 0) + 1


# -- the child: one run ---------------------------------------------------------------------------
def child(args) -> int:
  spawn = float(os.environ.get(SPAWN_ENV, T_ENTER))
  load0 = _common.loadavg()
  prof = Profiler()
  prof.seconds["python_start"] = T_ENTER - spawn
  from dockgrasp_mjx import xla_flags  # no jax: what the CLI runs before importing it

  xla_flags.set_cpu_flags()
  xla_flags.set_compile_cache()  # JAX_COMPILATION_CACHE_DIR: the parent's folder
  with prof.phase("import_jax"):
    import jax
  import jax.monitoring

  jax.monitoring.register_event_listener(prof.on_event)
  jax.monitoring.register_event_duration_secs_listener(prof.on_duration)
  with prof.phase("import_dockgrasp"):
    import dataclasses

    import numpy as np
    import tqdm  # noqa: F401 - the loop's progress bar
    import tyro

    from dockgrasp_mjx import config, presets
    from dockgrasp_mjx.agents.sac import trainer as trainer_lib
    from dockgrasp_mjx.physics import scene_params, sim as sim_lib
    from dockgrasp_mjx.run import loop, reporting, train_eval  # noqa: F401
  with prof.phase("config"):
    scale, conditions = presets.resolve(args.preset, args.conditions)
    base = dataclasses.replace(presets.train_preset(scale, conditions), seed=args.seed)
    cfg = tyro.cli(config.TrainConfig, default=base, args=[], prog="dockgrasp train")
    cfg.validate()
  with prof.phase("backend_init"):  # loop.train's choice of devices
    devices = trainer_lib.usable_devices(cfg)
    cfg.validate(len(devices))
    cfg = dataclasses.replace(cfg, num_groups=cfg.num_groups or len(devices))
  with prof.phase("model_rest"):  # the CLI's scene check
    trainer_lib.registry.of(cfg.env).check(cfg.env)
  wrapped = {
    "registry.make": prof.wrap(trainer_lib.registry, "make", "model_rest"),
    "scene_params.load": prof.wrap(scene_params, "load", "model_scene"),
    "mjx.put_model": prof.wrap(sim_lib.mjx, "put_model", "model_put"),
    "mjx.put_data": prof.wrap(sim_lib.mjx, "put_data", "model_put"),
  }
  with prof.phase("trainer"):
    tr = trainer_lib.Trainer(cfg, devices=devices)
    ev = train_eval.TrainingEval(tr)
  with prof.phase("state_init"):
    ts = jax.block_until_ready(tr.init(jax.random.PRNGKey(cfg.seed)))
  with prof.phase("epoch_lower"):
    lowered = tr.epoch.lower(ts)
  with prof.phase("epoch_compile"):
    epoch_fn = lowered.compile()
  run_dir = pathlib.Path(tempfile.mkdtemp(prefix="startup-profile-run-"))
  with prof.phase("logger"):
    logger = reporting.RunLogger(run_dir)
  with prof.phase("epoch_run"):
    ts, m = epoch_fn(ts)
    m = jax.device_get(m)
    jax.block_until_ready(ts)
  with prof.phase("eval_first"):
    epoch = int(np.max(ts.epoch))
    success = float(ev.success(ts, ev.key(epoch)))
    logger.log({"epoch": epoch, "env_steps": int(np.max(ts.env_steps)), "eval_success": success})
  total = time.time() - spawn
  prof.seconds["other"] = total - sum(prof.seconds.values())
  extras = {}
  if not args.no_extras:
    with prof.phase("eval_again"):
      again = float(ev.success(ts, ev.key(epoch)))
    with prof.phase("epoch_again"):
      ts, _ = epoch_fn(ts)
      jax.block_until_ready(ts)
    extras = {k: round(prof.seconds[k], 3) for k, _ in EXTRAS}
    extras["eval_again_success"] = again
  logger.close()
  shutil.rmtree(run_dir, ignore_errors=True)
  dev = _common.device_info()
  dev["loadavg_1min"] = load0  # at the start, not after the run
  report = {
    "device": dev,
    "phases_s": {k: round(prof.seconds.get(k, 0.0), 3) for k, _ in PHASES},
    "total_s": round(total, 3),
    "extras_s": extras,
    "phase_events": {
      k: {e: (round(v, 3) if isinstance(v, float) else v) for e, v in ev.items()}
      for k, ev in prof.events.items()
    },
    "wrapped": wrapped,
    "first_eval_success": success,
    "config": {
      "preset": scale,
      "conditions": conditions,
      "seed": cfg.seed,
      "num_envs": cfg.num_envs,
      "horizon": cfg.env.horizon,
      "updates_per_step": cfg.updates_per_step,
      "batch_size": cfg.sac.batch_size,
      "replay_size": cfg.replay_size,
      "eval_envs": cfg.eval_envs,
      "epoch_env_steps": cfg.epoch_env_steps,
      "devices": len(devices),
      "num_groups": cfg.num_groups,
      "xla_flags": os.environ.get("XLA_FLAGS", ""),
      "persistent_cache_min_compile_time_s": jax.config.jax_persistent_cache_min_compile_time_secs,
    },
  }
  pathlib.Path(args.report).write_text(json.dumps(report))
  return 0


# -- the parent: fresh processes, rows, tables ----------------------------------------------------
def cache_entries(path: pathlib.Path) -> int:
  return sum(1 for p in path.rglob("*") if p.is_file()) if path.is_dir() else 0


def run_child(args, cache: pathlib.Path, report: pathlib.Path) -> tuple[int, float]:
  cmd = [sys.executable, os.path.abspath(__file__), "--child", "--report", str(report)]
  cmd += ["--preset", args.preset, "--seed", str(args.seed)]
  cmd += ["--conditions", args.conditions] if args.conditions else []
  cmd += ["--no-extras"] if args.no_extras else []
  env = {k: v for k, v in os.environ.items() if k != "JAX_ENABLE_COMPILATION_CACHE"}
  env.update(JAX_COMPILATION_CACHE_DIR=str(cache), PYTHONUNBUFFERED="1")
  env[SPAWN_ENV] = repr(time.time())
  t0 = time.time()
  proc = subprocess.Popen(cmd, cwd=_common.REPO, env=env)  # same process group: run.py's kill
  try:
    rc = proc.wait(timeout=args.timeout)
  except subprocess.TimeoutExpired:
    proc.kill()
    proc.wait()
    rc = 124
  return rc, time.time() - t0


def make_row(rep: dict, label: str, index: int, group: str, entries: tuple, wall: float) -> dict:
  row = _common.row_head("startup_profile", rep["device"])
  row["config"] = {
    **rep["config"],
    "cache": label,
    "run": index,
    "group": group,
    "compile_cache_entries_before": entries[0],
    "compile_cache_entries_after": entries[1],
  }
  keep = ("phases_s", "total_s", "extras_s", "first_eval_success", "phase_events", "wrapped")
  return {**row, **{k: rep[k] for k in keep}, "process_wall_s": round(wall, 2)}


def phase_table(rows: list[dict]) -> str:
  """Console table: one line per phase, seconds (and programs compiled) per run."""
  out = []
  for name, _ in (*PHASES, ("total", ""), *EXTRAS):
    line = {"phase": name}
    for r in rows:
      label = r["config"]["cache"]
      if name == "total":
        line[label] = r["total_s"]
      else:
        line[label] = {**r["phases_s"], **r.get("extras_s", {})}.get(name)
      ev = r.get("phase_events", {}).get(name, {})
      line[label + "_p"] = ev.get("programs")
      line[label + "_h"] = ev.get("cache_hits")
    out.append(line)
  cols = [("phase", "phase", "s")]
  for r in rows:
    c = r["config"]["cache"]
    cols += [(c, f"{c} s", ".2f"), (c + "_p", "programs", "d"), (c + "_h", "cache hits", "d")]
  return _common.format_table(out, cols)


def markdown_table(rows: list[dict]) -> str:
  """The docs' table of one group of rows (one column of seconds per run)."""
  labels = [r["config"]["cache"] for r in rows]
  head = "| phase | what | " + " | ".join(f"{x} s" for x in labels) + " |"
  lines = [head, "|" + "---|" * (2 + len(rows))]

  def cells(get):
    return " | ".join("-" if get(r) is None else f"{get(r):.2f}" for r in rows)

  for name, what in PHASES:
    lines.append(f"| `{name}` | {what} | {cells(lambda r, n=name: r['phases_s'].get(n))} |")
  lines.append(
    f"| **total** | spawn to the end of the first evaluation | {cells(lambda r: r['total_s'])} |"
  )
  for name, what in EXTRAS:
    lines.append(
      f"| `{name}` | {what}; not in the total | "
      f"{cells(lambda r, n=name: r.get('extras_s', {}).get(n))} |"
    )
  r0 = rows[0]
  c = r0["config"]
  dev = r0["device"]
  where = (
    f"{dev.get('device_kind')}"
    if dev.get("platform") != "cpu"
    else f"CPU ({dev.get('cpu_model')}, {dev.get('cpu_count')} cores, load {dev.get('loadavg_1min')})"
  )
  lines.append("")
  lines.append(
    f"`--preset {c['preset']}` ({c['num_envs']} envs x {c['horizon']} steps per epoch, "
    f"{c['updates_per_step']} updates per step, {c['eval_envs']} evaluation episodes, "
    f"{c['devices']} XLA device{'s' if c['devices'] > 1 else ''}); {where}; commit "
    f"`{r0['git_sha']}`; {r0['time'][:10]}; jax {r0['versions'].get('jax')}."
  )
  return "\n".join(lines)


def load_group(path: str, preset: str | None, group: str | None) -> list[dict]:
  rows = [json.loads(x) for x in pathlib.Path(path).read_text().splitlines() if x.strip()]
  rows = [r for r in rows if r.get("benchmark") == "startup_profile"]
  if preset:
    rows = [r for r in rows if r["config"]["preset"] == preset]
  if not rows:
    raise SystemExit(
      f"no startup_profile line{f' of --preset {preset}' if preset else ''} in {path}"
    )
  group = group or rows[-1]["config"]["group"]
  return [r for r in rows if r["config"]["group"] == group]


def parent(args) -> int:
  if args.table:
    print(markdown_table(load_group(args.table, args.preset, args.group)))
    return 0
  temp = args.compile_cache is None
  cache = pathlib.Path(args.compile_cache or tempfile.mkdtemp(prefix="startup-profile-cache-"))
  cache.mkdir(parents=True, exist_ok=True)
  scratch = pathlib.Path(tempfile.mkdtemp(prefix="startup-profile-"))
  group = _common.timestamp()
  rows, rc = [], 0
  try:
    for i in range(args.runs):
      before = cache_entries(cache)
      label = "cold" if before == 0 else "warm"
      _common.eprint(f"== run {i + 1}/{args.runs} ({label}, {before} cache entries): {cache}")
      report = scratch / f"run{i}.json"
      rc, wall = run_child(args, cache, report)
      if rc != 0 or not report.exists():
        _common.eprint(f"run {i + 1} failed (exit {rc}{', timed out' if rc == 124 else ''})")
        rc = rc or 1
        break
      row = make_row(
        json.loads(report.read_text()), label, i, group, (before, cache_entries(cache)), wall
      )
      rows.append(row)
      _common.append_jsonl(args.json, [row])  # each run's line at once: a later hang keeps it
  finally:
    shutil.rmtree(scratch, ignore_errors=True)
    if temp:
      shutil.rmtree(cache, ignore_errors=True)
  if rows:
    print(phase_table(rows))
    dev = rows[0]["device"]
    print(
      f"device: {dev['platform']} {dev['device_kind']} ({dev['cpu_model']}, {dev['cpu_count']} "
      f"cores); appended {len(rows)} lines to {args.json}"
    )
  return rc


def build_parser() -> argparse.ArgumentParser:
  p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
  p.add_argument(
    "--preset", default=None, help="training scale (fast on a GPU, smoke / cpu on a CPU)"
  )
  p.add_argument("--conditions", default=None, help="training conditions (default: static)")
  p.add_argument("--seed", type=int, default=0)
  p.add_argument("--runs", type=int, default=2, help="fresh processes on one cache (1st: cold)")
  p.add_argument("--compile-cache", default=None, metavar="DIR", help="default: a fresh temp dir")
  p.add_argument("--timeout", type=float, default=900.0, help="per run, s")
  p.add_argument("--no-extras", action="store_true", help="skip the compiled eval and epoch")
  p.add_argument("--json", default="benchmarks/results.jsonl")
  p.add_argument(
    "--table", metavar="RESULTS", help="print the markdown table of RESULTS' last group"
  )
  p.add_argument("--group", default=None, help="with --table: that group (config.group)")
  p.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
  p.add_argument("--report", help=argparse.SUPPRESS)
  return p


def main(argv: list[str] | None = None) -> int:
  args = build_parser().parse_args(argv)
  if args.child:
    return child(args)
  if not args.table and args.preset is None:
    print("error: --preset is required (fast on a GPU, smoke or cpu on a CPU)", file=sys.stderr)
    return 2
  if args.runs < 1:
    print("error: --runs must be >= 1", file=sys.stderr)
    return 2
  return parent(args)


if __name__ == "__main__":
  sys.exit(main())
