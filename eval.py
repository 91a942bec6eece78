"""Evaluation CLI.

  python eval.py motion --sea-states 0 1 2 --wave-model mbzirc --seconds 60 --json motion.json
  python eval.py scripted --sea-states 0 1 2 --episodes 1000 --json scripted.json
  python eval.py scripted --video scripted.mp4
  python eval.py policy --sea-states 0 1 2 --episodes 1000 --md results.md --plot plots/
  python eval.py policy --checkpoint runs/fast --wave-model regular --video policy.mp4
"""

from __future__ import annotations

import os

from dockgrasp_mjx import xla_flags  # noqa: E402  (no jax import)

xla_flags.set_cpu_flags()  # before jax is imported: MJX on XLA:CPU 0.10 is ~100x faster

import dataclasses  # noqa: E402
import pathlib  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from typing import Optional  # noqa: E402

import tyro  # noqa: E402


def write_json(path: pathlib.Path, obj) -> None:
  from dockgrasp_mjx import checkpoint

  checkpoint.write_json(path, obj)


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
  json: Optional[pathlib.Path] = None
  """write the rows as JSON here"""


def run_motion(args: Motion) -> int:
  from tqdm import tqdm

  from dockgrasp_mjx import motion

  bar = tqdm(total=len(args.sea_states), desc="sea states", unit="ss")
  t0 = time.time()
  try:
    rows = motion.report(args.sea_states, args.wave_model, args.seconds, args.envs, args.seed,
                         progress=lambda r: bar.update(1))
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
  episodes: Optional[int] = None
  """episodes per condition (default 1000; 0 with --video = only the video)"""
  seconds: float = 30.0
  """simulated seconds per dock episode"""
  static: bool = True
  """also run the static scene with the training horizon (100 control steps)"""
  batch: Optional[int] = None
  """environments stepped in parallel (default: 1000 on an accelerator, 64 on CPU, where larger
  batches gain nothing and XLA:CPU 0.10 was seen to hang at >= 256)"""
  speed_scale: float = 2.0
  """joint speed limits x this (1 = the real Oberon7)"""
  seed: int = 0
  json: Optional[pathlib.Path] = None
  """write the rows as JSON here"""
  video: Optional[pathlib.Path] = None
  """render one dock episode per sea state to this .mp4 or .gif"""


def run_scripted(args: Scripted) -> int:
  import jax
  from tqdm import tqdm

  from dockgrasp_mjx import config, evaluation, scripted, waves
  from dockgrasp_mjx.env import DockGraspEnv

  episodes = args.episodes if args.episodes is not None else (0 if args.video else 1000)
  try:
    for ss in args.sea_states:
      waves.validate(args.wave_model, ss)
    if episodes < 0 or (episodes == 0 and args.video is None):
      raise ValueError(f"--episodes must be >= 1, got {episodes}")
    if args.video is not None and args.video.suffix.lower() not in (".mp4", ".gif"):
      raise ValueError(f"--video must end in .mp4 or .gif, got {args.video.name}")
  except ValueError as e:
    print(f"error: {e}", file=sys.stderr)
    return 2
  base = config.EnvConfig(speed_scale=args.speed_scale)
  conditions = []
  if args.static:
    conditions.append(("static", 0, base.horizon * base.ctrl_dt))
  conditions += [("dock", ss, args.seconds) for ss in args.sea_states]
  rows = []
  key = jax.random.PRNGKey(args.seed)
  if episodes > 0:
    bar = tqdm(total=episodes * len(conditions), desc="scripted episodes", unit="ep")
    t0 = time.time()
    for scene, ss, seconds in conditions:
      cfg = evaluation.sea_state_env(base, ss, args.wave_model, seconds, scene=scene)
      env = DockGraspEnv(cfg)
      key, sub = jax.random.split(key)
      t1 = time.time()
      ep = evaluation.run_episodes(env, scripted.policy(), episodes, cfg.horizon, sub,
                                   batch=args.batch, progress=bar.update)
      row = {"scene": scene, "sea_state": ss, "wave_model": args.wave_model if scene == "dock" else "none",
             "seconds": seconds, "speed_scale": args.speed_scale, "wall_s": time.time() - t1}
      row.update(evaluation.summarize(ep))
      rows.append(row)
    bar.close()
    print(evaluation.format_table(rows))
    print(f"({time.time() - t0:.1f} s wall on {jax.devices()[0].platform})")
    if args.json is not None:
      write_json(args.json, {"rows": rows, "device": str(jax.devices()[0])})
      print(f"wrote {args.json}")
  if args.video is not None:
    from dockgrasp_mjx import rendering
    cfgs = [(f"scripted, {args.wave_model} sea state {ss}",
             evaluation.sea_state_env(base, ss, args.wave_model, args.seconds))
            for ss in args.sea_states]
    path = rendering.policy_video(cfgs, scripted.policy(), args.video, seed=args.seed)
    print(f"wrote {path}")
  return 0


SHIPPED_POLICY = pathlib.Path(__file__).resolve().parent / "policies" / "static_sac"


