"""The hull's response to regular waves: heave / roll / pitch per unit wave amplitude (RAO).

The floating body is rigid: the hull with the arm held at its home pose (mass, centre of mass and
inertia summed from the dock scene's MJCF, `rigid_hull`). It is driven by the repo's own hull
forcing, `hydro.hull_wrench` with `n` buoyancy points per pontoon, or, for `points=None`, the
same cylinder-segment law integrated continuously along each pontoon (the strip-integral limit
N -> infinity, by Gauss-Legendre quadrature with `STRIP_NODES` nodes).

Two ways to get the response, which agree at small amplitude (tests/test_hull_response.py):

- `linear_rao`: the frequency-domain solution of the forcing linearised about the calm
  equilibrium (jax.jacfwd of the same wrench): (K - i w C - w^2 M) X = F, exact in the limit of a
  small wave; cheap, so it is evaluated on dense frequency grids.
- `simulated_rao`: a time simulation of the rigid body (semi-implicit Euler, `dt`) in a regular
  wave of amplitude `amplitude_m`, the response's amplitude at the wave frequency fitted (sin,
  cos and offset) over whole wave periods after `settle_s`.

A regular wave here is eta = A cos(k (x cos(b) + y sin(b)) - w t), deep water k = w^2 / g,
heading b = 0 (`HEAD`: along the hull's x axis) or pi / 2 (`BEAM`: along y). Results are
`Rao`: heave of the hull origin per unit wave amplitude (m/m) and roll / pitch per unit wave
amplitude (rad/m); `normalized` divides roll and pitch by the wave number, i.e. rotation per
unit wave slope k A, so that all three tend to 1 for long waves (the hull follows the surface).
"""

from __future__ import annotations

import dataclasses
import functools

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from dockgrasp_mjx.physics import hydro, scene as scene_lib, waves

HEAD = 0.0
"""Head seas: waves travelling along the hull's +x axis, rad."""
BEAM = float(np.pi / 2)
"""Beam seas: waves travelling along the hull's +y axis, rad."""
STRIP_NODES = 256
"""Gauss-Legendre nodes per pontoon of the strip integral (exact for waves down to ~0.1 m)."""
STRIP_EQUILIBRIUM_POINTS = 4096
"""Midpoint points per pontoon for the strip integral's calm equilibrium (error ~1e-8 m)."""


@dataclasses.dataclass(frozen=True)
class RigidHull:
  """The floating body (hull + arm + gripper at the home pose) as one rigid body.

  Attributes:
    mass_kg: total mass, kg.
    com_body: (3,) centre of mass in the hull frame, m.
    inertia_com: (3, 3) inertia about the centre of mass, hull axes, kg m^2.
  """

  mass_kg: float
  com_body: np.ndarray
  inertia_com: np.ndarray


@dataclasses.dataclass(frozen=True)
class Rao:
  """Response amplitudes per unit wave amplitude at the angular frequencies `omega`.

  Attributes:
    omega: (n,) wave angular frequencies, rad/s.
    heave: (n,) heave amplitude of the hull origin, m per m of wave amplitude.
    roll: (n,) roll amplitude, rad per m of wave amplitude.
    pitch: (n,) pitch amplitude, rad per m of wave amplitude.
  """

  omega: np.ndarray
  heave: np.ndarray
  roll: np.ndarray
  pitch: np.ndarray

  def normalized(self) -> dict[str, np.ndarray]:
    """Dimensionless RAOs: heave / A, roll / (k A), pitch / (k A) (long-wave limit 1)."""
    k = self.omega**2 / waves.G
    return {"heave": self.heave, "roll": self.roll / k, "pitch": self.pitch / k}


@functools.cache
def rigid_hull(scene: str = "dock") -> RigidHull:
  """Mass, centre of mass and inertia of the hull's subtree with the arm at home (C MuJoCo)."""
  s = scene_lib.load_scene(scene)
  m, d = s.m, mujoco.MjData(s.m)
  d.qpos[:] = s.home_qpos
  d.qpos[s.hull_qpos : s.hull_qpos + 7] = [0, 0, 0, 1, 0, 0, 0]  # hull frame == world frame
  mujoco.mj_forward(m, d)
  bodies = [b for b in range(m.nbody) if m.body_rootid[b] == s.hull_body]
  com = d.subtree_com[s.hull_body].copy()
  inertia = np.zeros((3, 3))
  for b in bodies:
    rot = d.ximat[b].reshape(3, 3)
    r = d.xipos[b] - com
    inertia += rot @ np.diag(m.body_inertia[b]) @ rot.T
    inertia += m.body_mass[b] * (r @ r * np.eye(3) - np.outer(r, r))
  return RigidHull(float(m.body_subtreemass[s.hull_body]), com, inertia)


