"""`dockgrasp eval`: evaluate trained policies and the scripted controller, report sea motion,
tabulate ablations, tabulate robustness over a grid of scene parameters.

  dockgrasp eval policy --sea-states 0 1 2 --episodes 1000 --md results.md --plot plots/
  dockgrasp eval policy --checkpoint runs/fast --wave-model regular --video policy.mp4
  dockgrasp eval policy --episodes 64 --hull.current-speed 0.5 --hull.buoyancy-samples 24
  dockgrasp eval scripted --scene-params.support-offset-m -0.1 --scene-params.cube-mass-kg 2
  dockgrasp eval scripted --sea-states 0 1 2 --episodes 1000 --json scripted.json
  dockgrasp eval motion --sea-states 0 1 2 --wave-model mbzirc --seconds 60 --json motion.json
  dockgrasp eval table a.json b.json --group static='seed_*' --group waves='member_*' --md t.md
  dockgrasp eval robustness --sea-states 0 1 2 --episodes 256 --json r.json --md r.md --plot r/
  dockgrasp eval robustness --no-policy --grid.parameters cube_mass_kg --grid.cube-mass-kg 0.5 2

The overrides of the task are the env's own config dataclasses: `--waves.*` (config.WaveConfig;
its model and sea state are --wave-model and --sea-states; the mean direction
--waves.mean-direction-rad), `--hull.*` (config.HullConfig: current and its direction
--hull.current-direction-rad, buoyancy points, station keeping), `--solver.*`
(config.SolverConfig) and `--scene-params.*` (config.SceneParamsConfig: support height offset,
cube edge, mass and friction; docs/scene_parameters.md). `eval policy` reads the
policy's policy.json first, so every override left out keeps the policy's training config (and
--help shows it). Older flags (--current, --current-drift-rad, --current-period-s,
--current-random-direction, --buoyancy-samples) are read as their --hull.* fields.

Ctrl-C stops an evaluation within about a second: the conditions already done are printed and
the command exits with 130 (the episodes run in a worker thread, so that a long compiled call does
not hold the signal back; the process then exits at once, leaving that call unfinished).
"""

from __future__ import annotations

import dataclasses
import os
import pathlib
import sys
import threading
import time
from collections.abc import Callable
from typing import Annotated, Any

import tyro

from dockgrasp_mjx import config, resources, xla_flags
from dockgrasp_mjx.evaluation import robustness

PROG = "dockgrasp eval"
SUBCOMMANDS = ("policy", "scripted", "motion", "table", "robustness")
INTERRUPTED = 130  # the shell's code for a command stopped by SIGINT
_WORKERS: list[threading.Event] = []  # run_interruptibly's workers not yet waited for

# Flags of earlier versions (commands recorded in docs/ and PROVENANCE.md files) -> the config
# fields they set.
LEGACY_FLAGS = {
  "--current": "--hull.current-speed",
  "--current-drift-rad": "--hull.current-direction-drift-rad",
  "--current-period-s": "--hull.current-direction-period-s",
  "--current-random-direction": "--hull.current-random-direction",
  "--buoyancy-samples": "--hull.buoyancy-samples",
}


@dataclasses.dataclass(frozen=True)
class Sea(config.WaveConfig):
  """Waves of the dock conditions (config.WaveConfig; the wave model and sea states are --wave-model and --sea-states)."""

  model: tyro.conf.Suppress[str] = "mbzirc"
  sea_state: tyro.conf.Suppress[int] = 0

  @classmethod
  def of(cls, waves: config.WaveConfig) -> Sea:
    return cls(**dataclasses.asdict(waves))

  def wave_config(self) -> config.WaveConfig:
    """The config.WaveConfig these fields make."""
    return config.WaveConfig(
      **{f.name: getattr(self, f.name) for f in dataclasses.fields(config.WaveConfig)}
    )


@dataclasses.dataclass(frozen=True)
class Task:
  """Fields of config.EnvConfig that an evaluation may change (flags without a prefix)."""

  speed_scale: float = config.EnvConfig.speed_scale
  """joint velocity limits x this (1 = the real Oberon7)"""


TaskArg = Annotated[Task, tyro.conf.arg(name="")]
Batch = Annotated[
  int | None, tyro.conf.arg(help_behavior_hint="(default: 16384 on an accelerator, 64 on CPU)")
]


def task_config(base: config.EnvConfig, args: Policy | Scripted | Robustness) -> config.EnvConfig:
  """`base` with the overrides of a subcommand's arguments (its task, waves, hull, solver and
  scene parameters)."""
  sim = dataclasses.replace(
    base.sim,
    waves=args.waves.wave_config(),
    hull=args.hull,
    solver=args.solver,
    scene_params=args.scene_params,
  )
  return dataclasses.replace(base, speed_scale=args.task.speed_scale, sim=sim)


