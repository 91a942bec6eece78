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

The overrides of the environment are its own config dataclasses: `--waves.*` (config.WaveConfig;
its model and sea state are --wave-model and --sea-states; the mean direction
--waves.mean-direction-rad), `--hull.*` (config.HullConfig: current and its direction
--hull.current-direction-rad, buoyancy points, station keeping), `--solver.*`
(config.SolverConfig) and `--scene-params.*` (config.SceneParamsConfig: support height offset,
cube edge, mass and friction; docs/scene_parameters.md). `eval policy` reads the
policy's policy.json first, so every override left out keeps the policy's training config (and
--help shows it). A flag removed in 0.10 is refused with its --hull.* spelling (cli/removed.py).

Ctrl-C or SIGTERM (what a batch scheduler sends) stops an evaluation within about a second: the
conditions already done are printed, with --json written to NAME.partial.json ("complete": false),
and the command exits with 130 (the episodes run in a worker thread, so that a long compiled call
does not hold the signal back; the process then exits at once, leaving that call unfinished).
Every output path (--json, --csv, --md, --plot, --video) is checked before the evaluation starts;
each file is written whole or not at all (files.atomic_write), after the results are printed, and
one that still cannot be written goes to the temporary folder, said in one line (exit 1).
"""

from __future__ import annotations

import dataclasses
import pathlib
import sys
import time
from typing import Annotated

import tyro

from dockgrasp_mjx import config, files, resources, signals, xla_flags
from dockgrasp_mjx.cli import backend, parsing, removed
from dockgrasp_mjx.envs import registry
from dockgrasp_mjx.evaluation import robustness
from dockgrasp_mjx.signals import INTERRUPTED, hard_exit as stop, run_interruptibly

PROG = "dockgrasp eval"
SUBCOMMANDS = ("policy", "scripted", "motion", "table", "robustness")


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
class EnvOverrides:
  """Fields of config.EnvConfig that an evaluation may change (flags without a prefix)."""

  speed_scale: float = config.EnvConfig.speed_scale
  """joint velocity limits x this (1 = the real Oberon7)"""


EnvOverridesArg = Annotated[EnvOverrides, tyro.conf.arg(name="")]
Batch = Annotated[
  int | None, tyro.conf.arg(help_behavior_hint="(default: 16384 on an accelerator, 64 on CPU)")
]


def env_config(base: config.EnvConfig, args: Policy | Scripted | Robustness) -> config.EnvConfig:
  """`base` with the overrides of a subcommand's arguments (its env fields, waves, hull, solver
  and scene parameters)."""
  sim = dataclasses.replace(
    base.sim,
    waves=args.waves.wave_config(),
    hull=args.hull,
    solver=args.solver,
    scene_params=args.scene_params,
  )
  return dataclasses.replace(base, speed_scale=args.overrides.speed_scale, sim=sim)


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

  env: str = registry.DEFAULT
  """the environment whose scripted baseline runs (`dockgrasp envs` lists them)"""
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
  """also evaluate the privileged oracle on the same episodes (envs/grasp/oracle.py: the scripted controller timing its grasp on the future waves)"""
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
  overrides: EnvOverridesArg = EnvOverrides()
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
  """also evaluate the privileged oracle on the same episodes (envs/grasp/oracle.py: the scripted controller timing its grasp on the future waves)"""
  oracle_timed: bool = False
  """also evaluate each policy with the oracle's timing (privileged: it hovers above the cube until the oracle's start, then the policy acts), as column NAME_timed"""
  static: bool = False
  """also evaluate the static training scene (100-step episodes)"""
  batch: Batch = None
  """environments stepped in parallel; policies of one network shape run the same episodes side by side in these"""
  seed: int = 0
  """seed of the episodes (cube poses and waves), the same for every agent"""
  json: pathlib.Path | None = None
  """write the rows (full precision), the policies' provenance and the env config as JSON here"""
  csv: pathlib.Path | None = None
  """write the rows as CSV here"""
  md: pathlib.Path | None = None
  """write the table as markdown here"""
  plot: pathlib.Path | None = None
  """folder for distance_vs_time.png and success_vs_sea_state.png"""
  video: pathlib.Path | None = None
  """render one episode per sea state with the policy (.mp4 or .gif)"""
  overrides: EnvOverridesArg = EnvOverrides()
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
  overrides: EnvOverridesArg = EnvOverrides()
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