@dataclasses.dataclass(frozen=True)
class Policy:
  """Evaluate a trained policy (default: the one shipped in policies/static_sac) across sea states,
  beside the scripted baseline and the paper's numbers."""

  checkpoint: Optional[pathlib.Path] = None
  """run folder or policy.msgpack written by train.py (default: the shipped policy)"""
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
  baseline: bool = True
  """also evaluate the scripted baseline on the same episodes"""
  static: bool = False
  """also evaluate the static training scene (100-step episodes)"""
  batch: Optional[int] = None
  """environments stepped in parallel (default: 1000 on an accelerator, 64 on CPU)"""
  seed: int = 0
  json: Optional[pathlib.Path] = None
  csv: Optional[pathlib.Path] = None
  md: Optional[pathlib.Path] = None
  plot: Optional[pathlib.Path] = None
  """folder for distance_vs_time.png and success_vs_sea_state.png"""
  video: Optional[pathlib.Path] = None
  """render one episode per sea state with the policy (.mp4 or .gif)"""


def run_policy(args: Policy) -> int:
  import jax
  from tqdm import tqdm

  from dockgrasp_mjx import checkpoint, config, evaluation, reporting, scripted, trainer, waves
  from dockgrasp_mjx.env import ACTION_SIZE, OBS_SIZE, DockGraspEnv

  path = args.checkpoint or SHIPPED_POLICY
  try:
    for ss in args.sea_states:
      waves.validate(args.wave_model, ss)
    if args.episodes <= 0:
      raise ValueError(f"--episodes must be >= 1, got {args.episodes}")
    if args.seconds <= 0:
      raise ValueError(f"--seconds must be > 0, got {args.seconds}")
    nets, params, meta = checkpoint.load_policy(path, OBS_SIZE, ACTION_SIZE)
    base = checkpoint.env_config_from_dict(meta["env"])
    if args.current:
      base = dataclasses.replace(base, sim=dataclasses.replace(
          base.sim, hull=dataclasses.replace(base.sim.hull, current_speed=args.current)))
    base.validate()
  except (ValueError, FileNotFoundError, KeyError) as e:
    print(f"error: {e}", file=sys.stderr)
    return 2
  policy = trainer.actor_policy(nets)
  agents = [("policy", policy, params)]
  if args.baseline:
    agents.append(("scripted", scripted.policy(), None))
  conditions = ([("static", 0, base.horizon * base.ctrl_dt)] if args.static else [])
  conditions += [("dock", ss, args.seconds) for ss in args.sea_states]
  rows, curves = [], {}
  bar = tqdm(total=args.episodes * len(conditions) * len(agents), desc="episodes", unit="ep")
  t0 = time.time()
  for scene, ss, seconds in conditions:
    cfg = evaluation.sea_state_env(base, ss, args.wave_model, seconds, scene=scene)
    env = DockGraspEnv(cfg)
    key = jax.random.fold_in(jax.random.PRNGKey(args.seed), ss + (100 if scene == "static" else 0))
    for name, pol, prm in agents:  # same key: the same cube poses and waves for each agent
      t1 = time.time()
      ep = evaluation.run_episodes(env, pol, args.episodes, cfg.horizon, key, batch=args.batch,
                                   progress=bar.update, params=prm)
      row = {"agent": name, "scene": scene, "sea_state": ss,
             "wave_model": args.wave_model if scene == "dock" else "none", "seconds": seconds,
             "current_m_s": args.current, "wall_s": time.time() - t1}
      row.update(evaluation.summarize(ep))
      rows.append(row)
      if name == "policy" and scene == "dock":
        curves[f"sea state {ss}"] = ep.distance[:8]
  bar.close()
  wall = time.time() - t0
  table = evaluation.comparison_table(rows)
  print(table)
  print(f"({wall:.1f} s wall on {jax.devices()[0].platform}; policy {path})")
  outputs = {"rows": rows, "policy": str(path), "policy_meta": {k: meta.get(k) for k in
             ("command", "git_sha", "env_steps", "grad_steps", "train_summary")},
             "device": str(jax.devices()[0]), "wall_s": wall}
  if args.json is not None:
    write_json(args.json, outputs)
  if args.md is not None:
    args.md.parent.mkdir(parents=True, exist_ok=True)
    args.md.write_text(table + "\n")
  if args.csv is not None:
    evaluation.write_csv(args.csv, rows)
  if args.plot is not None:
    reporting.plot_distance_vs_time(curves, base.ctrl_dt, args.plot / "distance_vs_time.png",
                                    title=f"policy, {args.wave_model} waves: gripper-cube distance")
    series = {name: [r for r in rows if r["agent"] == name and r["scene"] == "dock"]
              for name, _, _ in agents}
    paper = evaluation.PAPER_SUCCESS if args.wave_model == "mbzirc" else None
    reporting.plot_success_vs_sea_state(series, args.plot / "success_vs_sea_state.png", paper,
                                        title=f"{args.wave_model} waves, {args.episodes} episodes")
  if args.video is not None:
    from dockgrasp_mjx import rendering
    cfgs = [(f"policy, {args.wave_model} sea state {ss}",
             evaluation.sea_state_env(base, ss, args.wave_model, args.seconds))
            for ss in args.sea_states]
    rendering.policy_video(cfgs, policy, args.video, seed=args.seed, params=params)
    print(f"wrote {args.video}")
  return 0


def main() -> int:
  if "--video" in sys.argv:
    xla_flags.set_headless_gl()
  cmd = tyro.extras.subcommand_cli_from_dict(
      {"motion": Motion, "scripted": Scripted, "policy": Policy}, prog="eval.py")
  if isinstance(cmd, Motion):
    return run_motion(cmd)
  if isinstance(cmd, Scripted):
    return run_scripted(cmd)
  if isinstance(cmd, Policy):
    return run_policy(cmd)
  raise AssertionError(cmd)


if __name__ == "__main__":
  sys.exit(main())