@dataclasses.dataclass(frozen=True)
class Motion:
  """Hold the arm at home on the floating USV and report wave, hull and arm-base motion."""

  sea_states: tuple[int, ...] = (0, 1, 2)
  """WMO sea-state codes"""
  wave_model: str = "mbzirc"
  """mbzirc | regular | spectral"""
  seconds: float = 60.0
  """simulated seconds per environment (statistics after the first 10 s of ramp-in)"""
  envs: int = 4
  """parallel environments per sea state (random wave phase each); statistics are averaged"""
  seed: int = 0
  """seed of the waves"""
  json: pathlib.Path | None = None
  """write the rows as JSON here"""
  waves: Sea = Sea()
  hull: config.HullConfig = config.HullConfig()
  solver: config.SolverConfig = config.SolverConfig()


@dataclasses.dataclass(frozen=True)
class Scripted:
  """Evaluate the privileged scripted controller: static scene (training horizon) and the dock."""

  sea_states: tuple[int, ...] = (0, 1, 2)
  """WMO sea-state codes of the dock scene"""
  wave_model: str = "mbzirc"
  """mbzirc | regular | spectral"""
  episodes: Annotated[
    int | None, tyro.conf.arg(help_behavior_hint="(default: 1000; 0 with --video: the video only)")
  ] = None
  """episodes per condition"""
  seconds: float = 30.0
  """simulated seconds per dock episode"""
  static: bool = True
  """also run the static scene with the training horizon (100 control steps)"""
  batch: Batch = None
  """environments stepped in parallel (on CPU larger batches gain nothing, and XLA:CPU 0.10 was seen to hang at >= 256)"""
  oracle: bool = False
  """also evaluate the privileged oracle on the same episodes (task/oracle.py: the scripted controller timing its grasp on the future waves)"""
  scripted: bool = True
  """evaluate the scripted controller (--no-scripted --oracle: the oracle alone)"""
  seed: int = 0
  """seed of the episodes (cube poses and waves)"""
  json: pathlib.Path | None = None
  """write the rows as JSON here"""
  md: pathlib.Path | None = None
  """write the table as markdown here"""
  video: pathlib.Path | None = None
  """render one dock episode per sea state to this .mp4 or .gif"""
  task: TaskArg = Task()
  waves: Sea = Sea()
  hull: config.HullConfig = config.HullConfig()
  solver: config.SolverConfig = config.SolverConfig()
  scene_params: config.SceneParamsConfig = config.SceneParamsConfig()


@dataclasses.dataclass(frozen=True)
class Policy:
  """Evaluate a trained policy (default: the shipped randomised one, policies/wave_sac_cpu_randomized) across sea states, beside the scripted baseline and the paper's numbers; overrides left out keep the policy's training config."""

  checkpoint: Annotated[
    tuple[pathlib.Path, ...],
    tyro.conf.arg(help_behavior_hint="(default: policies/wave_sac_cpu_randomized)"),
  ] = ()
  """run folders or policy.msgpack files written by `dockgrasp train` (the paper's static-scene policy is policies/static_sac_cpu, the rough-sea one policies/wave_sac_spectral_cpu_3seeds/seed_00); with several, each is a column of the table (named by its folder) on the same episodes"""
  sea_states: tuple[int, ...] = (0, 1, 2)
  """WMO sea-state codes"""
  wave_model: str = "mbzirc"
  """mbzirc | regular | spectral"""
  episodes: int = 1000
  """episodes per sea state"""
  seconds: float = 30.0
  """simulated seconds per episode"""
  baseline: bool = True
  """also evaluate the scripted baseline on the same episodes"""
  oracle: bool = False
  """also evaluate the privileged oracle on the same episodes (task/oracle.py: the scripted controller timing its grasp on the future waves)"""
  oracle_timed: bool = False
  """also evaluate each policy with the oracle's timing (privileged: it hovers above the cube until the oracle's start, then the policy acts), as column NAME_timed"""
  static: bool = False
  """also evaluate the static training scene (100-step episodes)"""
  batch: Batch = None
  """environments stepped in parallel; policies of one network shape run the same episodes side by side in these"""
  seed: int = 0
  """seed of the episodes (cube poses and waves), the same for every agent"""
  json: pathlib.Path | None = None
  """write the rows (full precision), the policies' provenance and the task config as JSON here"""
  csv: pathlib.Path | None = None
  """write the rows as CSV here"""
  md: pathlib.Path | None = None
  """write the table as markdown here"""
  plot: pathlib.Path | None = None
  """folder for distance_vs_time.png and success_vs_sea_state.png"""
  video: pathlib.Path | None = None
  """render one episode per sea state with the policy (.mp4 or .gif)"""
  task: TaskArg = Task()
  waves: Sea = Sea()
  hull: config.HullConfig = config.HullConfig()
  solver: config.SolverConfig = config.SolverConfig()
  scene_params: config.SceneParamsConfig = config.SceneParamsConfig()


