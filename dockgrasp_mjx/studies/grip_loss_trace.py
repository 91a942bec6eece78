"""Per-step traces of a held cube lost in rough seas or from a smaller cube.

Runs the scripted baseline (or, with --checkpoint, an exported policy) at one sea state of a wave
model (the converged buoyancy points of config.BUOYANCY_SAMPLES), optionally with another cube
edge, mass, cube-gripper friction or dock height, and, for every episode whose cube was held and
lifted, records what happened while held: the cube's centre relative to the grasp centre (task
frame) and how far it slid down the pads, the cube's largest rotation in the grasp and its axis,
whether the agent lowered the held cube back to the support, and, for an episode that lost it, the
last steps before the pads let go (offsets, finger angles, the arm base's height); for an episode
that never lifted it, how far the cube moved on its support and how long one pad alone touched it.
Writes grip_loss.json into --out and prints a summary. --pad-forces also prints the pads' normal
forces (C MuJoCo) on the cube held 30 cm up in the static scene by the scripted controller.

  dockgrasp study grip_loss_trace --sea-state 3 --episodes 16 --out docs/data/grip_loss_spectral3
  dockgrasp study grip_loss_trace --wave-model mbzirc --sea-state 2 --cube-edge-m 0.06 \
    --checkpoint policies/static_sac_cpu_randomized --pad-forces --out docs/data/small_cube_mbzirc2
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import pathlib
import sys
import time

import numpy as np

from dockgrasp_mjx import config, xla_flags
from dockgrasp_mjx.studies import report


def with_scene(
  cfg: config.EnvConfig,
  edge_m: float | None,
  friction: float | None = None,
  mass_kg: float | None = None,
  support_offset_m: float | None = None,
) -> config.EnvConfig:
  """`cfg` with scene_params.cube_edge_m = edge_m, cube_friction = friction, cube_mass_kg =
  mass_kg and support_offset_m = support_offset_m (None: unchanged)."""
  given = (
    ("cube_edge_m", edge_m),
    ("cube_friction", friction),
    ("cube_mass_kg", mass_kg),
    ("support_offset_m", support_offset_m),
  )
  changes = {k: v for k, v in given if v is not None}
  if not changes:
    return cfg
  sp = dataclasses.replace(cfg.sim.scene_params, **changes)
  return dataclasses.replace(cfg, sim=dataclasses.replace(cfg.sim, scene_params=sp))


def rotation_angle_axis(r: np.ndarray) -> tuple[float, np.ndarray]:
  """Angle (rad) and unit axis of the rotation matrix r."""
  angle = float(np.arccos(np.clip((np.trace(r) - 1.0) / 2.0, -1.0, 1.0)))
  if angle < 1e-6:
    return 0.0, np.zeros(3)
  if angle > np.pi - 1e-3:  # axis from the symmetric part: r + I = 2 a a^T
    k = int(np.argmax(np.diag(r)))
    a = (r[k] + r[:, k]) / 2.0
    a[k] += 1.0
    return angle, a / np.linalg.norm(a)
  a = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
  n = np.linalg.norm(a)
  return (angle, a / n) if n > 1e-9 else (angle, np.zeros(3))


def pad_forces(
  edge_m: float | None, steps: int = 60, seed: int = 3, friction: float | None = None
) -> dict:
  """The pad-cube contacts (C MuJoCo) with the cube held by the scripted controller in the static
  scene after `steps` control steps (about 30 cm up): per contact its normal force (N), position
  in the pad's frame and along the approach axis from the grasp centre (m); per finger the servo's
  joint torque and the contacts' torque about the finger hinge (N m, balancing it at rest)."""
  import jax
  import mujoco
  from mujoco import mjx

  from dockgrasp_mjx.envs import registry
  from dockgrasp_mjx.envs.grasp import scripted

  cfg = with_scene(config.EnvConfig(), edge_m, friction)
  env = registry.make(cfg)
  s = env.scene
  step = jax.jit(lambda st: env.step(st, scripted.action(env, st)))
  st = env.reset(jax.random.PRNGKey(seed))
  for _ in range(steps):
    st = step(st)
  d = mjx.get_data(s.m, st.pipeline_state.data)
  mujoco.mj_forward(s.m, d)
  joints = {side: s.m.joint(f"finger_{side}").id for side in ("left", "right")}
  contacts, f = [], np.zeros(6)
  fingers = {}
  for side, j in joints.items():
    fingers[side] = {
      "servo_kp_Nm_per_rad": float(s.m.actuator(f"finger_{side}").gainprm[0]),
      "angle_rad": round(float(d.qpos[s.m.jnt_qposadr[j]]), 4),
      "servo_torque_Nm": round(float(d.qfrc_actuator[s.m.jnt_dofadr[j]]), 3),
      "contact_torque_Nm": 0.0,
    }
  for i in range(d.ncon):
    c = d.contact[i]
    g1, g2 = (mujoco.mj_id2name(s.m, mujoco.mjtObj.mjOBJ_GEOM, g) for g in (c.geom1, c.geom2))
    if not (g1.startswith("pad_") and g2 == "cube"):
      continue  # contacts.xml lists the pairs as (pad, cube)
    mujoco.mj_contactForce(s.m, d, i, f)
    on_pad = -(c.frame.reshape(3, 3).T @ f[:3])  # the cube's push on the pad, world frame
    side = g1.removeprefix("pad_")
    j = joints[side]
    arm = c.pos - d.xanchor[j]
    fingers[side]["contact_torque_Nm"] += float(np.cross(arm, on_pad) @ d.xaxis[j])
    at = d.geom_xmat[c.geom1].reshape(3, 3).T @ (c.pos - d.geom_xpos[c.geom1])
    along = d.site_xmat[s.grasp_site].reshape(3, 3)[:, 0] @ (c.pos - d.site_xpos[s.grasp_site])
    contacts.append(
      {
        "pad": g1,
        "normal_N": round(float(f[0]), 1),
        "at_in_pad_m": at.round(4).tolist(),
        "along_approach_from_grasp_centre_m": round(float(along), 4),
      }
    )
  for v in fingers.values():
    v["contact_torque_Nm"] = round(v["contact_torque_Nm"], 3)
  return {"contacts": contacts, "fingers": fingers}


