"""Evaluation CLI.

python eval.py motion --sea-states 0 1 2 --wave-model mbzirc --seconds 60 --json motion.json
python eval.py scripted --sea-states 0 1 2 --episodes 1000 --json scripted.json
python eval.py scripted --video scripted.mp4
python eval.py policy --sea-states 0 1 2 --episodes 1000 --md results.md --plot plots/
python eval.py policy --checkpoint runs/fast --wave-model regular --video policy.mp4
python eval.py table a.json b.json --group static='seed_*' --group waves='member_*' --md t.md
"""

from __future__ import annotations

from dockgrasp_mjx import xla_flags  # noqa: E402  (no jax import)

xla_flags.set_cpu_flags()  # before jax is imported: MJX on XLA:CPU 0.10 is ~100x faster
xla_flags.set_eval_flags()  # no GPU autotuning: a shorter cold compile, the same run time
xla_flags.set_compile_cache()  # XLA programs kept on disk: a later run skips their compile

import dataclasses  # noqa: E402
import pathlib  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import tyro  # noqa: E402


def write_json(path: pathlib.Path, obj) -> None:
  from dockgrasp_mjx.run import checkpoints

  checkpoints.write_json(path, obj)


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
  buoyancy_samples: int = 2
  """buoyancy sample points per hull (default 2, the simulator's; more average short waves over
  the hull, see docs/results.md)"""
  seed: int = 0
  json: pathlib.Path | None = None
  """write the rows as JSON here"""


def run_motion(args: Motion) -> int:
  from tqdm import tqdm

  from dockgrasp_mjx.evaluation import motion

  bar = tqdm(total=len(args.sea_states), desc="sea states", unit="ss")
  t0 = time.time()
  try:
    rows = motion.report(
      args.sea_states,
      args.wave_model,
      args.seconds,
      args.envs,
      args.seed,
      progress=lambda r: bar.update(1),
      buoyancy_samples=args.buoyancy_samples,
    )
  except ValueError as e:
    bar.close()
    print(f"error: {e}", file=sys.stderr)
    return 2
  bar.close()
  print(motion.format_table(rows))
  print(f"({args.envs} envs x {args.seconds:.0f} s per sea state, {time.time() - t0:.1f} s wall)")
  if args.json is not None:
    write_json(args.json, {"rows": rows, "keys": list(motion.KEYS)})
    print(f"wrote {args.json}")
  return 0


@dataclasses.dataclass(frozen=True)
class Scripted:
  """Evaluate the privileged scripted controller: static scene (training horizon) and the dock."""

  sea_states: tuple[int, ...] = (0, 1, 2)
  """WMO sea-state codes of the dock scene"""
  wave_model: str = "mbzirc"
  """mbzirc | regular | spectral"""
  episodes: int | None = None
  """episodes per condition (default 1000; 0 with --video = only the video)"""
  seconds: float = 30.0
  """simulated seconds per dock episode"""
  static: bool = True
  """also run the static scene with the training horizon (100 control steps)"""
  batch: int | None = None
  """environments stepped in parallel (default: 1000 on an accelerator, 64 on CPU, where larger
  batches gain nothing and XLA:CPU 0.10 was seen to hang at >= 256)"""
  speed_scale: float = 2.0
  """joint speed limits x this (1 = the real Oberon7)"""
  buoyancy_samples: int = 2
  """buoyancy sample points per hull (default 2, the simulator's; more average short waves over
  the hull, see docs/results.md)"""
  seed: int = 0
  json: pathlib.Path | None = None
  """write the rows as JSON here"""
  video: pathlib.Path | None = None
  """render one dock episode per sea state to this .mp4 or .gif"""