# Forcing ---------------------------------------------------------------------------------------
def regular_wave(omega, heading_rad, amplitude_m=1.0, phase_rad=0.0) -> waves.WaveParams:
  """One deep-water sinusoid, no start-up ramp (all arguments scalars; traceable)."""
  one = lambda v: jnp.reshape(jnp.asarray(v, jnp.result_type(float)), (1,))
  return waves.WaveParams(
    amplitude=one(amplitude_m),
    omega=one(omega),
    wavenumber=one(jnp.asarray(omega) ** 2 / waves.G),
    direction=one(heading_rad),
    phase=one(phase_rad),
    ramp_tau_s=jnp.asarray(0.0, jnp.result_type(float)),
  )


def _strip_points(p: hydro.HullParams, nodes: int):
  """Hull-frame Gauss-Legendre points (2 nodes, 3) of both pontoons and their lengths (2 nodes,)."""
  xi, w = np.polynomial.legendre.leggauss(nodes)
  x, length = jnp.asarray(xi) * p.length_m / 2, jnp.asarray(w) * p.length_m / 2
  side = jnp.repeat(jnp.array([1.0, -1.0]), nodes) * p.width_m / 2
  pts = jnp.stack([jnp.tile(x, 2), side, jnp.zeros(2 * nodes)], axis=-1)
  return pts, jnp.tile(length, 2)


def wrench(p: hydro.HullParams, points: int | None, wave, qpos7, qvel6, t) -> jax.Array:
  """(6,) world wrench about the hull origin: `hydro.hull_wrench` with `points` per pontoon,
  or (None) its buoyancy integrated along the pontoons (`STRIP_NODES` Gauss-Legendre nodes)."""
  if points is not None:
    return hydro.hull_wrench(p.replace(n_samples=int(points)), wave, qpos7, qvel6, t)
  return hydro.hull_wrench(p, wave, qpos7, qvel6, t, _strip_points(p, STRIP_NODES))


def equilibrium(body: RigidHull, p: hydro.HullParams, points: int | None) -> np.ndarray:
  """(7,) hull free-joint pose in calm water (hydro.calm_equilibrium for this point count)."""
  n = STRIP_EQUILIBRIUM_POINTS if points is None else int(points)
  z, roll, pitch = hydro.calm_equilibrium(p.replace(n_samples=n), body.mass_kg, body.com_body)
  return np.concatenate([[0.0, 0.0, z], hydro.euler_rp_to_quat(roll, pitch)])


# Frequency domain ------------------------------------------------------------------------------
def _generalized_force(p, points, mass_kg, com_body, qpos0, q, qd, wave, t):
  """Wrench + weight about the hull origin at the pose displaced by q = (dx, dy, dz, small world
  rotation vector) from qpos0, velocity qd (world linear, world angular)."""
  dq = jnp.concatenate([jnp.ones(1), q[3:] / 2])
  quat = hydro.quat_mul(dq / jnp.linalg.norm(dq), qpos0[3:])
  qpos7 = jnp.concatenate([qpos0[:3] + q[:3], quat])
  rot = hydro.quat_to_mat(quat)
  qvel6 = jnp.concatenate([qd[:3], rot.T @ qd[3:]])
  w = wrench(p, points, wave, qpos7, qvel6, t)
  weight = jnp.stack([0.0, 0.0, -mass_kg * p.gravity])
  return w + jnp.concatenate([weight, jnp.cross(rot @ com_body, weight)])


def mass_matrix(body: RigidHull, qpos0) -> np.ndarray:
  """(6, 6) rigid-body mass matrix about the hull origin at pose qpos0 (world axes)."""
  rot = np.asarray(hydro.quat_to_mat(jnp.asarray(qpos0[3:])))
  c = rot @ body.com_body
  cx = np.array([[0, -c[2], c[1]], [c[2], 0, -c[0]], [-c[1], c[0], 0]])
  m = body.mass_kg
  i_origin = rot @ body.inertia_com @ rot.T + m * (c @ c * np.eye(3) - np.outer(c, c))
  return np.block([[m * np.eye(3), -m * cx], [m * cx, i_origin]])