@dataclasses.dataclass(frozen=True)
class Table:
  """Ablation table from `dockgrasp eval policy --json` files: agents grouped by name pattern, per condition each group's success per agent, mean +- std over agents, pooled 95% interval."""

  results: tyro.conf.Positional[tuple[pathlib.Path, ...]]
  """JSON files written by `dockgrasp eval policy --json`"""
  group: tyro.conf.UseAppendAction[tuple[str, ...]] = ()
  """NAME=PATTERN, repeatable: agents (table columns of `eval policy`) whose name matches the fnmatch PATTERN, e.g. static='seed_*' waves='member_*' (default: one group per agent)"""
  md: pathlib.Path | None = None
  """also write the table here"""
  plot: pathlib.Path | None = None
  """also plot it here (.png): each group's pooled success and interval per condition"""


@dataclasses.dataclass(frozen=True)
class Robustness:
  """Robustness table: success at each sea state over a grid of scene parameters (support offset, cube edge, mass, friction, wave and current direction), one at a time with the others at the default, for the policies and the scripted baseline on the same episodes; the default cell once, shared (docs/scene_parameters.md#robustness-table)."""

  checkpoint: Annotated[
    tuple[pathlib.Path, ...],
    tyro.conf.arg(help_behavior_hint="(default: policies/wave_sac_cpu_randomized)"),
  ] = ()
  """run folders or policy.msgpack files written by `dockgrasp train`; the first one's training config is the default cell (with the overrides below); policies of one network shape run side by side"""
  policy: bool = True
  """evaluate the policies of --checkpoint (--no-policy: the scripted baseline alone, on config.EnvConfig())"""
  baseline: bool = True
  """also evaluate the scripted baseline on the same episodes"""
  sea_states: tuple[int, ...] = (0, 1, 2)
  """WMO sea-state codes"""
  wave_model: str = "mbzirc"
  """mbzirc | regular | spectral"""
  episodes: int = 256
  """episodes per cell and sea state (the same episodes in every cell, for every agent)"""
  seconds: float = 30.0
  """simulated seconds per episode"""
  batch: Batch = None
  """environments stepped in parallel"""
  seed: int = 0
  """seed of the episodes (cube poses and waves), the same for every cell and agent"""
  json: pathlib.Path | None = None
  """write the rows (parameter, value, sea state, agent, success, interval, episodes, ...), the defaults, the grid and the per-cell cost as JSON here; Ctrl-C writes the cells done to NAME.partial.json beside it instead"""
  md: pathlib.Path | None = None
  """write the tables (one per parameter) as markdown here"""
  plot: pathlib.Path | None = None
  """folder for robustness.png (one panel per parameter)"""
  grid: robustness.Grid = robustness.Grid()
  task: TaskArg = Task()
  waves: Sea = Sea()
  hull: config.HullConfig = config.HullConfig()
  solver: config.SolverConfig = config.SolverConfig()
  scene_params: config.SceneParamsConfig = config.SceneParamsConfig()


# -- helpers ---------------------------------------------------------------------------------------
def default_policy() -> pathlib.Path:
  """The policy `eval policy` evaluates without --checkpoint (resources.DEFAULT_POLICY)."""
  return resources.policy_dir()


def agent_names(paths) -> list[str]:
  """Table names of checkpoints: each one's folder (or its msgpack's folder), with the folder
  above it where two would otherwise share a name (static/member_00, waves/member_00)."""
  dirs = [
    pathlib.Path(p).parent if pathlib.Path(p).suffix == ".msgpack" else pathlib.Path(p)
    for p in paths
  ]
  names = [d.name for d in dirs]
  if len(set(names)) < len(names):
    names = [f"{d.parent.name}/{d.name}" for d in dirs]
  if len(set(names)) < len(names):
    names = [str(d) for d in dirs]
  return names


def error(e: BaseException | str) -> int:
  """Prints one `error: ...` line; returns the exit code 2."""
  msg = str(e.args[0]) if isinstance(e, KeyError) and e.args else str(e)
  print(f"error: {' '.join(msg.split())}", file=sys.stderr)
  return 2


def legacy_flags(argv: list[str]) -> list[str]:
  """argv with the flags of earlier versions (LEGACY_FLAGS) renamed to the config fields they set."""
  out = []
  for a in argv:
    name, eq, value = a.partition("=")
    out.append(LEGACY_FLAGS.get(name, name) + eq + value if name in LEGACY_FLAGS else a)
  return out


def run_interruptibly(fn: Callable[[], Any]) -> Any:
  """fn() in a daemon thread, the main thread waiting in short steps: Ctrl-C raises
  KeyboardInterrupt here within ~0.1 s even while fn is inside a long compiled call (which holds
  Python's signal handling back in the thread that makes it). fn's exception is raised here.

  The wait is on an Event, not Thread.join: a join that Ctrl-C interrupts marks the thread as
  stopped on Python 3.11 while it still runs (and `stop` must know that it does)."""
  box: dict = {}
  finished = threading.Event()

  def target():
    try:
      box["value"] = fn()
    except BaseException as e:  # re-raised in the main thread
      box["error"] = e
    finally:
      finished.set()

  _WORKERS.append(finished)
  threading.Thread(target=target, name="evaluation", daemon=True).start()
  while not finished.wait(0.1):
    pass
  _WORKERS.remove(finished)
  if "error" in box:
    raise box["error"]
  return box["value"]


