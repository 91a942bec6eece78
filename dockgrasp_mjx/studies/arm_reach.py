"""Where the cube can be reached and held: a kinematic upper bound on any controller.

The dock, and so the cube's rest position, is fixed in the world; the arm base rides on the hull.
Given a hull trajectory (free-joint qpos over time, e.g. evaluation/motion.py `record` with the
arm held at home), each time step is checked for whether the arm can put its grasp centre at
fixed task-frame points pointing down (kinematics.top_grasp_rotation):

  height 0        the grasp pose: the grasp centre at the cube's rest centre;
  height h > 0    a hold pose h above it (the success lift 0.20 m, a controller's lift target).

A point is reachable at a time step when top-grasp IK (kinematics.solve_ik, damped least squares
clipped to the model's joint limits, seeded from the point's calm-water solution and from the
home pose, the better kept) leaves a position residual below `Tolerances.position_m` and a
rotation residual below `Tolerances.rotation_rad`. Arm self-collision and collision with the
dock are not checked, and the joints may move at any speed: what fails here no controller can
do. `joint_rates` gives the joint speeds that tracking a point exactly would need, for the
tighter bound of the servos' velocity limits (kinematics.ARM_VELOCITY_LIMITS): `tracked` says
where the arm can follow a point exactly, `ideal_with_rates` asks that of the grasp pose for as
long as the fingers take to close.

  ArmMount.from_scene(scene)          the arm base on the hull, the task frame, the chain
  make_solver(mount, points, ...)     jit((B, T, 7) hull qpos) -> Reach per (B, T, P)
  joint_rates(q, dt)                  (B, T, P, 6) finite-difference joint speeds, rad/s
  tracked, ideal_with_rates           the velocity-limited flags and bound
  episode_summary(...)                per-episode shares, end flags, longest window, bound
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from dockgrasp_mjx.physics import hydro, kinematics, scene as scene_lib


@dataclasses.dataclass(frozen=True)
class Tolerances:
  """When an IK solution counts as reaching its target.

  Attributes:
    position_m: largest grasp-centre position residual, m.
    rotation_rad: largest angle between the reached and the top-grasp rotation, rad.
    iterations: damped-least-squares iterations per seed.
  """

  position_m: float = 0.01
  rotation_rad: float = 0.1
  iterations: int = 20


@dataclasses.dataclass(frozen=True)
class ArmMount:
  """The arm on the hull and the world-fixed task frame (numpy constants).

  Attributes:
    chain: arm kinematic constants (joint limits included).
    base_pos_hull: (3,) arm-base origin in the hull frame, m.
    base_rot_hull: (3, 3) arm-base axes in the hull frame.
    task_pos: (3,) task-frame origin in the world, m.
    task_rot: (3, 3) task-frame axes in the world.
    hull_qpos0: (7,) the hull's calm-water free-joint pose.
    home_q: (6,) arm home joint angles, rad.
    rest_z: cube centre's rest height on the dock in the task frame, m.
  """

  chain: kinematics.ArmChain
  base_pos_hull: np.ndarray
  base_rot_hull: np.ndarray
  task_pos: np.ndarray
  task_rot: np.ndarray
  hull_qpos0: np.ndarray
  home_q: np.ndarray
  rest_z: float

  @classmethod
  def from_scene(cls, s: scene_lib.Scene) -> ArmMount:
    """The mount of a floating scene (the dock scene), from C MuJoCo at the hull's origin."""
    if not s.floating:
      raise ValueError(f"scene {s.name!r} has no hull; use the dock scene")
    m, d = s.m, mujoco.MjData(s.m)
    d.qpos[:] = s.home_qpos
    d.qpos[s.hull_qpos : s.hull_qpos + 7] = [0, 0, 0, 1, 0, 0, 0]  # hull frame == world frame
    mujoco.mj_kinematics(m, d)
    return cls(
      chain=s.chain,
      base_pos_hull=d.xpos[s.arm_base_body].copy(),
      base_rot_hull=d.xmat[s.arm_base_body].reshape(3, 3).copy(),
      task_pos=np.asarray(s.task_pos),
      task_rot=np.asarray(s.task_rot),
      hull_qpos0=s.home_qpos[s.hull_qpos : s.hull_qpos + 7].copy(),
      home_q=np.asarray(s.home_q),
      rest_z=float(s.support_z_task + s.cube_half_m),
    )


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class Reach:
  """IK outcome per (episode, time step, point).

  Attributes:
    q: (..., 6) joint angles, rad.
    position_err_m: (...) grasp-centre position residual, m.
    rotation_err_rad: (...) rotation residual (angle), rad.
    reachable: (...) bool, both residuals within the tolerances.
  """

  q: jax.Array
  position_err_m: jax.Array
  rotation_err_rad: jax.Array
  reachable: jax.Array