def run_scripted(args: Scripted) -> int:
  import jax
  from tqdm import tqdm

  from dockgrasp_mjx import config
  from dockgrasp_mjx.evaluation import rollouts
  from dockgrasp_mjx.physics import waves
  from dockgrasp_mjx.task import scripted

  episodes = args.episodes if args.episodes is not None else (0 if args.video else 1000)
  try:
    for ss in args.sea_states:
      waves.validate(args.wave_model, ss)
    if episodes < 0 or (episodes == 0 and args.video is None):
      raise ValueError(f"--episodes must be >= 1, got {episodes}")
    if args.video is not None and args.video.suffix.lower() not in (".mp4", ".gif"):
      raise ValueError(f"--video must end in .mp4 or .gif, got {args.video.name}")
    base = config.EnvConfig(speed_scale=args.speed_scale)
    base = dataclasses.replace(
      base,
      sim=dataclasses.replace(
        base.sim, hull=dataclasses.replace(base.sim.hull, buoyancy_samples=args.buoyancy_samples)
      ),
    )
    base.validate()
  except ValueError as e:
    print(f"error: {e}", file=sys.stderr)
    return 2
  rows = []
  key = jax.random.PRNGKey(args.seed)  # per condition fold_in(key, ss), static fold_in(key, 100)
  if episodes > 0:
    n_cond = len(args.sea_states) + (1 if args.static else 0)
    bar = tqdm(total=episodes * n_cond, desc="scripted episodes", unit="ep")
    t0 = time.time()
    rows, _ = rollouts.condition_rows(
      base,
      scripted.policy(),
      args.sea_states,
      args.wave_model,
      episodes,
      args.seconds,
      key,
      static=args.static,
      batch=args.batch,
      progress=bar.update,
      extra={"speed_scale": args.speed_scale, "buoyancy_samples": args.buoyancy_samples},
    )
    bar.close()
    print(rollouts.format_table(rows))
    print(f"({time.time() - t0:.1f} s wall on {jax.devices()[0].platform})")
    if args.json is not None:
      write_json(args.json, {"rows": rows, "device": str(jax.devices()[0]), "eval_seed": args.seed})
      print(f"wrote {args.json}")
  if args.video is not None:
    from dockgrasp_mjx.evaluation import video

    cfgs = [
      (
        f"scripted, {args.wave_model} sea state {ss}",
        rollouts.sea_state_env(base, ss, args.wave_model, args.seconds),
      )
      for ss in args.sea_states
    ]
    path = video.policy_video(cfgs, scripted.policy(), args.video, seed=args.seed)
    print(f"wrote {path}")
  return 0


# The default policy: static-scene SAC with the current gripper-target box (policies/*/PROVENANCE.md;
# policies/static_sac is the older GPU policy with the old box, kept for the results that used it).
SHIPPED_POLICY = pathlib.Path(__file__).resolve().parent / "policies" / "static_sac_cpu"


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


@dataclasses.dataclass(frozen=True)
class Policy:
  """Evaluate a trained policy (default: the one shipped in policies/static_sac_cpu) across sea states,
  beside the scripted baseline and the paper's numbers."""

  checkpoint: tuple[pathlib.Path, ...] = ()
  """run folders or policy.msgpack files written by train.py (default: the shipped static policy,
  policies/static_sac_cpu; the shipped wave-trained one is policies/wave_sac_spectral_cpu_3seeds/
  seed_00); with several, each is a column of the table (named by its folder) on the same episodes"""
  sea_states: tuple[int, ...] = (0, 1, 2)
  """WMO sea-state codes"""
  wave_model: str = "mbzirc"
  """mbzirc | regular | spectral"""
  episodes: int = 1000
  """episodes per sea state"""
  seconds: float = 30.0
  """simulated seconds per episode"""
  current: float = 0.0
  """uniform current speed, m/s (held by station keeping)"""
  current_drift_rad: float | None = None
  """amplitude of the slow sinusoidal variation of the current's direction, rad (phase random per
  episode; period --current-period-s); default: the policy's training config (0 for the shipped one)"""
  current_period_s: float | None = None
  """period of that variation, s (default: the policy's training config, 120 s)"""
  current_random_direction: bool = False
  """draw the current's base direction uniformly per episode (default: +x)"""
  buoyancy_samples: int | None = None
  """buoyancy sample points per hull (default: the policy's training config, 2 = the simulator's;
  more average short waves over the hull, see docs/results.md)"""
  baseline: bool = True
  """also evaluate the scripted baseline on the same episodes"""
  static: bool = False
  """also evaluate the static training scene (100-step episodes)"""
  batch: int | None = None
  """environments stepped in parallel (default: 16384 on an accelerator, 64 on CPU); policies of
  one network shape run the same episodes side by side in these"""
  seed: int = 0
  json: pathlib.Path | None = None
  csv: pathlib.Path | None = None
  md: pathlib.Path | None = None
  plot: pathlib.Path | None = None
  """folder for distance_vs_time.png and success_vs_sea_state.png"""
  video: pathlib.Path | None = None
  """render one episode per sea state with the policy (.mp4 or .gif)"""