def _stderr(msg: str) -> None:
  print(msg, file=sys.stderr)


class Writes:
  """The output files of one command: each written whole (files.write_or_copy: where its path
  cannot be written, a copy goes to the temporary folder, said in one `error: ...` line on stderr)
  and said in a `wrote PATH` line.

  Attributes:
    written: the paths written where asked, in order.
    failed: whether one was not (the command then exits with 1).
  """

  def __init__(self):
    self.written: list[pathlib.Path] = []
    self.failed = False

  def __call__(self, path: pathlib.Path, data: bytes | str) -> pathlib.Path | None:
    out = files.write_or_copy(path, data, log=_stderr)
    self.went(path, out)
    return out

  def json(self, path: pathlib.Path, obj) -> pathlib.Path | None:
    """obj as strict JSON (files.json_text: non-finite numbers as null)."""
    return self(path, files.json_text(obj))

  def went(self, path: pathlib.Path, out: pathlib.Path | None) -> None:
    """Records an output written elsewhere (a plot, a video) that went to `out`."""
    if out is not None and pathlib.Path(out) == pathlib.Path(path):
      self.written.append(pathlib.Path(path))
      print(f"wrote {path}")
    else:
      self.failed = True

  @property
  def code(self) -> int:
    return 1 if self.failed else 0


_WRITES: list[Writes] = []  # the Writes of the command running (what an interrupt reports)


def writes() -> Writes:
  """A new Writes for this command (the one an interrupt of main reports)."""
  w = Writes()
  _WRITES[:] = [w]
  return w


# The outputs of the subcommands: field -> (what a file's name must end in, a folder).
OUTPUTS = {
  "json": ((".json",), False),
  "csv": ((".csv",), False),
  "md": ((".md",), False),
  "plot": ((), True),
  "video": ((".mp4", ".gif"), False),
}
TABLE_PLOT = (".png", ".pdf", ".svg")  # `eval table --plot` is one figure file


def check_outputs(args) -> None:
  """Every output path of a subcommand's arguments checked before the work (files.check_output:
  OutputError, one line naming the flag, if one cannot be written)."""
  for name, (suffixes, folder) in OUTPUTS.items():
    path = getattr(args, name, None)
    if name == "plot" and isinstance(args, Table):
      suffixes, folder = TABLE_PLOT, False
    files.check_output(f"--{name}", path, suffixes, folder)


def given_outputs(args) -> list[str]:
  """The output flags given (e.g. ["--json", "--md"])."""
  return [f"--{name}" for name in OUTPUTS if getattr(args, name, None) is not None]


def interrupted(
  rows: list[dict],
  total: int,
  names: list[str],
  lift_m: float,
  partial: pathlib.Path | None = None,
  outputs: list[str] = (),
) -> int:
  """After Ctrl-C / SIGTERM: the conditions done (rows) printed, and one line saying how many
  of `total` and where they were written (`partial`: NAME.partial.json; `outputs`: the output
  flags given, not written). Returns 130."""
  from dockgrasp_mjx.evaluation import tables

  if rows:
    print(tables.console_table(_in_agent_order(rows, names), lift_m=lift_m))
  msg = f"interrupted: {len(rows)} of {total} conditions (agent x condition) done"
  msg += ", shown above" if rows else ""
  _stderr(msg + _where(partial, outputs))
  return INTERRUPTED


def _in_agent_order(rows: list[dict], names: list[str]) -> list[dict]:
  order = {n: i for i, n in enumerate(names)}
  return sorted(rows, key=lambda r: order.get(r.get("agent"), 0))


def _where(partial: pathlib.Path | None, outputs) -> str:
  """The end of an interrupt's line: where the rows done went and what was not written."""
  outputs = list(outputs)
  if partial is None:
    return "; nothing written"
  msg = f'; wrote them to {partial} ("complete": false)'
  if outputs:
    msg += f"; {', '.join(outputs[:-1]) + ' and ' if len(outputs) > 1 else ''}{outputs[-1]} "
    msg += "not written"
  return msg


def partial_path(path: pathlib.Path) -> pathlib.Path:
  """Where an interrupted `eval ... --json PATH` writes its conditions done: NAME.partial.json."""
  return path.with_name(path.stem + ".partial" + path.suffix)