def stop(code: int) -> int:
  """After Ctrl-C: exits the process at once with `code` (os._exit, output flushed) while an
  abandoned worker of run_interruptibly still runs, since XLA, in the middle of a call, aborts the
  process at interpreter shutdown; returns `code` where no worker is left."""
  if any(not finished.is_set() for finished in _WORKERS):
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)
  return code


def _interrupted(rows: list[dict], total: int, names: list[str], lift_m: float) -> int:
  from dockgrasp_mjx.evaluation import tables

  order = {n: i for i, n in enumerate(names)}
  rows = sorted(rows, key=lambda r: order.get(r.get("agent"), 0))
  if rows:
    print(tables.console_table(rows, lift_m=lift_m))
  print(
    f"interrupted: {len(rows)} of {total} conditions (agent x condition) done"
    + (", shown above" if rows else "")
    + "; nothing written",
    file=sys.stderr,
  )
  return INTERRUPTED


def _write_json(path: pathlib.Path, obj) -> None:
  from dockgrasp_mjx.run import checkpoints

  checkpoints.write_json(path, obj)


def _write_md(path: pathlib.Path, text: str) -> None:
  path.parent.mkdir(parents=True, exist_ok=True)
  path.write_text(text)


def _eval_spec(env: config.EnvConfig, args, static: bool = False, episodes: int | None = None):
  """The validated EvalSpec of an `eval` subcommand's conditions (sea states, wave model,
  episodes, length, seed, batch) on `env`."""
  from dockgrasp_mjx.evaluation import evaluate as ev

  spec = ev.EvalSpec(
    env=env,
    sea_states=tuple(args.sea_states),
    wave_model=args.wave_model,
    episodes=args.episodes if episodes is None else episodes,
    seconds=args.seconds,
    seed=args.seed,
    static=static,
    batch=args.batch,
  )
  spec.validate()
  return spec


def _check_video(path: pathlib.Path | None) -> None:
  if path is not None and path.suffix.lower() not in (".mp4", ".gif"):
    raise ValueError(f"--video must end in .mp4 or .gif, got {path.name}")


def _video(label: str, spec, policy, path: pathlib.Path, params=None) -> int:
  """One episode per sea state rendered to `path` (Ctrl-C: exit 130 at once)."""
  from dockgrasp_mjx.evaluation import rollouts, video

  cfgs = [
    (
      f"{label}, {spec.wave_model} sea state {ss}",
      rollouts.sea_state_env(spec.env, ss, spec.wave_model, spec.seconds),
    )
    for ss in spec.sea_states
  ]
  try:
    out = run_interruptibly(
      lambda: video.policy_video(cfgs, policy, path, seed=spec.seed, params=params)
    )
  except KeyboardInterrupt:
    print(f"interrupted: no video written to {path}", file=sys.stderr)
    return stop(INTERRUPTED)
  print(f"wrote {out}")
  return 0


# -- subcommands -----------------------------------------------------------------------------------
def run_motion(args: Motion) -> int:
  from tqdm import tqdm

  from dockgrasp_mjx.evaluation import motion, tables

  base = config.SimConfig(
    scene="dock", waves=args.waves.wave_config(), hull=args.hull, solver=args.solver
  )
  rows: list[dict] = []
  bar = tqdm(total=len(args.sea_states), desc="sea states", unit="ss")
  t0 = time.time()
  try:
    base.validate()
    run_interruptibly(
      lambda: motion.report(
        args.sea_states,
        args.wave_model,
        args.seconds,
        args.envs,
        args.seed,
        progress=lambda r: (rows.append(r), bar.update(1)),
        base=base,
      )
    )
  except ValueError as e:
    bar.close()
    return error(e)
  except KeyboardInterrupt:
    bar.close()
    if rows:
      print(tables.motion_table(rows))
    print(
      f"interrupted: {len(rows)} of {len(args.sea_states)} sea states done; nothing written",
      file=sys.stderr,
    )
    return stop(INTERRUPTED)
  bar.close()
  print(tables.motion_table(rows))
  print(f"({args.envs} envs x {args.seconds:.0f} s per sea state, {time.time() - t0:.1f} s wall)")
  if args.json is not None:
    _write_json(args.json, {"rows": rows, "keys": list(motion.KEYS)})
    print(f"wrote {args.json}")
  return 0


def run_scripted(args: Scripted) -> int:
  from dockgrasp_mjx.evaluation import evaluate as ev
  from dockgrasp_mjx.task import oracle, scripted

  episodes = args.episodes if args.episodes is not None else (0 if args.video else 1000)
  try:
    if episodes < 0 or (episodes == 0 and args.video is None):
      raise ValueError(f"--episodes must be >= 1, got {episodes}")
    if not args.scripted and not args.oracle and episodes > 0:
      raise ValueError("nothing to evaluate: --no-scripted needs --oracle (the oracle alone)")
    _check_video(args.video)
    base = task_config(config.EnvConfig(), args)
    spec = _eval_spec(base, args, static=args.static, episodes=max(episodes, 1))
  except ValueError as e:
    return error(e)
  if episodes > 0:
    agents = [ev.Agent("scripted", scripted.policy())] if args.scripted else []
    if args.oracle:
      agents.append(ev.Agent("oracle", oracle.policy()))
    code, _ = _evaluate_and_report(spec, agents, args)
    if code:
      return code
  if args.video is not None:
    return _video("scripted", spec, scripted.policy(), args.video)
  return 0