def base_pose(mount: ArmMount, hull_qpos: jax.Array) -> tuple[jax.Array, jax.Array]:
  """World position (3,) and rotation (3, 3) of the arm base for a hull free-joint qpos (7,)."""
  rot = hydro.quat_to_mat(hull_qpos[3:7])
  return hull_qpos[:3] + rot @ mount.base_pos_hull, rot @ mount.base_rot_hull


def to_base(
  mount: ArmMount, hull_qpos: jax.Array, p_task: jax.Array, r_task: jax.Array
) -> tuple[jax.Array, jax.Array]:
  """A task-frame pose (position (3,) m, rotation (3, 3)) in the arm-base frame (as
  the grasp env's control turns its target into the IK's)."""
  base_pos, base_rot = base_pose(mount, hull_qpos)
  return kinematics.task_to_base(mount.task_pos, mount.task_rot, base_pos, base_rot, p_task, r_task)


def rotation_angle(r_a: jax.Array, r_b: jax.Array) -> jax.Array:
  """Angle (rad) of the rotation between two rotation matrices."""
  c = 0.5 * (jnp.trace(r_a @ r_b.T) - 1.0)
  return jnp.arccos(jnp.clip(c, -1.0, 1.0))


def solve_point(
  mount: ArmMount,
  hull_qpos: jax.Array,
  p_task: jax.Array,
  r_task: jax.Array,
  seeds: jax.Array,
  tol: Tolerances = Tolerances(),
) -> Reach:
  """IK of one task-frame pose at one hull pose from each of `seeds` (S, 6); the solution with
  the smaller weighted residual is kept."""
  p_b, r_b = to_base(mount, hull_qpos, p_task, r_task)

  def one(q0):
    q = kinematics.solve_ik(mount.chain, q0, p_b, r_b, iterations=tol.iterations)
    p, r = kinematics.forward(mount.chain, q)
    return q, jnp.linalg.norm(p - p_b), rotation_angle(r_b, r)

  q, ep, er = jax.vmap(one)(seeds)
  best = jnp.argmin(ep / tol.position_m + er / tol.rotation_rad)
  q, ep, er = q[best], ep[best], er[best]
  return Reach(q, ep, er, (ep < tol.position_m) & (er < tol.rotation_rad))


def points_task(mount: ArmMount, xy: np.ndarray, heights_m: np.ndarray) -> np.ndarray:
  """(P, 3) task-frame points: each cube position `xy` (N, 2) at each height above the cube's
  rest centre `heights_m` (H,), ordered position-major (P = N * H)."""
  xy = np.atleast_2d(np.asarray(xy, np.float64))
  h = np.asarray(heights_m, np.float64)
  z = mount.rest_z + h
  return np.stack(
    [np.repeat(xy[:, 0], len(h)), np.repeat(xy[:, 1], len(h)), np.tile(z, len(xy))], axis=-1
  )


def calm_seeds(mount: ArmMount, points: np.ndarray, yaw: float = 0.0) -> np.ndarray:
  """(P, 2, 6) IK seeds per point: its solution at the calm hull pose (100 iterations from home)
  and the home pose."""
  r = kinematics.top_grasp_rotation(jnp.float32(yaw))
  home = jnp.asarray(mount.home_q, jnp.float32)
  qpos0 = jnp.asarray(mount.hull_qpos0, jnp.float32)

  @jax.jit
  def calm(p):
    p_b, r_b = to_base(mount, qpos0, p, r)
    return kinematics.solve_ik(mount.chain, home, p_b, r_b, iterations=100)

  q = np.asarray(jax.vmap(calm)(jnp.asarray(points, jnp.float32)))
  return np.stack([q, np.broadcast_to(mount.home_q, q.shape)], axis=1)


