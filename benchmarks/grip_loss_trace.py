"""Per-step traces of the scripted controller losing a held cube in rough seas.

Runs the scripted baseline at one sea state of a wave model (the converged buoyancy points of
config.BUOYANCY_SAMPLES) and, for every episode whose cube was held and lifted and then lost,
records the last steps before the pads let go: the lift, the cube's centre relative to the grasp
centre (task frame), the finger angles and the arm base's height. Writes grip_loss.json (per
episode: whether and when it was lost, the offsets at the loss, the largest offset while held)
into --out and prints a summary.

  python benchmarks/grip_loss_trace.py --sea-state 3 --episodes 16 --out docs/data/grip_loss_spectral3
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys
import time

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import _common  # noqa: E402

from dockgrasp_mjx import xla_flags  # noqa: E402

xla_flags.set_cpu_flags()

import jax  # noqa: E402
import numpy as np  # noqa: E402

from dockgrasp_mjx import config  # noqa: E402
from dockgrasp_mjx.evaluation import rollouts  # noqa: E402
from dockgrasp_mjx.task import scripted  # noqa: E402
from dockgrasp_mjx.task.env import DockGraspEnv  # noqa: E402


def main(argv=None) -> int:
  ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  ap.add_argument("--wave-model", default="spectral")
  ap.add_argument("--sea-state", type=int, default=3)
  ap.add_argument("--episodes", type=int, default=16)
  ap.add_argument("--seconds", type=float, default=30.0)
  ap.add_argument("--seed", type=int, default=0)
  ap.add_argument("--out", type=pathlib.Path, required=True)
  args = ap.parse_args(argv)
  cfg = rollouts.sea_state_env(config.EnvConfig(), args.sea_state, args.wave_model, args.seconds)
  env = DockGraspEnv(cfg)
  s = env.scene

  def rec(e, st):
    d = st.pipeline_state.data
    m = e.measure(d)
    return dict(
      lift=m["lift_m"],
      both=m["touch_left"] & m["touch_right"],
      offset=m["p_cube"] - m["p_gripper"],
      fingers=d.qpos[s.finger_qpos],
      base_z=d.xpos[s.arm_base_body][2],
      success=st.metrics["success"],
    )

  t0 = time.time()
  keys = jax.random.split(jax.random.PRNGKey(args.seed), args.episodes)
  _, r = jax.jit(lambda k: scripted.rollout(env, k, cfg.horizon, record=rec))(keys)
  r = jax.tree.map(np.asarray, r)
  wall = time.time() - t0
  dt = cfg.ctrl_dt
  episodes = []
  for i in range(args.episodes):
    held = r["both"][i] & (r["lift"][i] > cfg.reward.lift_min_m)
    ep = {"success_at_end": bool(r["success"][i, -1] > 0.5), "held": bool(held.any())}
    if held.any():
      last = len(held) - 1 - int(np.argmax(held[::-1]))
      first = int(np.argmax(held))
      off = r["offset"][i, first : last + 1]
      ep.update(
        lost=last < len(held) - 1,
        held_from_s=first * dt,
        largest_offset_while_held_m=np.abs(off).max(0).round(4).tolist(),
        offset_at_grasp_m=r["offset"][i, first].round(4).tolist(),
        # after the first 2 s of the hold (the lift itself): does the cube come back down to the
        # dock while held (lift <= 0: the hull fell faster than the arm can reach down)?
        lowest_lift_while_held_m=round(
          float(r["lift"][i, first + int(2.0 / dt) : last + 1].min(initial=np.inf)), 4
        ),
        offset_z_range_while_held_m=[
          round(float(off[:, 2].min()), 4),
          round(float(off[:, 2].max()), 4),
        ],
      )
      if ep["lost"]:
        ep.update(
          lost_at_s=round((last + 1) * dt, 2),
          offset_at_loss_m=r["offset"][i, last].round(4).tolist(),
          fingers_at_loss_rad=r["fingers"][i, last].round(4).tolist(),
          lift_at_loss_m=round(float(r["lift"][i, last]), 4),
          base_z_range_m=[
            round(float(r["base_z"][i].min()), 3),
            round(float(r["base_z"][i].max()), 3),
          ],
        )
    episodes.append(ep)
  lost = [e for e in episodes if e.get("lost")]
  out = {
    "command": _common.command(),
    "git": _common.git_sha(),
    "date": _common.timestamp(),
    "device": _common.device_info(),
    "versions": _common.versions(),
    "wave_model": args.wave_model,
    "sea_state": args.sea_state,
    "buoyancy_samples": cfg.sim.hull.samples(args.wave_model),
    "episodes": episodes,
    "wall_s": wall,
  }
  args.out.mkdir(parents=True, exist_ok=True)
  (args.out / "grip_loss.json").write_text(json.dumps(out, indent=1))
  print(
    f"{len(episodes)} episodes: {sum(e['held'] for e in episodes)} held and lifted, {len(lost)} lost"
  )
  for e in lost:
    print(
      f"  lost at {e['lost_at_s']} s: cube - grasp centre {e['offset_at_loss_m']} m, fingers "
      f"{e['fingers_at_loss_rad']} rad (centred 0.10 m cube: ~0.38), lift {e['lift_at_loss_m']} m; "
      f"while held: lowest lift {e['lowest_lift_while_held_m']} m, cube z - grasp z "
      f"{e['offset_z_range_while_held_m']} m"
    )
  print(f"wrote {args.out / 'grip_loss.json'} ({wall:.0f} s)")
  return 0


if __name__ == "__main__":
  sys.exit(main())