def _evaluate_and_report(spec, agents, args, provenance: dict | None = None, note: str = ""):
  """Runs `evaluate` (Ctrl-C: prints the conditions done), prints the console table (and `note`
  beside the wall time) and writes --json (rows, `provenance`'s items, device, wall time, seed,
  task config), --md and --csv if asked. Returns (exit code, Result or None)."""
  import jax
  from tqdm import tqdm

  from dockgrasp_mjx.evaluation import evaluate as ev, tables

  done: list[dict] = []
  bar = tqdm(total=spec.episodes * spec.n_conditions * len(agents), desc="episodes", unit="ep")

  def report(rows: list[dict]) -> None:  # the first numbers as soon as a condition is done
    done.extend(rows)
    for r in rows:
      lo, hi = r["success_ci95"]
      bar.write(
        f"{tables.condition_label(r)}, {r.get('agent', '')}: success at the end "
        f"{r['success_rate']:.3f} [{lo:.3f}, {hi:.3f}] of {r['episodes']}"
      )

  try:
    result = run_interruptibly(lambda: ev.evaluate(spec, agents, bar.update, on_condition=report))
  except KeyboardInterrupt:
    bar.close()
    names = [a.name for a in agents]
    total = spec.n_conditions * len(agents)
    return stop(_interrupted(done, total, names, spec.env.reward.success_lift_m)), None
  except ValueError as e:
    bar.close()
    return error(e), None
  bar.close()
  device = jax.devices()[0]
  print(tables.console_table(result.rows, lift_m=spec.env.reward.success_lift_m))
  print(f"({result.wall_s:.1f} s wall on {device.platform}{note})")
  if args.json is not None:
    _write_json(
      args.json,
      {
        "rows": result.rows,
        **(provenance or {}),
        "device": str(device),
        "wall_s": result.wall_s,
        "eval_seed": spec.seed,
        "env": dataclasses.asdict(spec.env),
      },
    )
    print(f"wrote {args.json}")
  if args.md is not None:
    _write_md(args.md, tables.comparison_table(result.rows) + "\n")
  if getattr(args, "csv", None) is not None:
    tables.write_csv(args.csv, result.rows)
  return 0, result


def _policy_base(argv: list[str]) -> tuple[list[pathlib.Path], config.EnvConfig | None]:
  """The checkpoints of `eval policy` (first pass over argv) and the first one's training task
  config (None if its policy.json has none)."""
  import argparse

  from dockgrasp_mjx.run import checkpoints

  p = argparse.ArgumentParser(add_help=False)
  p.add_argument("--checkpoint", nargs="*", type=pathlib.Path, default=[])
  known, _ = p.parse_known_args(argv)
  paths = list(known.checkpoint) or [default_policy()]
  meta = checkpoints.policy_meta(paths[0])
  return paths, (config.from_dict(config.EnvConfig, meta["env"]) if "env" in meta else None)


def policy_default(base: config.EnvConfig | None, cls: type = Policy):
  """`eval policy`'s (or `cls`'s: Robustness) defaults: the overrides at the values of the
  training config `base`, except the buoyancy points: those of the evaluated wave model
  (config.BUOYANCY_SAMPLES) unless --hull.buoyancy-samples is given, since they are the physics
  of the sea evaluated, not of the policy (configs stored before the wave models had their own
  default hold the then-default 2), and the wave direction: fixed at the training config's mean
  direction unless --waves.random-direction is given (a run trained with a random direction per
  episode is evaluated in the stated condition, as the robustness table's wave-direction cells
  need)."""
  if base is None:
    return cls()
  return cls(
    task=Task(speed_scale=base.speed_scale),
    waves=dataclasses.replace(Sea.of(base.sim.waves), random_direction=False),
    hull=dataclasses.replace(base.sim.hull, buoyancy_samples=None),
    solver=base.sim.solver,
    scene_params=base.sim.scene_params,
  )


def _load_policies(paths, base: config.EnvConfig | None):
  """(the first policy's training config, [(nets, params, meta)] of every path); `base`: that
  config if already read (None: read here)."""
  from dockgrasp_mjx.run import checkpoints
  from dockgrasp_mjx.task.env import ACTION_SIZE, OBS_SIZE, observation_size

  if base is None:
    first = checkpoints.policy_meta(paths[0])  # the task (and observation variant) of the run
    base = config.from_dict(config.EnvConfig, first["env"]) if "env" in first else None
  obs_size = observation_size(base) if base is not None else OBS_SIZE
  loaded = [checkpoints.load_policy(p, obs_size, ACTION_SIZE) for p in paths]
  if base is None:
    raise ValueError(
      f"{paths[0]}: its policy.json has no 'env' (the task it was trained on); export the "
      "policy again with this version of dockgrasp_mjx"
    )
  return base, loaded