def _write_partial(w: Writes, path: pathlib.Path | None, rows, obj: dict) -> pathlib.Path | None:
  """The rows done and obj's items (with "complete": false) to NAME.partial.json beside --json
  `path` where both are given; returns where they went (None: nowhere)."""
  if path is None or not rows:
    return None
  out = partial_path(path)
  return w.json(out, {"rows": rows, "complete": False, **obj})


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


def _video(label: str, spec, policy, path: pathlib.Path, w: Writes, params=None) -> int:
  """One episode per sea state rendered to `path` (Ctrl-C / SIGTERM: exit 130 at once, nothing
  left at `path`). Returns the exit code (1 where the video went to a copy)."""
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
      lambda: video.policy_video(cfgs, policy, path, seed=spec.seed, params=params, log=_stderr)
    )
  except KeyboardInterrupt:
    _stderr(f"interrupted: no video written to {path}")
    return stop(INTERRUPTED)
  w.went(path, out)
  return w.code


# -- subcommands -----------------------------------------------------------------------------------
def run_motion(args: Motion) -> int:
  from tqdm import tqdm

  from dockgrasp_mjx.evaluation import motion, tables

  w = writes()
  try:
    check_outputs(args)
    base = config.SimConfig(
      scene="dock", waves=args.waves.wave_config(), hull=args.hull, solver=args.solver
    )
    base.validate()
    motion.check_args(args.sea_states, args.wave_model, args.seconds, args.envs)
  except ValueError as e:
    return error(e)
  rows: list[dict] = []
  bar = tqdm(total=len(args.sea_states), desc="sea states", unit="ss")
  t0 = time.time()
  try:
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
    done = list(rows)  # the worker may still be adding
    if done:
      print(tables.motion_table(done))
    partial = _write_partial(w, args.json, done, {"keys": list(motion.KEYS)})
    msg = f"interrupted: {len(done)} of {len(args.sea_states)} sea states done"
    _stderr(msg + (", shown above" if done else "") + _where(partial, given_outputs(args)))
    return stop(INTERRUPTED)
  bar.close()
  print(tables.motion_table(rows))
  print(f"({args.envs} envs x {args.seconds:.0f} s per sea state, {time.time() - t0:.1f} s wall)")
  if args.json is not None:
    w.json(args.json, {"rows": rows, "complete": True, "keys": list(motion.KEYS)})
  return w.code


def run_scripted(args: Scripted) -> int:
  from dockgrasp_mjx.envs import registry
  from dockgrasp_mjx.evaluation import evaluate as ev

  w = writes()
  episodes = args.episodes if args.episodes is not None else (0 if args.video else 1000)
  try:
    check_outputs(args)
    if episodes < 0 or (episodes == 0 and args.video is None):
      raise ValueError(f"--episodes must be >= 1, got {episodes}")
    if not args.scripted and not args.oracle and episodes > 0:
      raise ValueError("nothing to evaluate: --no-scripted needs --oracle (the oracle alone)")
    env_spec = registry.get(args.env)
    base = env_config(config.EnvConfig(name=args.env), args)
    spec = _eval_spec(base, args, static=args.static, episodes=max(episodes, 1))
    agents = [ev.Agent("scripted", env_spec.baseline("scripted"))] if args.scripted else []
    if args.oracle and episodes > 0:
      agents.append(ev.Agent("oracle", env_spec.baseline("oracle")))
  except ValueError as e:
    return error(e)
  if episodes > 0:
    code, _ = evaluate_and_report(spec, agents, args, w)
    if code == 2 or code == INTERRUPTED:
      return code
  if args.video is not None:
    return _video("scripted", spec, env_spec.baseline("scripted"), args.video, w)
  return w.code


