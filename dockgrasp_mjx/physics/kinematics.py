"""Forward kinematics of the Oberon7 chain and top-grasp inverse kinematics (pure JAX).

The chain constants (joint origins, orientations and axes) are read once from the compiled MuJoCo
model, so the MJCF in `assets/mjcf/oberon7.xml` is their only source. Poses are 4x4-free:
a position (3,) and a rotation matrix (3, 3).

Frames:
  arm base   the `arm_base` body (the azimuth axis, the SDF `arm_mount_point`).
  grasp      the `grasp_center` site: midpoint of the closed finger pads, 0.1817 m along the
             end-effector's +x (the approach axis).
  task       gravity-aligned frame at the arm base's calm-water position (scene.py); the gripper
             "points down" when its approach axis is -z of the task frame.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

ARM_JOINTS = ("azimuth", "shoulder", "elbow", "roll", "pitch", "wrist")
ARM_BODIES = ("shoulder_link", "upper_arm", "elbow_link", "forearm", "wrist_link", "end_effector")
FINGER_JOINTS = ("finger_left", "finger_right")
# The pads' hinges, each held at its finger's angle by a joint equality (oberon7_actuators.xml).
PAD_JOINTS = ("pad_hinge_left", "pad_hinge_right")

# Oberon7 joint velocity limits, rad/s (reference §1 / §3): azimuth..wrist, then both fingers.
ARM_VELOCITY_LIMITS = (0.17, 0.17, 0.15, 0.25, 0.30, 0.15)
FINGER_VELOCITY_LIMIT = 0.15
FINGER_OPEN_RAD = 1.047092831


def _quat_to_mat(q: np.ndarray) -> np.ndarray:
  m = np.zeros(9)
  mujoco.mju_quat2Mat(m, np.asarray(q, dtype=np.float64))
  return m.reshape(3, 3)


@dataclasses.dataclass(frozen=True)
class ArmChain:
  """Constant description of the six-joint chain, in numpy, read from the MuJoCo model.

  Attributes:
    pos: (6, 3) body origin of each link in its parent's frame, m.
    rot: (6, 3, 3) rotation of each link frame relative to its parent at q = 0.
    axis: (6, 3) joint axis in the link frame.
    grasp_pos: (3,) grasp centre in the end-effector frame, m.
    lower: (6,) joint lower limits, rad.
    upper: (6,) joint upper limits, rad.
  """

  pos: np.ndarray
  rot: np.ndarray
  axis: np.ndarray
  grasp_pos: np.ndarray
  lower: np.ndarray
  upper: np.ndarray

  @classmethod
  def from_model(cls, m: mujoco.MjModel) -> ArmChain:
    pos, rot, axis, lo, hi = [], [], [], [], []
    for body, joint in zip(ARM_BODIES, ARM_JOINTS):
      b = m.body(body)
      j = m.joint(joint)
      pos.append(np.array(b.pos))
      rot.append(_quat_to_mat(b.quat))
      axis.append(np.array(j.axis))
      lo.append(j.range[0])
      hi.append(j.range[1])
    site = m.site("grasp_center")
    if m.site_bodyid[site.id] != m.body("end_effector").id:
      raise ValueError("grasp_center must be a site of the end_effector body")
    return cls(
      np.array(pos), np.array(rot), np.array(axis), np.array(site.pos), np.array(lo), np.array(hi)
    )


def _axis_angle(axis: jax.Array, angle: jax.Array) -> jax.Array:
  """Rotation matrix of `angle` (rad) about the unit `axis` (Rodrigues)."""
  x, y, z = axis
  k = jnp.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
  return jnp.eye(3) + jnp.sin(angle) * k + (1.0 - jnp.cos(angle)) * (k @ k)


def forward(chain: ArmChain, q: jax.Array) -> tuple[jax.Array, jax.Array]:
  """Grasp-centre pose in the arm-base frame.

  Args:
    chain: the arm constants.
    q: (6,) arm joint angles, rad.
  Returns:
    (position (3,) m, rotation (3, 3)) of the grasp frame (end-effector axes) in the arm base frame.
  """
  p = jnp.zeros(3)
  r = jnp.eye(3)
  for i in range(len(ARM_JOINTS)):
    p = p + r @ chain.pos[i]
    r = r @ chain.rot[i] @ _axis_angle(jnp.asarray(chain.axis[i]), q[i])
  return p + r @ chain.grasp_pos, r


def rot_z(yaw: jax.Array) -> jax.Array:
  c, s = jnp.cos(yaw), jnp.sin(yaw)
  return jnp.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


# Grasp frame pointing down with zero yaw: approach axis (x) = -z, finger axis (y) = +y.
DOWN = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])


def top_grasp_rotation(yaw: jax.Array) -> jax.Array:
  """Grasp-frame rotation (task frame) pointing down, rotated by `yaw` (rad) about the vertical."""
  return rot_z(yaw) @ DOWN


def gripper_yaw(r: jax.Array) -> jax.Array:
  """Yaw (rad) of a grasp-frame rotation: the heading of its finger (y) axis minus pi/2."""
  return jnp.arctan2(-r[0, 1], r[1, 1])


def rotation_error(r_target: jax.Array, r: jax.Array) -> jax.Array:
  """Small-angle rotation vector (3,) taking r to r_target, in the frame of both."""
  e = r_target @ r.T
  return 0.5 * jnp.array([e[2, 1] - e[1, 2], e[0, 2] - e[2, 0], e[1, 0] - e[0, 1]])


def task_to_base(task_pos, task_rot, base_pos, base_rot, p_task, r_task):
  """A task-frame pose (position (3,) m, rotation (3, 3)) in the arm-base frame, given the task
  frame's and the arm base's world poses: the target that solve_ik takes."""
  p_base = base_rot.T @ (task_pos + task_rot @ p_task - base_pos)
  return p_base, base_rot.T @ task_rot @ r_task


def solve_ik(
  chain: ArmChain,
  q0: jax.Array,
  target_pos: jax.Array,
  target_rot: jax.Array,
  iterations: int = 8,
  damping: float = 1e-2,
  rot_weight: float = 0.3,
) -> jax.Array:
  """Damped-least-squares IK for the grasp pose, expressed in the arm-base frame.

  Args:
    chain: the arm constants.
    q0: (6,) starting joint angles (the current ones), rad.
    target_pos: (3,) target grasp-centre position in the arm-base frame, m.
    target_rot: (3, 3) target grasp rotation in the arm-base frame.
    iterations: Gauss-Newton steps (unrolled; a few suffice for small control steps).
    damping: DLS damping lambda (m).
    rot_weight: metres per radian weighting orientation against position error.
  Returns:
    (6,) joint angles within the joint limits, rad.
  """
  lower = jnp.asarray(chain.lower)
  upper = jnp.asarray(chain.upper)
  w = jnp.array([1.0, 1.0, 1.0, rot_weight, rot_weight, rot_weight])

  def residual(q):
    p, r = forward(chain, q)
    return jnp.concatenate([target_pos - p, rotation_error(target_rot, r)]) * w

  def body(q, _):
    e = residual(q)
    jac = -jax.jacfwd(residual)(q)
    jjt = jac @ jac.T + (damping**2) * jnp.eye(6)
    dq = jac.T @ jnp.linalg.solve(jjt, e)
    return jnp.clip(q + dq, lower, upper), None

  q, _ = jax.lax.scan(body, jnp.clip(q0, lower, upper), None, length=iterations)
  return q


def rate_limit(
  q_target: jax.Array, q_current: jax.Array, max_rate: jax.Array, dt: float
) -> jax.Array:
  """Moves q_current toward q_target by at most max_rate * dt per joint (rad/s, s)."""
  step = jnp.clip(q_target - q_current, -max_rate * dt, max_rate * dt)
  return q_current + step
