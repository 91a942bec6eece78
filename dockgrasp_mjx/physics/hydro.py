"""Hull forcing: buoyancy against the local wave elevation, body-frame drag, station keeping, current.

All functions are pure JAX and return a wrench in the world frame about the hull's centre of mass
(the hull body's origin), ready for `xfrc_applied`. Numbers are the MBZIRC simulator's
(`reference/mbzirc_model.md` §4) unless marked as ours.

The current is a HullParams field; a current that varies between episodes or drifts in direction
(CurrentParams, drawn at reset) is written into it by sim.py before every substep.

Buoyancy (the simulator's Surface plugin): 2 hulls x `n_samples` points in the hull frame at
y = +-width/2, x = ((j + 0.5)/N - 0.5) * length, z = 0; at each point
dz = clip(fluid_level + eta(x, y, t) - z_point, 0, r), and a vertical world force
A_seg(r, dz) * (length / N) * rho * g, with A_seg(r, h) = r^2 acos((r - h)/r) - (r - h) sqrt(2 r h - h^2).
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from dockgrasp_mjx.physics import waves


@struct.dataclass
class HullParams:
  """Hydrodynamic constants of the USV.

  Attributes:
    fluid_level_m: height of the buoyancy water level above world z = 0 at the sample points' frame (0.45).
    hull_radius_m: pontoon radius of the cylinder-segment formula (0.27).
    length_m: vehicle length of the buoyancy model (6).
    width_m: vehicle width: sample points at y = +-width/2 (3.3).
    n_samples: sample points per hull (2): static.
    density: water density, kg/m^3 (997.7735).
    gravity: m/s^2 (9.81).
    drag_linear: (6,) surge, sway, heave, roll, pitch, yaw linear drag, N s/m or N m s/rad.
    drag_quadratic: (6,) quadratic drag, N s^2/m^2 or N m s^2/rad^2.
    keep_stiffness: (3,) station-keeping stiffness in world x, y (N/m) and yaw (N m/rad). Ours.
    keep_damping: (3,) station-keeping damping in x, y (N s/m) and yaw (N m s/rad). Ours.
    keep_target: (3,) held x, y (m) and yaw (rad) of the hull origin.
    current_velocity: (2,) uniform water current in world x, y, m/s.
  """

  fluid_level_m: float = 0.45
  hull_radius_m: float = 0.27
  length_m: float = 6.0
  width_m: float = 3.3
  n_samples: int = struct.field(pytree_node=False, default=2)
  density: float = 997.7735
  gravity: float = 9.81
  drag_linear: jax.Array = dataclasses.field(
    default_factory=lambda: jnp.array([51.3, 40.0, 500.0, 100.0, 100.0, 400.0])
  )
  drag_quadratic: jax.Array = dataclasses.field(
    default_factory=lambda: jnp.array([72.4, 0.0, 0.0, 0.0, 0.0, 0.0])
  )
  keep_stiffness: jax.Array = dataclasses.field(
    default_factory=lambda: jnp.array([2000.0, 2000.0, 4000.0])
  )
  keep_damping: jax.Array = dataclasses.field(
    default_factory=lambda: jnp.array([1800.0, 1800.0, 4000.0])
  )
  keep_target: jax.Array = dataclasses.field(default_factory=lambda: jnp.zeros(3))
  current_velocity: jax.Array = dataclasses.field(default_factory=lambda: jnp.zeros(2))


@struct.dataclass
class CurrentParams:
  """One environment's uniform water current, drawn at reset (all scalars).

  Direction(t) = direction_rad + drift_rad * sin(omega * t + phase_rad); velocity = speed *
  (cos, sin) of it, in the world xy plane.

  Attributes:
    speed_m_s: current speed, m/s.
    direction_rad: base direction, rad from +x.
    drift_rad: amplitude of the slow direction variation, rad.
    omega: angular frequency of the variation, rad/s (2 pi / period).
    phase_rad: phase of the variation, rad.
  """

  speed_m_s: jax.Array
  direction_rad: jax.Array
  drift_rad: jax.Array
  omega: jax.Array
  phase_rad: jax.Array


def current_direction(c: CurrentParams, t: jax.Array) -> jax.Array:
  """Current direction at time t (s), rad from +x."""
  return c.direction_rad + c.drift_rad * jnp.sin(c.omega * t + c.phase_rad)


def current_velocity(c: CurrentParams, t: jax.Array) -> jax.Array:
  """(2,) current velocity in world x, y at time t (s), m/s."""
  a = current_direction(c, t)
  return c.speed_m_s * jnp.stack([jnp.cos(a), jnp.sin(a)])


def sample_points(p: HullParams, xp=jnp):
  """(2 * n_samples, 3) buoyancy sample points in the hull frame, m."""
  n = p.n_samples
  xs = [((j + 0.5) / n - 0.5) * p.length_m for j in range(n)]
  pts = [[x, s * p.width_m / 2, 0.0] for s in (1.0, -1.0) for x in xs]
  return xp.asarray(pts)


def segment_area(r, h, xp=jnp):
  """Area (m^2) of a circle segment of height h (0 <= h <= r) of a circle of radius r."""
  h = xp.clip(h, 0.0, r)
  return r**2 * xp.arccos((r - h) / r) - (r - h) * xp.sqrt(xp.maximum(2 * r * h - h**2, 0.0))


def quat_to_mat(q: jax.Array) -> jax.Array:
  """Rotation matrix of a unit quaternion (w, x, y, z)."""
  w, x, y, z = q
  return jnp.array(
    [
      [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
      [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
      [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ]
  )


def buoyancy(
  p: HullParams,
  wave: waves.WaveParams | None,
  pos: jax.Array,
  rot: jax.Array,
  t: jax.Array,
  points=None,
):
  """Buoyancy wrench (force (3,), torque (3,)), world frame, about the hull origin.

  Args:
    p: hull constants.
    wave: wave parameters (None: calm water).
    pos: (3,) hull origin in the world, m.
    rot: (3, 3) hull rotation.
    t: simulation time, s.
    points: (hull-frame points (n, 3), pontoon length each stands for (n,)) in place of
      sample_points(p) at length_m / n_samples each (a quadrature of the strip integral).
  """
  if points is None:
    pts_hull, length = sample_points(p), p.length_m / p.n_samples
  else:
    pts_hull, length = points
  arm = pts_hull @ rot.T  # (n, 3) lever arms in the world frame
  pts = pos + arm
  eta = jnp.zeros(pts.shape[0]) if wave is None else waves.elevation(wave, pts[:, :2], t)
  depth = jnp.clip(p.fluid_level_m + eta - pts[:, 2], 0.0, p.hull_radius_m)
  fz = segment_area(p.hull_radius_m, depth) * length * p.density * p.gravity
  forces = jnp.stack([jnp.zeros_like(fz), jnp.zeros_like(fz), fz], axis=-1)
  return forces.sum(0), jnp.cross(arm, forces).sum(0)


def drag(
  p: HullParams, rot: jax.Array, lin_vel_world: jax.Array, ang_vel_body: jax.Array
) -> tuple[jax.Array, jax.Array]:
  """Diagonal linear + quadratic drag on the velocity relative to the current (world wrench)."""
  current = jnp.array([p.current_velocity[0], p.current_velocity[1], 0.0])
  nu = jnp.concatenate([rot.T @ (lin_vel_world - current), ang_vel_body])
  f_body = -(p.drag_linear + p.drag_quadratic * jnp.abs(nu)) * nu
  return rot @ f_body[:3], rot @ f_body[3:]


def yaw_of(rot: jax.Array) -> jax.Array:
  return jnp.arctan2(rot[1, 0], rot[0, 0])


def station_keeping(
  p: HullParams, pos: jax.Array, rot: jax.Array, lin_vel_world: jax.Array, ang_vel_body: jax.Array
) -> tuple[jax.Array, jax.Array]:
  """Horizontal spring-damper holding x, y and yaw (mooring / dynamic positioning), world wrench."""
  yaw_err = jnp.angle(jnp.exp(1j * (yaw_of(rot) - p.keep_target[2])))
  yaw_rate = (rot @ ang_vel_body)[2]
  fx = -p.keep_stiffness[0] * (pos[0] - p.keep_target[0]) - p.keep_damping[0] * lin_vel_world[0]
  fy = -p.keep_stiffness[1] * (pos[1] - p.keep_target[1]) - p.keep_damping[1] * lin_vel_world[1]
  tz = -p.keep_stiffness[2] * yaw_err - p.keep_damping[2] * yaw_rate
  return jnp.array([fx, fy, 0.0]), jnp.array([0.0, 0.0, tz])


def hull_wrench(
  p: HullParams,
  wave: waves.WaveParams | None,
  qpos7: jax.Array,
  qvel6: jax.Array,
  t: jax.Array,
  points=None,
) -> jax.Array:
  """Total hull wrench (6,) = (force, torque) in the world frame about the hull origin.

  Args:
    p: hull constants.
    wave: wave parameters of this environment (None: calm).
    qpos7: free-joint position (x, y, z, qw, qx, qy, qz).
    qvel6: free-joint velocity (world linear m/s, body angular rad/s), MuJoCo's convention.
    t: simulation time, s.
    points: buoyancy's `points` (None: p's sample points).
  """
  pos, rot = qpos7[:3], quat_to_mat(qpos7[3:7])
  lin, ang = qvel6[:3], qvel6[3:6]
  fb, tb = buoyancy(p, wave, pos, rot, t, points)
  fd, td = drag(p, rot, lin, ang)
  fk, tk = station_keeping(p, pos, rot, lin, ang)
  return jnp.concatenate([fb + fd + fk, tb + td + tk])


# ---------------------------------------------------------------------------------------------
# Calm-water equilibrium (numpy): the analytic reference for tests and the hull's initial pose.


def _rot_rp(roll: float, pitch: float) -> np.ndarray:
  cr, sr, cp, sp = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch)
  rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
  ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
  return ry @ rx


def calm_equilibrium(
  p: HullParams, mass_kg: float, com_body: np.ndarray, iterations: int = 50
) -> tuple[float, float, float]:
  """Hull origin height z (m), roll and pitch (rad) where buoyancy balances weight in still water.

  Solves  sum F_i = M g  and  sum (p_i - c) x F_i = 0 (x, y components)  by Newton's method on the
  simulator's formula, for total floating mass M and its centre of mass `com_body` in the hull frame.
  """
  pts_b = np.asarray(sample_points(p, xp=np))
  r, seg = p.hull_radius_m, p.length_m / p.n_samples * p.density * p.gravity
  com_body = np.asarray(com_body, dtype=np.float64)

  def residual(u):
    z, roll, pitch = u
    rot = _rot_rp(roll, pitch)
    arm = pts_b @ rot.T
    depth = np.clip(p.fluid_level_m - (z + arm[:, 2]), 0.0, r)
    fz = np.asarray(segment_area(r, depth, xp=np)) * seg
    lever = arm - rot @ com_body
    tx = np.sum(lever[:, 1] * fz)
    ty = -np.sum(lever[:, 0] * fz)
    return np.array([(fz.sum() - mass_kg * p.gravity) / (mass_kg * p.gravity), tx / 1e4, ty / 1e4])

  u = np.array([p.fluid_level_m - 0.5 * r, 0.0, 0.0])
  for _ in range(iterations):
    f = residual(u)
    jac = np.empty((3, 3))
    for k in range(3):
      du = np.zeros(3)
      du[k] = 1e-7
      jac[:, k] = (residual(u + du) - f) / 1e-7
    u = u - np.linalg.solve(jac, f)
  if np.abs(residual(u)).max() > 1e-9:
    raise RuntimeError(f"calm-water equilibrium did not converge: residual {residual(u)}")
  return float(u[0]), float(u[1]), float(u[2])


def euler_rp_to_quat(roll: float, pitch: float) -> np.ndarray:
  """Quaternion (w, x, y, z) of R = Ry(pitch) Rx(roll), the rotation `calm_equilibrium` uses."""
  qx = np.array([np.cos(roll / 2), np.sin(roll / 2), 0.0, 0.0])
  qy = np.array([np.cos(pitch / 2), 0.0, np.sin(pitch / 2), 0.0])
  return quat_mul(qy, qx, np)


def quat_mul(a, b, xp=jnp):
  """Hamilton product a b of quaternions (w, x, y, z) (`xp`: jnp or np)."""
  w1, x1, y1, z1 = a
  w2, x2, y2, z2 = b
  return xp.stack(
    [
      w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
      w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
      w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
      w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
    ]
  )