@dataclasses.dataclass(frozen=True)
class LinearHull:
  """The hull's forcing linearised about its calm equilibrium (world axes, about the hull origin;
  coordinates: origin displacement (m) and small world rotation vector (rad)).

  Attributes:
    qpos0: (7,) calm-water free-joint pose.
    mass: (6, 6) rigid-body mass matrix, kg / kg m / kg m^2.
    damping: (6, 6) -d(wrench)/d(velocity).
    stiffness: (6, 6) -d(wrench + weight)/d(displacement).
    omega: (n,) wave angular frequencies, rad/s.
    excitation: (n, 6) complex wrench of a unit-amplitude wave: its cos part at t = 0 plus i
      times its sin part, N / N m per m of wave amplitude.
  """

  qpos0: np.ndarray
  mass: np.ndarray
  damping: np.ndarray
  stiffness: np.ndarray
  omega: np.ndarray
  excitation: np.ndarray

  def response(self) -> np.ndarray:
    """(n, 6) complex steady response X of (K - i w C - w^2 M) X = F."""
    w = self.omega[:, None, None]
    h = self.stiffness - 1j * w * self.damping - w**2 * self.mass
    return np.linalg.solve(h, self.excitation[..., None])[..., 0]


@functools.partial(jax.jit, static_argnames="points")
def _linear_parts(p, mass_kg, com_body, qpos0, omega, heading_rad, points):
  """(stiffness, damping, cos and sin parts of the unit-wave excitation at each omega)."""
  zero = jnp.zeros(6)
  gf = functools.partial(_generalized_force, p, points, mass_kg, com_body, qpos0)
  stiffness = -jax.jacfwd(lambda q: gf(q, zero, None, 0.0))(zero)
  damping = -jax.jacfwd(lambda qd: gf(zero, qd, None, 0.0))(zero)

  def excitation(w, ph):
    return jax.jacfwd(lambda a: gf(zero, zero, regular_wave(w, heading_rad, a, ph), 0.0))(0.0)

  f_cos = jax.vmap(lambda w: excitation(w, 0.0))(omega)
  f_sin = jax.vmap(lambda w: excitation(w, -jnp.pi / 2))(omega)
  return stiffness, damping, f_cos, f_sin


def linearize(
  body: RigidHull, p: hydro.HullParams, points: int | None, omega, heading_rad: float
) -> LinearHull:
  """The forcing (`wrench` + weight) linearised by jax.jacfwd about the calm equilibrium, and
  the excitation of unit regular waves of angular frequencies `omega` (rad/s) and heading."""
  qpos0 = equilibrium(body, p, points)
  omega = np.atleast_1d(np.asarray(omega, np.float64))
  parts = _linear_parts(p, body.mass_kg, body.com_body, qpos0, omega, heading_rad, points)
  stiffness, damping, f_cos, f_sin = (np.asarray(a) for a in parts)
  return LinearHull(
    qpos0=np.asarray(qpos0),
    mass=mass_matrix(body, np.asarray(qpos0)),
    damping=damping,
    stiffness=stiffness,
    omega=omega,
    excitation=f_cos + 1j * f_sin,
  )


def linear_rao(
  body: RigidHull, p: hydro.HullParams, points: int | None, omega, heading_rad: float
) -> Rao:
  """Small-amplitude RAO at the angular frequencies `omega` (rad/s): `linearize`'s response."""
  x = np.abs(linearize(body, p, points, omega, heading_rad).response())
  return Rao(
    omega=np.atleast_1d(np.asarray(omega, np.float64)), heave=x[:, 2], roll=x[:, 3], pitch=x[:, 4]
  )