def evaluate_and_report(
  spec, agents, args, w: Writes, provenance: dict | None = None, note: str = ""
):
  """Runs `evaluate` (Ctrl-C / SIGTERM: prints the conditions done and writes them to
  NAME.partial.json where --json is given), prints the console table (and `note` beside the wall
  time) and writes --json (rows, `provenance`'s items, device, wall time, seed, env config), --md
  and --csv if asked (through `w`). Returns (exit code, Result or None)."""
  import jax
  from tqdm import tqdm

  from dockgrasp_mjx.evaluation import evaluate as ev, tables

  done: list[dict] = []
  total = spec.n_conditions * len(agents)
  bar = tqdm(total=spec.episodes * total, desc="episodes", unit="ep")

  def report(rows: list[dict]) -> None:  # the first numbers as soon as a condition is done
    done.extend(rows)
    for r in rows:
      lo, hi = r["success_ci95"]
      bar.write(
        f"{tables.condition_label(r)}, {r.get('agent', '')}: success at the end "
        f"{r['success_rate']:.3f} [{lo:.3f}, {hi:.3f}] of {r['episodes']}"
      )

  def payload() -> dict:
    return {
      **(provenance or {}),
      "device": str(jax.devices()[0]),
      "eval_seed": spec.seed,
      "env": dataclasses.asdict(spec.env),
    }

  try:
    result = run_interruptibly(lambda: ev.evaluate(spec, agents, bar.update, on_condition=report))
  except KeyboardInterrupt:
    bar.close()
    names = [a.name for a in agents]
    rows = _in_agent_order(list(done), names)  # a copy: the worker may still be adding
    info = {"conditions_done": len(rows), "conditions_total": total}
    partial = _write_partial(w, args.json, rows, {**info, **payload()})
    code = interrupted(
      rows, total, names, spec.env.reward.success_lift_m, partial, given_outputs(args)
    )
    return stop(code), None
  except ValueError as e:
    bar.close()
    return error(e), None
  bar.close()
  device = jax.devices()[0]
  print(tables.console_table(result.rows, lift_m=spec.env.reward.success_lift_m))
  print(f"({result.wall_s:.1f} s wall on {device.platform}{note})")
  if args.json is not None:
    obj = {"rows": result.rows, "complete": True, **payload(), "wall_s": result.wall_s}
    w.json(args.json, obj)
  if args.md is not None:
    w(args.md, tables.comparison_table(result.rows) + "\n")
  if getattr(args, "csv", None) is not None:
    w(args.csv, tables.csv_text(result.rows))
  return w.code, result