def _trained_agents(paths, loaded) -> tuple[list, dict]:
  """One evaluate.Agent per loaded policy (named "policy" if alone, else by agent_names) and the
  provenance items of the JSON (policy, policy_meta, policies)."""
  from dockgrasp_mjx.evaluation import evaluate as ev, policies

  fns = {}  # one policy function per network shape: params are jit arguments, so policies of
  agents = []  # the same shape share one compiled rollout and run side by side
  for name, (nets, prm, m) in zip(["policy"] if len(paths) == 1 else agent_names(paths), loaded):
    shape = (tuple(m["actor_hidden"]), m["normalize_obs"])
    fns.setdefault(shape, policies.actor_policy(nets))
    agents.append(ev.Agent(name, fns[shape], prm))
  keep = ("command", "git_sha", "env_steps", "grad_steps", "train_summary", "sweep_member")
  meta = loaded[0][2]
  provenance = {
    "policy": str(paths[0]),
    "policy_meta": {k: meta.get(k) for k in keep},
    "policies": {
      a.name: {"path": str(p), **{k: m.get(k) for k in keep}}
      for a, p, (_, _, m) in zip(agents, paths, loaded)
    },
  }
  return agents, provenance


def run_policy(args: Policy, base: config.EnvConfig | None = None) -> int:
  """`eval policy`; `base`: the training config of the first checkpoint (read again if None)."""
  from dockgrasp_mjx.evaluation import evaluate as ev, plots, rollouts
  from dockgrasp_mjx.task import oracle, scripted

  paths = list(args.checkpoint) or [default_policy()]
  try:
    _check_video(args.video)
    base, loaded = _load_policies(paths, base)
    env = task_config(base, args)
    spec = _eval_spec(env, args, static=args.static)
  except (ValueError, FileNotFoundError, KeyError) as e:
    return error(e)
  trained, provenance = _trained_agents(paths, loaded)
  agents = list(trained)
  if args.baseline:
    agents.append(ev.Agent("scripted", scripted.policy()))
  if args.oracle:
    agents.append(ev.Agent("oracle", oracle.policy()))
  if args.oracle_timed:
    agents += [ev.Agent(f"{a.name}_timed", oracle.timed(a.policy), a.params) for a in trained]
  code, result = _evaluate_and_report(spec, agents, args, provenance, f"; policy {paths[0]}")
  if code:
    return code
  if args.plot is not None:
    curves = {
      f"sea state {ss}": ep.distance[:8] for ss, ep in result.episodes[trained[0].name].items()
    }
    plots.plot_distance_vs_time(
      curves,
      env.ctrl_dt,
      args.plot / "distance_vs_time.png",
      title=f"policy, {args.wave_model} waves: gripper-cube distance",
    )
    series = {
      a.name: [r for r in result.rows if r["agent"] == a.name and r["scene"] == "dock"]
      for a in agents
    }
    paper = rollouts.PAPER_SUCCESS if args.wave_model in rollouts.PAPER_WAVE_MODELS else None
    plots.plot_success_vs_sea_state(
      series,
      args.plot / "success_vs_sea_state.png",
      paper,
      title=f"{args.wave_model} waves, {args.episodes} episodes",
    )
  if args.video is not None:
    return _video("policy", spec, trained[0].policy, args.video, params=trained[0].params)
  return 0


def _check_output(flag: str, path: pathlib.Path | None, suffix: str) -> None:
  if path is not None and path.suffix.lower() != suffix:
    raise ValueError(f"{flag} must end in {suffix}, got {path.name}")


def partial_path(path: pathlib.Path) -> pathlib.Path:
  """Where an interrupted `eval robustness --json PATH` writes its cells done: NAME.partial.json."""
  return path.with_name(path.stem + ".partial" + path.suffix)