# Time domain -----------------------------------------------------------------------------------
def simulate(
  body: RigidHull,
  p: hydro.HullParams,
  points: int | None,
  wave: waves.WaveParams,
  seconds: float,
  dt: float = 0.005,
  record_every: int = 10,
  qpos_start=None,
):
  """Rigid-body time simulation from rest at `qpos_start` (7,) (default: the calm equilibrium);
  jittable in `wave`.

  Newton-Euler about the centre of mass, semi-implicit Euler steps of `dt` s. Returns
  (t (T,), heave (T,), roll (T,), pitch (T,)) every `record_every` steps: the hull origin's
  height (m) and roll / pitch of R = Rz Ry Rx (rad).
  """
  qpos0 = jnp.asarray(equilibrium(body, p, points) if qpos_start is None else qpos_start)
  rot0 = hydro.quat_to_mat(qpos0[3:])
  m, cb = body.mass_kg, jnp.asarray(body.com_body)
  i_com = jnp.asarray(body.inertia_com)
  gravity = jnp.array([0.0, 0.0, -m * p.gravity])

  def step(state, _):
    c, v, quat, om, t = state  # COM position, COM velocity, quaternion, world angular velocity
    rot = hydro.quat_to_mat(quat)
    arm_c = rot @ cb
    pos = c - arm_c
    qvel6 = jnp.concatenate([v - jnp.cross(om, arm_c), rot.T @ om])
    w = wrench(p, points, wave, jnp.concatenate([pos, quat]), qvel6, t)
    torque_c = w[3:] - jnp.cross(arm_c, w[:3])
    i_w = rot @ i_com @ rot.T
    v = v + dt * (w[:3] + gravity) / m
    om = om + dt * jnp.linalg.solve(i_w, torque_c - jnp.cross(om, i_w @ om))
    quat = quat + 0.5 * dt * hydro.quat_mul(jnp.concatenate([jnp.zeros(1), om]), quat)
    quat = quat / jnp.linalg.norm(quat)
    return (c + dt * v, v, quat, om, t + dt), None

  def chunk(state, _):
    state, _ = jax.lax.scan(step, state, None, length=record_every)
    c, _, quat, _, t = state
    rot = hydro.quat_to_mat(quat)
    z = (c - rot @ cb)[2]
    return state, (t, z, jnp.arctan2(rot[2, 1], rot[2, 2]), -jnp.arcsin(rot[2, 0]))

  c0 = qpos0[:3] + rot0 @ cb
  state0 = (c0, jnp.zeros(3), qpos0[3:], jnp.zeros(3), jnp.asarray(0.0))
  _, out = jax.lax.scan(chunk, state0, None, length=int(round(seconds / (dt * record_every))))
  return out


def fit_amplitude(t, y, omega, t_from) -> float:
  """Amplitude of the omega component of y(t) for t >= t_from (least squares on 1, cos, sin)."""
  t, y = np.asarray(t), np.asarray(y)
  keep = t >= t_from
  t, y = t[keep], y[keep]
  basis = np.stack([np.ones_like(t), np.cos(omega * t), np.sin(omega * t)], axis=1)
  coef = np.linalg.lstsq(basis, y, rcond=None)[0]
  return float(np.hypot(coef[1], coef[2]))


def simulated_rao(
  body: RigidHull,
  p: hydro.HullParams,
  points: int | None,
  periods_s,
  heading_rad: float,
  amplitude_m: float = 0.05,
  settle_s: float = 30.0,
  window_s: float = 20.0,
  dt: float = 0.005,
) -> Rao:
  """RAO from time simulations (vmapped over `periods_s`) in waves of `amplitude_m` ramped in
  over 2 s: each response's amplitude fitted over the last whole wave periods spanning at least
  `window_s` (and two periods), after `settle_s`."""
  periods = np.atleast_1d(np.asarray(periods_s, np.float64))
  omega = 2 * np.pi / periods
  cycles = np.maximum(np.ceil(window_s / periods), 2)
  seconds = settle_s + float(np.max(cycles * periods))

  def one(w):
    wave = regular_wave(w, heading_rad, amplitude_m).replace(ramp_tau_s=jnp.asarray(2.0))
    return simulate(body, p, points, wave, seconds, dt)

  t, *series = (np.asarray(a) for a in jax.jit(jax.vmap(one))(jnp.asarray(omega)))
  amp = np.array(
    [
      [fit_amplitude(t[i], s[i], omega[i], t[i, -1] - cycles[i] * periods[i]) for s in series]
      for i in range(len(periods))
    ]
  )
  amp = amp / amplitude_m
  return Rao(omega=omega, heave=amp[:, 0], roll=amp[:, 1], pitch=amp[:, 2])


# The spectral wave model's band ----------------------------------------------------------------
def spectral_band(sea_state: int) -> tuple[float, float]:
  """(lowest, highest) angular frequency (rad/s) of the `spectral` model's components at the
  middle of the sea state's Hs range: [0.5, 3] x the Pierson-Moskowitz peak (waves.sample)."""
  s = waves.SEA_STATES[sea_state]
  omega_p = float(waves.pm_peak_omega(0.5 * (s.height_min_m + s.height_max_m)))
  lo, hi = waves.SPECTRAL_BAND  # the model's own band, relative to the peak
  return lo * omega_p, hi * omega_p