def _policy_base(argv: list[str]) -> tuple[list[pathlib.Path], config.EnvConfig | None]:
  """The checkpoints of `eval policy` (first pass over argv) and the first one's training env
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
    overrides=EnvOverrides(speed_scale=base.speed_scale),
    waves=dataclasses.replace(Sea.of(base.sim.waves), random_direction=False),
    hull=dataclasses.replace(base.sim.hull, buoyancy_samples=None),
    solver=base.sim.solver,
    scene_params=base.sim.scene_params,
  )


def _load_policies(paths, base: config.EnvConfig | None):
  """(the first policy's training config, [(nets, params, meta)] of every path); `base`: that
  config if already read (None: read here)."""
  from dockgrasp_mjx.run import checkpoints

  if base is None:
    first = checkpoints.policy_meta(paths[0])  # the env (and observation variant) of the run
    if "env" not in first:
      raise ValueError(
        f"{paths[0]}: its policy.json has no 'env' (the environment it was trained on); export "
        "the policy again with this version of dockgrasp_mjx"
      )
    base = config.from_dict(config.EnvConfig, first["env"])
  spec = registry.of(base)
  loaded = [
    checkpoints.load_policy(p, spec.observation_size(base), spec.action_size) for p in paths
  ]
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

  w = writes()
  paths = list(args.checkpoint) or [default_policy()]
  try:
    check_outputs(args)
    base, loaded = _load_policies(paths, base)
    env = env_config(base, args)
    spec = _eval_spec(env, args, static=args.static)
    env_spec = registry.of(env)
    trained, provenance = _trained_agents(paths, loaded)
    agents = list(trained)
    if args.baseline:
      agents.append(ev.Agent("scripted", env_spec.baseline("scripted")))
    if args.oracle:
      agents.append(ev.Agent("oracle", env_spec.baseline("oracle")))
    if args.oracle_timed:
      if env_spec.timed is None:
        raise ValueError(f"environment {env.name!r} has no oracle to time a policy with")
      agents += [ev.Agent(f"{a.name}_timed", env_spec.timed(a.policy), a.params) for a in trained]
  except (ValueError, FileNotFoundError, KeyError) as e:
    return error(e)
  code, result = evaluate_and_report(spec, agents, args, w, provenance, f"; policy {paths[0]}")
  if code == 2 or code == INTERRUPTED:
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
      write=w,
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
      write=w,
    )
  if args.video is not None:
    return _video("policy", spec, trained[0].policy, args.video, w, params=trained[0].params)
  return w.code


def run_robustness(args: Robustness, base: config.EnvConfig | None = None) -> int:
  """`eval robustness`; `base`: the training config of the first checkpoint (read again if None)."""
  import jax
  from tqdm import tqdm

  from dockgrasp_mjx.evaluation import evaluate as ev, plots, rollouts, tables

  w = writes()
  paths = (list(args.checkpoint) or [default_policy()]) if args.policy else []
  try:
    check_outputs(args)
    if not args.policy and not args.baseline:
      raise ValueError("nothing to evaluate: give --policy (the default) and/or --baseline")
    if args.checkpoint and not args.policy:
      raise ValueError("--checkpoint with --no-policy: leave out one of them")
    trained, provenance = [], {}
    if paths:
      base, loaded = _load_policies(paths, base)
      trained, provenance = _trained_agents(paths, loaded)
    else:
      base = config.EnvConfig()
    env = env_config(base, args)
    spec = _eval_spec(env, args)
    cells = robustness.grid_cells(env, args.grid)
    robustness.check_cells(spec, cells)  # every cell's scene before anything compiles
    if args.plot is not None and len(cells) == 1:
      raise ValueError(
        "--plot: the grid has only the default cell (every value is the default's), nothing to "
        "plot; give other --grid values or leave out --plot"
      )
    baseline = (
      [ev.Agent("scripted", registry.of(env).baseline("scripted"))] if args.baseline else []
    )
  except (ValueError, FileNotFoundError, KeyError) as e:
    return error(e)
  agents = trained + baseline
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

  def payload(cell_info) -> dict:
    return {
      "cells_done": len(cell_info),
      "cells_total": len(cells),
      "defaults": robustness.defaults(env, args.grid),
      "grid": dataclasses.asdict(args.grid),
      "cells": cell_info,
      **provenance,
      "agents": names,
      "device": str(jax.devices()[0]),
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
    partial = _write_partial(w, args.json, rows, payload(info))
    msg = f"interrupted: {len(info)} of {len(cells)} cells done" + (", shown above" if rows else "")
    _stderr(msg + _where(partial, given_outputs(args)))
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
    w.json(
      args.json,
      {"rows": result.rows, "complete": True, **payload(result.cells), "wall_s": result.wall_s},
    )
  if args.md is not None:
    w(args.md, md)
  if args.plot is not None:
    try:
      plots.plot_robustness(
        result.rows,
        result.defaults,
        args.plot / "robustness.png",
        title=f"{args.wave_model} waves, {spec.episodes} episodes per cell",
        write=w,
      )
    except ValueError as e:
      return error(e)
  return w.code


# The fields each row of an `eval policy --json` file needs for `eval table`.
ROW_KEYS = ("agent", "wave_model", "sea_state", "successes", "episodes")
RESULTS_HINT = "give a JSON file written by `dockgrasp eval policy --json`"


def result_rows(path: pathlib.Path) -> list[dict]:
  """The rows of one `eval policy --json` file for `eval table`, each agent named by its
  checkpoint's path where the file records it (so that two files' agents from folders named alike,
  two sets' seed_00, stay apart in one condition). ValueError / FileNotFoundError naming the file
  (and the row and key) where it is not such a file."""
  import json

  if path.is_dir():
    raise ValueError(f"{path} is a folder; {RESULTS_HINT}")
  if not path.is_file():
    raise FileNotFoundError(f"{path}: no such file (write one with `dockgrasp eval policy --json`)")
  try:
    text = path.read_text()
  except (OSError, UnicodeDecodeError) as e:
    why = e.strerror if isinstance(e, OSError) else "not UTF-8 text"
    raise ValueError(f"{path}: cannot be read ({why}); {RESULTS_HINT}") from None
  if not text.strip():
    raise ValueError(f"{path} is empty; {RESULTS_HINT}")
  try:
    data = json.loads(text)
  except json.JSONDecodeError as e:
    raise ValueError(
      f"{path}: not valid JSON ({e.msg} at line {e.lineno} column {e.colno}); {RESULTS_HINT}"
    ) from None
  if not isinstance(data, dict) or "rows" not in data:
    raise ValueError(f"{path}: not a `dockgrasp eval policy --json` file (no 'rows')")
  rows, policies = data["rows"], data.get("policies") or {}
  if not isinstance(rows, list):
    raise ValueError(
      f"{path}: 'rows' must be a list of rows (objects), got {type(rows).__name__}; {RESULTS_HINT}"
    )
  if not rows:
    raise ValueError(f"{path}: 'rows' is empty (no condition evaluated); {RESULTS_HINT}")
  if not isinstance(policies, dict) or not all(isinstance(p, dict) for p in policies.values()):
    raise ValueError(f"{path}: 'policies' must map agent names to objects; {RESULTS_HINT}")
  for i, r in enumerate(rows):
    where = f"{path}: rows[{i}]"
    if not isinstance(r, dict):
      raise ValueError(f"{where} is {type(r).__name__}, not a row (an object); {RESULTS_HINT}")
    missing = [k for k in ROW_KEYS if k not in r]
    if missing:
      raise ValueError(
        f"{where} has no {', '.join(repr(k) for k in missing)} (a row needs "
        f"{', '.join(ROW_KEYS)}); {RESULTS_HINT}"
      )
    n, k = r["episodes"], r["successes"]
    counts = all(isinstance(x, int) and not isinstance(x, bool) for x in (n, k))
    if not (counts and 0 <= k <= n and n >= 1):
      raise ValueError(
        f"{where}: 'successes' {k!r} of 'episodes' {n!r} must be whole numbers with "
        f"0 <= successes <= episodes and episodes >= 1"
      )
  paths = {a: str(p.get("path", a)) for a, p in policies.items()}
  return [{**r, "agent": paths.get(r["agent"], r["agent"])} for r in rows]


def run_table(args: Table) -> int:
  from dockgrasp_mjx.evaluation import tables

  w = writes()
  rows = []
  try:
    check_outputs(args)
    if not args.results:
      raise ValueError("give at least one JSON file written by `dockgrasp eval policy --json`")
    for path in args.results:
      rows += result_rows(path)
    groups = (
      tables.parse_groups(list(args.group))
      if args.group
      else {a: a for a in dict.fromkeys(r["agent"] for r in rows)}
    )
    body = tables.table_rows(rows, groups)
    table = tables.markdown_table(body, list(groups))
  except (ValueError, FileNotFoundError, KeyError) as e:
    return error(e)
  print(table)
  if args.md is not None:
    w(args.md, table)
  if args.plot is not None:
    from dockgrasp_mjx.evaluation import plots

    plots.plot_ablation(body, args.plot, names=list(groups), write=w)
  return w.code


def parse(commands, argv: list[str]):
  """tyro.cli over the subcommands (parsing.parse: a parse error is one `error: ...` line)."""
  sub = argv[0] if argv and argv[0] in SUBCOMMANDS else ""
  return parsing.parse(
    commands,
    argv,
    prog=PROG,
    error_prog=f"{PROG} {sub}".strip(),
    description=__doc__.split("\n\n")[0].replace("\n", " "),
  )


def commands(policy: Policy, robust: Robustness | None = None):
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
  """`dockgrasp eval SUBCOMMAND ...` (argv: the arguments after `eval`; default sys.argv[1:]).

  SIGTERM is handled as Ctrl-C throughout (signals.interrupts_as_keyboard): the conditions done
  are kept (see each subcommand), and a signal outside an evaluation (while jax is imported, a
  policy loads or the outputs are written) ends in one line; exit 130 either way."""
  _WRITES.clear()
  with signals.interrupts_as_keyboard():
    try:
      return _main(argv)
    except KeyboardInterrupt as e:
      name = e.args[0] if e.args and isinstance(e.args[0], str) else "SIGINT"
      written = [str(p) for p in _WRITES[0].written] if _WRITES else []
      _stderr(
        f"interrupted ({name}); "
        + (f"wrote {', '.join(written)}" if written else "nothing written")
      )
      return stop(INTERRUPTED)


def _main(argv: list[str] | None) -> int:
  xla_flags.set_cpu_flags()  # before jax is imported: MJX on XLA:CPU 0.10 is ~100x faster
  xla_flags.set_eval_flags()  # no GPU autotuning: a shorter cold compile, the same run time
  xla_flags.set_compile_cache()  # XLA programs kept on disk: a later run skips their compile
  argv = list(sys.argv[1:] if argv is None else argv)
  try:
    removed.check(argv, "eval")
  except ValueError as e:
    return error(e)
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
    cmd = parse(commands(policy_default(base), policy_default(base, Robustness)), argv)
  except SystemExit as e:
    return e.code if isinstance(e.code, int) else 2
  if not isinstance(cmd, Table):  # every other subcommand runs jax
    try:
      backend.check()
    except ValueError as e:
      return error(e)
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