def run_robustness(args: Robustness, base: config.EnvConfig | None = None) -> int:
  """`eval robustness`; `base`: the training config of the first checkpoint (read again if None)."""
  import jax
  from tqdm import tqdm

  from dockgrasp_mjx.evaluation import evaluate as ev, plots, rollouts, tables
  from dockgrasp_mjx.task import scripted

  paths = (list(args.checkpoint) or [default_policy()]) if args.policy else []
  try:
    if not args.policy and not args.baseline:
      raise ValueError("nothing to evaluate: give --policy (the default) and/or --baseline")
    if args.checkpoint and not args.policy:
      raise ValueError("--checkpoint with --no-policy: leave out one of them")
    _check_output("--json", args.json, ".json")
    _check_output("--md", args.md, ".md")
    trained, provenance = [], {}
    if paths:
      base, loaded = _load_policies(paths, base)
      trained, provenance = _trained_agents(paths, loaded)
    else:
      base = config.EnvConfig()
    env = task_config(base, args)
    spec = _eval_spec(env, args)
    cells = robustness.grid_cells(env, args.grid)
    robustness.check_cells(spec, cells)  # every cell's scene before anything compiles
  except (ValueError, FileNotFoundError, KeyError) as e:
    return error(e)
  agents = trained + ([ev.Agent("scripted", scripted.policy())] if args.baseline else [])
  names = [a.name for a in agents]
  n_ss = len(spec.sea_states)
  per_agent = len(cells) * n_ss * spec.episodes
  steps = rollouts.sea_state_env(env, spec.sea_states[0], spec.wave_model, spec.seconds).horizon
  compiles = robustness.expected_compiles(cells, spec, agents)
  print(
    f"robustness: {len(cells)} cells (the default once + {len(cells) - 1}) x {n_ss} sea states x "
    f"{spec.episodes} episodes = {per_agent} episodes of {steps} control steps per agent; "
    f"{len(agents)} agents ({', '.join(names)}): {per_agent * len(agents)} episodes, all cells "
    f"in the same batches; {compiles} rollout compiles (one per side-by-side group)"
  )
  done: list[tuple[list[dict], dict]] = []  # (rows, cost) per cell done, appended whole
  bar = tqdm(total=per_agent * len(agents), desc="episodes", unit="ep")

  def on_cell(cell, rows, entry):
    done.append((rows, entry))
    for r in rows:
      lo, hi = r["success_ci95"]
      bar.write(
        f"{cell.label}, {r['wave_model']} {r['sea_state']}, {r['agent']}: "
        f"{r['success_rate']:.3f} [{lo:.3f}, {hi:.3f}] of {r['episodes']}"
      )

  def payload(rows, cell_info, complete: bool) -> dict:
    device = jax.devices()[0]
    return {
      "rows": rows,
      "complete": complete,
      "cells_done": len(cell_info),
      "cells_total": len(cells),
      "defaults": robustness.defaults(env, args.grid),
      "grid": dataclasses.asdict(args.grid),
      "cells": cell_info,
      **provenance,
      "agents": names,
      "device": str(device),
      "eval_seed": spec.seed,
      "env": dataclasses.asdict(env),
    }

  cache = rollouts.RolloutCache()
  try:
    result = run_interruptibly(
      lambda: robustness.run(
        spec, args.grid, agents, cache=cache, on_cell=on_cell, cells=cells, progress=bar.update
      )
    )
  except KeyboardInterrupt:
    bar.close()
    snapshot = list(done)  # the worker may still be adding
    rows = [r for cell_rows, _ in snapshot for r in cell_rows]
    info = [entry for _, entry in snapshot]
    if rows:
      print(tables.robustness_tables(rows, robustness.defaults(env, args.grid)))
    msg = f"interrupted: {len(info)} of {len(cells)} cells done" + (", shown above" if rows else "")
    if rows and args.json is not None:
      out = partial_path(args.json)
      _write_json(out, payload(rows, info, complete=False))
      msg += f'; wrote them to {out} ("complete": false); --json, --md and --plot not written'
    else:
      msg += "; nothing written"
    print(msg, file=sys.stderr)
    return stop(INTERRUPTED)
  except ValueError as e:
    bar.close()
    return error(e)
  bar.close()
  md = tables.robustness_tables(result.rows, result.defaults)
  print(md)
  print(
    f"({result.wall_s:.1f} s wall on {jax.devices()[0].platform}; {len(cache)} rollouts compiled "
    f"for {len(cells)} cells)"
  )
  if args.json is not None:
    obj = payload(result.rows, result.cells, complete=True)
    obj["wall_s"] = result.wall_s
    _write_json(args.json, obj)
    print(f"wrote {args.json}")
  if args.md is not None:
    _write_md(args.md, md)
    print(f"wrote {args.md}")
  if args.plot is not None:
    try:
      png = plots.plot_robustness(
        result.rows,
        result.defaults,
        args.plot / "robustness.png",
        title=f"{args.wave_model} waves, {spec.episodes} episodes per cell",
      )
    except ValueError as e:
      return error(e)
    print(f"wrote {png}")
  return 0


def run_table(args: Table) -> int:
  import json

  from dockgrasp_mjx.evaluation import tables

  rows = []
  try:
    if not args.results:
      raise ValueError("give at least one JSON file written by `dockgrasp eval policy --json`")
    for path in args.results:
      if not path.is_file():
        raise FileNotFoundError(
          f"{path}: no such file (write one with `dockgrasp eval policy --json`)"
        )
      data = json.loads(path.read_text())
      if not isinstance(data, dict) or "rows" not in data:
        raise ValueError(f"{path}: not a `dockgrasp eval policy --json` file (no 'rows')")
      # Name each agent by its checkpoint's path where the file records it, so that two files'
      # agents from folders named alike (two sets' seed_00) stay apart in one condition.
      paths = {a: str(p.get("path", a)) for a, p in (data.get("policies") or {}).items()}
      rows += [{**r, "agent": paths.get(r["agent"], r["agent"])} for r in data["rows"]]
    groups = (
      tables.parse_groups(list(args.group))
      if args.group
      else {a: a for a in dict.fromkeys(r["agent"] for r in rows)}
    )
    body = tables.table_rows(rows, groups)
    table = tables.markdown_table(body, list(groups))
  except (ValueError, FileNotFoundError, KeyError, json.JSONDecodeError) as e:
    return error(e)
  print(table)
  if args.md is not None:
    _write_md(args.md, table)
  if args.plot is not None:
    from dockgrasp_mjx.evaluation import plots

    png = plots.plot_ablation(body, args.plot, names=list(groups))
    print(f"plot: {png}")
  return 0