def run_policy(args: Policy) -> int:
  import jax
  from tqdm import tqdm

  from dockgrasp_mjx.evaluation import rollouts
  from dockgrasp_mjx.physics import waves
  from dockgrasp_mjx.run import checkpoints, reporting, trainer
  from dockgrasp_mjx.task import scripted
  from dockgrasp_mjx.task.env import ACTION_SIZE, OBS_SIZE, observation_size

  paths = list(args.checkpoint) or [SHIPPED_POLICY]
  try:
    for ss in args.sea_states:
      waves.validate(args.wave_model, ss)
    if args.episodes <= 0:
      raise ValueError(f"--episodes must be >= 1, got {args.episodes}")
    if args.seconds <= 0:
      raise ValueError(f"--seconds must be > 0, got {args.seconds}")
    first = checkpoints.policy_meta(paths[0])  # the task (and observation variant) of the run
    obs_size = (
      observation_size(checkpoints.env_config_from_dict(first["env"]))
      if "env" in first
      else OBS_SIZE
    )
    loaded = [checkpoints.load_policy(p, obs_size, ACTION_SIZE) for p in paths]
    meta = loaded[0][2]
    base = checkpoints.env_config_from_dict(meta["env"])
    # Flags left at their defaults keep the policy's training config.
    over = {
      "current_speed": args.current or None,
      "current_direction_drift_rad": args.current_drift_rad,
      "current_direction_period_s": args.current_period_s,
      "current_random_direction": args.current_random_direction or None,
      "buoyancy_samples": args.buoyancy_samples,
    }
    hull = dataclasses.replace(base.sim.hull, **{k: v for k, v in over.items() if v is not None})
    base = dataclasses.replace(base, sim=dataclasses.replace(base.sim, hull=hull))
    base.validate()
  except (ValueError, FileNotFoundError, KeyError) as e:
    print(f"error: {e}", file=sys.stderr)
    return 2
  policies = {}  # one policy function per network shape: params are jit arguments, so policies
  agents = []  # of the same shape share one compiled rollout
  for name, (nets, prm, m) in zip(["policy"] if len(paths) == 1 else agent_names(paths), loaded):
    shape = (tuple(m["actor_hidden"]), m["normalize_obs"])
    policies.setdefault(shape, trainer.actor_policy(nets))
    agents.append((name, policies[shape], prm))
  policy, params, path = agents[0][1], agents[0][2], paths[0]
  if args.baseline:
    agents.append(("scripted", scripted.policy(), None))
  n_cond = len(args.sea_states) + (1 if args.static else 0)
  rows, curves = [], {}
  bar = tqdm(total=args.episodes * n_cond * len(agents), desc="episodes", unit="ep")
  t0 = time.time()
  seed_key = jax.random.PRNGKey(args.seed)  # the same for each agent: same cubes and waves
  extra = {
    "current_m_s": hull.current_speed,
    "current_drift_rad": hull.current_direction_drift_rad,
    "current_random_direction": hull.current_random_direction,
    "buoyancy_samples": hull.buoyancy_samples,
  }
  cond = dict(
    sea_states=args.sea_states,
    wave_model=args.wave_model,
    episodes=args.episodes,
    seconds=args.seconds,
    key=seed_key,
    static=args.static,
    batch=args.batch,
    progress=bar.update,
  )
  results = {}  # agent name -> (rows, Episodes per sea state)
  groups: dict = {}  # trained agents of one network shape run side by side in one batch
  for name, pol, prm in agents:
    groups.setdefault(id(pol) if prm is not None else name, []).append((name, pol, prm))
  for group in groups.values():
    if len(group) == 1:
      name, pol, prm = group[0]
      results[name] = rollouts.condition_rows(
        base, pol, params=prm, extra={"agent": name, **extra}, **cond
      )
    else:
      many = rollouts.condition_rows_many(
        base,
        group[0][1],
        [g[2] for g in group],
        extras=[{"agent": g[0], **extra} for g in group],
        **cond,
      )
      results.update({g[0]: r for g, r in zip(group, many)})
  for name, _, _ in agents:
    rows += results[name][0]
  curves = {f"sea state {ss}": ep.distance[:8] for ss, ep in results[agents[0][0]][1].items()}
  bar.close()
  wall = time.time() - t0
  table = rollouts.comparison_table(rows)
  print(table)
  print(f"({wall:.1f} s wall on {jax.devices()[0].platform}; policy {path})")
  keep = ("command", "git_sha", "env_steps", "grad_steps", "train_summary", "sweep_member")
  outputs = {
    "rows": rows,
    "policy": str(path),
    "policy_meta": {k: meta.get(k) for k in keep},
    "policies": {
      name: {"path": str(p), **{k: m.get(k) for k in keep}}
      for (name, _, _), p, (_, _, m) in zip(agents, paths, loaded)
    },
    "device": str(jax.devices()[0]),
    "wall_s": wall,
    "eval_seed": args.seed,
  }
  if args.json is not None:
    write_json(args.json, outputs)
  if args.md is not None:
    args.md.parent.mkdir(parents=True, exist_ok=True)
    args.md.write_text(table + "\n")
  if args.csv is not None:
    rollouts.write_csv(args.csv, rows)
  if args.plot is not None:
    reporting.plot_distance_vs_time(
      curves,
      base.ctrl_dt,
      args.plot / "distance_vs_time.png",
      title=f"policy, {args.wave_model} waves: gripper-cube distance",
    )
    series = {
      name: [r for r in rows if r["agent"] == name and r["scene"] == "dock"]
      for name, _, _ in agents
    }
    paper = rollouts.PAPER_SUCCESS if args.wave_model in rollouts.PAPER_WAVE_MODELS else None
    reporting.plot_success_vs_sea_state(
      series,
      args.plot / "success_vs_sea_state.png",
      paper,
      title=f"{args.wave_model} waves, {args.episodes} episodes",
    )
  if args.video is not None:
    from dockgrasp_mjx.evaluation import video

    cfgs = [
      (
        f"policy, {args.wave_model} sea state {ss}",
        rollouts.sea_state_env(base, ss, args.wave_model, args.seconds),
      )
      for ss in args.sea_states
    ]
    video.policy_video(cfgs, policy, args.video, seed=args.seed, params=params)
    print(f"wrote {args.video}")
  return 0