def main(argv: list[str] | None = None) -> int:
  argv = sys.argv[1:] if argv is None else list(argv)
  ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  ap.add_argument("--wave-model", default="spectral")
  ap.add_argument("--sea-state", type=int, default=3)
  ap.add_argument("--episodes", type=int, default=16)
  ap.add_argument("--seconds", type=float, default=30.0)
  ap.add_argument("--seed", type=int, default=0)
  ap.add_argument("--cube-edge-m", type=float, default=None, help="default: the MJCF's")
  ap.add_argument("--cube-friction", type=float, default=None, help="default: the MJCF's")
  ap.add_argument("--cube-mass-kg", type=float, default=None, help="default: the MJCF's")
  ap.add_argument(
    "--support-offset-m", type=float, default=None, help="dock top height offset; default 0"
  )
  ap.add_argument("--checkpoint", type=pathlib.Path, default=None, help="default: scripted")
  ap.add_argument("--pad-forces", action="store_true", help="also the pads' forces (C MuJoCo)")
  ap.add_argument("--out", type=pathlib.Path, required=True)
  args = ap.parse_args(argv)
  xla_flags.set_cpu_flags()
  import jax
  import jax.numpy as jnp

  from dockgrasp_mjx.envs import registry
  from dockgrasp_mjx.envs.grasp import scripted
  from dockgrasp_mjx.evaluation import policies, rollouts
  from dockgrasp_mjx.run import checkpoints

  base = with_scene(
    config.EnvConfig(),
    args.cube_edge_m,
    args.cube_friction,
    args.cube_mass_kg,
    args.support_offset_m,
  )
  cfg = rollouts.sea_state_env(base, args.sea_state, args.wave_model, args.seconds)
  env = registry.make(cfg)
  s = env.scene
  if args.checkpoint is None:
    policy, params, agent = scripted.policy(), None, "scripted"
  else:
    nets, params, _ = checkpoints.load_policy(
      args.checkpoint, env.observation_size, env.action_size
    )
    policy, agent = policies.actor_policy(nets), str(args.checkpoint)

  def rec(e, st):
    d = st.pipeline_state.data
    m = e.measure(d)
    return dict(
      lift=m["lift_m"],
      both=m["touch_left"] & m["touch_right"],
      one=m["touch_left"] ^ m["touch_right"],
      cube_xy=m["p_cube"][:2],
      offset=m["p_cube"] - m["p_gripper"],
      fingers=d.qpos[s.finger_qpos],
      base_z=d.xpos[s.arm_base_body][2],
      success=st.metrics["success"],
      cube_in_grasp=m["r_gripper"].T
      @ jnp.asarray(s.task_rot).T
      @ d.xmat[s.cube_body].reshape(3, 3),
    )

  def rollout(keys):  # (B, T, ...) records
    return rollouts.recorded_rollout(env, policy, params, keys, cfg.horizon, rec)[1]

  t0 = time.time()
  keys = jax.random.split(jax.random.PRNGKey(args.seed), args.episodes)
  r = jax.tree.map(np.asarray, jax.jit(rollout)(keys))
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
      rot = r["cube_in_grasp"][i].astype(np.float64)
      turns = [rotation_angle_axis(rot[t] @ rot[first].T) for t in range(first, last + 1)]
      k = int(np.argmax([a for a, _ in turns]))
      peak = first + int(np.argmax(r["lift"][i, first:]))
      both = r["both"][i, peak:]
      ep.update(
        # the cube's largest rotation relative to the grasp (axis in the grasp site's frame:
        # x the approach axis, y the closing direction between the pads, z the finger hinges)
        largest_rotation_in_grasp_rad=round(turns[k][0], 3),
        its_axis_in_grasp_frame=turns[k][1].round(2).tolist(),
        # how far the cube's centre moved down relative to the grasp centre while held
        slid_down_pads_m=round(float(off[0, 2] - off[:, 2].min()), 4),
        # after the highest lift: both pads still on the cube while it is back below 20 cm
        lowered_while_held=bool(np.any(both & (r["lift"][i, peak:] < cfg.reward.lift_min_m))),
        end="success" if ep["success_at_end"] else ("put down" if r["both"][i, -1] else "dropped"),
      )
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
      # the first unbroken hold (a scripted controller grasps again after a drop): how long it
      # lasted and how fast the cube crept down the pads in it after its first 2 s (the lift)
      gaps = np.flatnonzero(~held[first:])
      end1 = first + (int(gaps[0]) if gaps.size else len(held) - first)
      a = first + int(2.0 / dt)
      ep.update(
        first_hold_s=round((end1 - first) * dt, 2),
        first_hold_ended_s=round(end1 * dt, 2) if end1 < len(held) else None,
        creep_down_pads_mm_s=round(
          float(r["offset"][i, a, 2] - r["offset"][i, end1 - 1, 2]) / ((end1 - 1 - a) * dt) * 1e3,
          3,
        )
        if end1 - 1 - a >= int(2.0 / dt)
        else None,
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
    else:  # never lifted: was the cube pushed along the support by one pad?
      ep.update(
        cube_moved_on_support_m=round(
          float(np.linalg.norm(r["cube_xy"][i, -1] - r["cube_xy"][i, 0])), 4
        ),
        one_pad_touch_s=round(float(r["one"][i].sum()) * dt, 2),
        cube_start_xy_m=r["cube_xy"][i, 0].round(3).tolist(),
      )
    episodes.append(ep)
  lost = [e for e in episodes if e.get("lost")]
  held_eps = [e for e in episodes if e["held"]]
  creep = [e["creep_down_pads_mm_s"] for e in held_eps if e["creep_down_pads_mm_s"] is not None]
  summary = {
    "episodes": len(episodes),
    "success_at_end": sum(e["success_at_end"] for e in episodes),
    "held_and_lifted": len(held_eps),
    "never_held_cube_moved_over_0.1_m": sum(
      e.get("cube_moved_on_support_m", 0.0) > 0.1 for e in episodes
    ),
    "lost_while_held": len(lost),
    "lowered_while_held": sum(e["lowered_while_held"] for e in held_eps),
    # how the failed episodes that had held the cube end: both pads still on it (put down below
    # 20 cm) or not (dropped); and how many of them had turned it > 0.5 rad in the grasp
    "failed_put_down": sum(e["end"] == "put down" for e in held_eps),
    "failed_dropped": sum(e["end"] == "dropped" for e in held_eps),
    "failed_after_rotating_over_0.5_rad": sum(
      not e["success_at_end"] and e["largest_rotation_in_grasp_rad"] > 0.5 for e in held_eps
    ),
    "rotated_over_0.5_rad_in_grasp": sum(
      e["largest_rotation_in_grasp_rad"] > 0.5 for e in held_eps
    ),
    "slid_down_pads_median_m": float(np.median([e["slid_down_pads_m"] for e in held_eps]))
    if held_eps
    else None,
    "first_hold_ended": sum(e["first_hold_ended_s"] is not None for e in held_eps),
    "creep_down_pads_median_mm_s": float(np.median(creep)) if creep else None,
  }
  out = {
    "command": report.study_command("grip_loss_trace", argv),
    "git": report.git_sha(),
    "date": report.timestamp(),
    "device": report.device_info(),
    "versions": report.versions(),
    "wave_model": args.wave_model,
    "sea_state": args.sea_state,
    "buoyancy_samples": cfg.sim.hull.samples(args.wave_model),
    "agent": agent,
    "cube_edge_m": args.cube_edge_m,
    "cube_friction": args.cube_friction,
    "cube_mass_kg": args.cube_mass_kg,
    "support_offset_m": args.support_offset_m,
    "summary": summary,
    "episodes": episodes,
    "wall_s": wall,
  }
  if args.pad_forces:
    out["pad_forces_static_hold"] = hold = pad_forces(args.cube_edge_m, friction=args.cube_friction)
    print(f"static hold: fingers {hold['fingers']}; pad contacts {hold['contacts']}")
  args.out.mkdir(parents=True, exist_ok=True)
  (args.out / "grip_loss.json").write_text(json.dumps(out, indent=1))
  print(f"{agent}: {summary}")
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