def parse(commands, argv: list[str]):
  """tyro.cli over the subcommands; a parse error is printed as one `error: ...` line (tyro's
  box folded, with the flags it suggests) and raises SystemExit(2); --help exits with 0."""
  import contextlib
  import io

  captured = io.StringIO()
  try:
    with contextlib.redirect_stderr(captured):
      cmd = tyro.cli(
        commands, args=argv, prog=PROG, description=__doc__.split("\n\n")[0].replace("\n", " ")
      )
  except SystemExit as e:
    if e.code not in (0, None):
      sub = argv[0] if argv and argv[0] in SUBCOMMANDS else ""
      print(tyro_error_line(captured.getvalue(), f"{PROG} {sub}".strip()), file=sys.stderr)
      raise SystemExit(2) from None
    sys.stderr.write(captured.getvalue())
    raise
  sys.stderr.write(captured.getvalue())  # warnings, if any, as they were
  return cmd


def tyro_error_line(text: str, prog: str) -> str:
  """tyro's boxed parse error (drawn with UTF-8 or ASCII lines, colours or not) folded into one
  `error: ...` line that names the fix."""
  import re

  text = re.sub(r"\x1b\[[0-9;]*m", "", text)
  sections, current = [], []
  for raw in text.splitlines():
    line = raw.strip()
    if line.startswith(("╭", "╰")):  # a UTF-8 box's top (its title) and bottom
      continue
    line = line.strip("│").strip()
    if len(line) >= 3 and set(line) <= {"─", "-"}:
      sections.append(current)
      current = []
    elif line:
      current.append(line)
  sections.append(current)
  if "│" not in text and sections:
    sections = sections[1:]  # an ASCII box's first section is its title
  sections = [s for s in sections if s and not s[0].startswith("For full helptext")]
  if not sections:
    return f"error: {' '.join(text.split()) or 'bad arguments'}; see `{prog} --help`"
  parts = [" ".join(sections[0]).rstrip(".")]
  for sec in sections[1:]:
    if sec[0].startswith("Perhaps you meant"):
      flags = dict.fromkeys(x.split()[0] for x in sec[1:] if x.startswith("-"))
      parts.append("perhaps you meant " + ", ".join(flags))
    elif sec[0].startswith("Available subcommands"):
      parts.append(" ".join(sec))
  return f"error: {'; '.join(parts)}; see `{prog} --help`"


def _commands(policy: Policy, robust: Robustness | None = None):
  """The subcommands, the defaults of `eval policy` (and `eval robustness`) those of the policy's
  training config."""
  return (
    Annotated[Policy, tyro.conf.subcommand("policy", default=policy)]
    | Annotated[Scripted, tyro.conf.subcommand("scripted", default=Scripted())]
    | Annotated[Motion, tyro.conf.subcommand("motion", default=Motion())]
    | Annotated[Table, tyro.conf.subcommand("table")]
    | Annotated[Robustness, tyro.conf.subcommand("robustness", default=robust or Robustness())]
  )


def main(argv: list[str] | None = None) -> int:
  """`dockgrasp eval SUBCOMMAND ...` (argv: the arguments after `eval`; default sys.argv[1:])."""
  xla_flags.set_cpu_flags()  # before jax is imported: MJX on XLA:CPU 0.10 is ~100x faster
  xla_flags.set_eval_flags()  # no GPU autotuning: a shorter cold compile, the same run time
  xla_flags.set_compile_cache()  # XLA programs kept on disk: a later run skips their compile
  argv = legacy_flags(list(sys.argv[1:] if argv is None else argv))
  if "--video" in argv:
    xla_flags.set_headless_gl()
  base = None
  policies = argv and (
    argv[0] == "policy" or (argv[0] == "robustness" and "--no-policy" not in argv)
  )
  if policies:
    try:
      _, base = _policy_base(argv[1:])
    except (FileNotFoundError, ValueError, KeyError) as e:
      return error(e)
  try:
    cmd = parse(_commands(policy_default(base), policy_default(base, Robustness)), argv)
  except SystemExit as e:
    return e.code if isinstance(e.code, int) else 2
  if isinstance(cmd, Policy):
    return run_policy(cmd, base)
  if isinstance(cmd, Robustness):
    return run_robustness(cmd, base if cmd.policy else None)
  if isinstance(cmd, Scripted):
    return run_scripted(cmd)
  if isinstance(cmd, Motion):
    return run_motion(cmd)
  if isinstance(cmd, Table):
    return run_table(cmd)
  raise AssertionError(cmd)