@dataclasses.dataclass(frozen=True)
class Table:
  """Ablation table from `eval.py policy --json` files: agents grouped by name pattern, per
  condition each group's success per agent, mean +- std over agents, pooled 95% interval."""

  results: tyro.conf.Positional[tuple[pathlib.Path, ...]]
  """JSON files written by `eval.py policy --json`"""
  group: tyro.conf.UseAppendAction[tuple[str, ...]] = ()
  """NAME=PATTERN, repeatable: agents (table columns of eval.py) whose name matches the fnmatch
  PATTERN, e.g. static='seed_*' waves='member_*' (default: one group per agent)"""
  md: pathlib.Path | None = None
  """also write the table here"""
  plot: pathlib.Path | None = None
  """also plot it here (.png): each group's pooled success and interval per condition"""


def run_table(args: Table) -> int:
  import json

  from dockgrasp_mjx.evaluation import tables

  rows = []
  try:
    if not args.results:
      raise ValueError("give at least one JSON file written by `eval.py policy --json`")
    for path in args.results:
      if not path.is_file():
        raise FileNotFoundError(f"{path}: no such file (write one with `eval.py policy --json`)")
      data = json.loads(path.read_text())
      if not isinstance(data, dict) or "rows" not in data:
        raise ValueError(f"{path}: not an `eval.py policy --json` file (no 'rows')")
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
  except (ValueError, FileNotFoundError, KeyError) as e:
    print(f"error: {e}", file=sys.stderr)
    return 2
  print(table)
  if args.md is not None:
    args.md.parent.mkdir(parents=True, exist_ok=True)
    args.md.write_text(table)
  if args.plot is not None:
    from dockgrasp_mjx.run import reporting

    png = reporting.plot_ablation(body, args.plot, names=list(groups))
    print(f"plot: {png}")
  return 0


def main() -> int:
  if "--video" in sys.argv:
    xla_flags.set_headless_gl()
  cmd = tyro.extras.subcommand_cli_from_dict(
    {"motion": Motion, "scripted": Scripted, "policy": Policy, "table": Table}, prog="eval.py"
  )
  if isinstance(cmd, Motion):
    return run_motion(cmd)
  if isinstance(cmd, Scripted):
    return run_scripted(cmd)
  if isinstance(cmd, Policy):
    return run_policy(cmd)
  if isinstance(cmd, Table):
    return run_table(cmd)
  raise AssertionError(cmd)


if __name__ == "__main__":
  sys.exit(main())