def make_solver(
  mount: ArmMount, points: np.ndarray, yaw: float = 0.0, tol: Tolerances = Tolerances()
):
  """jit(hull_qpos (B, T, 7)) -> Reach with (B, T, P) leaves for the task-frame `points` (P, 3)
  at gripper yaw `yaw` (rad), vmapped over points, time steps and episodes."""
  pts = jnp.asarray(points, jnp.float32)
  seeds = jnp.asarray(calm_seeds(mount, points, yaw), jnp.float32)
  r = kinematics.top_grasp_rotation(jnp.float32(yaw))

  def at_pose(hq):
    return jax.vmap(lambda p, s: solve_point(mount, hq, p, r, s, tol))(pts, seeds)

  return jax.jit(jax.vmap(jax.vmap(at_pose)))


def joint_rates(q: np.ndarray, dt: float) -> np.ndarray:
  """Backward finite differences of joint angles over time, rad/s: (B, T, ..., 6) -> same
  shape, the first step's rate 0."""
  q = np.asarray(q)
  rate = np.zeros_like(q)
  rate[:, 1:] = (q[:, 1:] - q[:, :-1]) / dt
  return rate


def within_rates(rate: np.ndarray, limits_rad_s) -> np.ndarray:
  """(B, T, ...) bool: every joint's |rate| (B, T, ..., 6) within its limit (6,) rad/s."""
  return np.all(np.abs(rate) <= np.asarray(limits_rad_s), axis=-1)


def tracked(reachable: np.ndarray, rate: np.ndarray, limits_rad_s) -> np.ndarray:
  """(B, T) bool: a point reachable at this and the previous step, the joint rates (B, T, 6)
  between them within the limits (6,) rad/s: the arm can follow it exactly."""
  ok = np.asarray(reachable, bool)
  before = np.concatenate([ok[:, :1], ok[:, :-1]], axis=1)
  return ok & before & within_rates(rate, limits_rad_s)


def ideal_with_rates(grasp_tracked: np.ndarray, hold_end: np.ndarray, close_steps: int):
  """(B,) bool: the velocity-limited ideal controller's success: the grasp pose followed within
  the joint rate limits for `close_steps` consecutive steps (the fingers' closing time) before
  the last step, and the hold pose reachable at the last."""
  return np.asarray(hold_end, bool) & (longest_run(grasp_tracked[:, :-1]) >= close_steps)


def longest_run(flags: np.ndarray) -> np.ndarray:
  """(B,) length of the longest run of True along the last axis of (B, T) flags, steps."""
  flags = np.asarray(flags, bool)
  best = np.zeros(flags.shape[0], int)
  run = np.zeros(flags.shape[0], int)
  for k in range(flags.shape[1]):
    run = np.where(flags[:, k], run + 1, 0)
    best = np.maximum(best, run)
  return best


def episode_summary(grasp: np.ndarray, hold: np.ndarray, dt: float) -> dict[str, np.ndarray]:
  """Per-episode numbers of one cube position and one hold height.

  Args:
    grasp: (B, T) bool, the grasp pose reachable at each time step.
    hold: (B, T) bool, the hold pose reachable at each time step (the last step is the
      episode's end).
    dt: time between steps, s.
  Returns:
    (B,) arrays: grasp_share and hold_share (fraction of time steps reachable), hold_end (the
    hold pose reachable at the last step), longest_both_s (longest window with both reachable,
    s) and ideal (hold_end and the grasp pose reachable at some earlier step: an ideal
    controller's success).
  """
  grasp, hold = np.asarray(grasp, bool), np.asarray(hold, bool)
  hold_end = hold[:, -1]
  return {
    "grasp_share": grasp.mean(1),
    "hold_share": hold.mean(1),
    "hold_end": hold_end,
    "longest_both_s": longest_run(grasp & hold) * dt,
    "ideal": hold_end & grasp[:, :-1].any(1),
  }
