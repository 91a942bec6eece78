"""Tests of dockgrasp_mjx.physics.hydro against the reference (shared/reference/mbzirc_model.md §4)."""

import math

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from scipy import integrate

from dockgrasp_mjx.physics import hydro, waves

P = hydro.HullParams()
G = 9.81
REF_MASS = 817.0  # reference §4 DERIVED: total floating mass used for the derived table, kg
REF_DRAFT = 0.183  # m
REF_HULL_Z = 0.267  # m
REF_K_HEAVE = 6.0e4  # N/m
REF_K_ROLL = 1.63e5  # N m/rad
REF_K_PITCH = 1.35e5  # N m/rad

TOL_AREA_REL = 1e-6
TOL_EQ_M = 2e-3  # reference table values are given to the mm
TOL_STIFF_REL = 0.05
TOL_FORCE_REL_F32 = 1e-5  # float32 force sums
TOL_TORQUE_NM_F32 = 0.05  # float32 torques built from ~3e3 N m terms
FD_STEP = 2e-3  # finite-difference step, m or rad


def rot_rp(roll, pitch):
  """R = Ry(pitch) Rx(roll): the roll/pitch convention of hydro.calm_equilibrium."""
  cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
  rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
  ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
  return ry @ rx


def rot_z(yaw):
  c, s = math.cos(yaw), math.sin(yaw)
  return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def buoy(z, roll=0.0, pitch=0.0, wave=None, x=0.0, y=0.0, t=0.0, p=P):
  f, tq = hydro.buoyancy(
    p,
    wave,
    jnp.array([x, y, z], jnp.float32),
    jnp.asarray(rot_rp(roll, pitch), jnp.float32),
    jnp.float32(t),
  )
  return np.asarray(f, np.float64), np.asarray(tq, np.float64)


def chord(r, s):
  """Chord length of a circle of radius r at height s above its lowest point."""
  return 2.0 * math.sqrt(max(2 * r * s - s * s, 0.0))


# ------------------------------------------------------------------------------------------------
# Segment area


def test_segment_area_analytic_values():
  for r in (0.27, 0.5):
    assert hydro.segment_area(r, 0.0, xp=np) == pytest.approx(0.0, abs=1e-15)
    assert hydro.segment_area(r, r, xp=np) == pytest.approx(math.pi * r**2 / 2, rel=TOL_AREA_REL)
    # Clamped to the simulator's range [0, r]: a dry hull gives 0, a deeper one the half circle.
    assert hydro.segment_area(r, -0.1, xp=np) == pytest.approx(0.0, abs=1e-15)
    assert hydro.segment_area(r, 2 * r, xp=np) == pytest.approx(
      math.pi * r**2 / 2, rel=TOL_AREA_REL
    )


@pytest.mark.parametrize(
  "r, h", [(0.27, 0.01), (0.27, 0.05), (0.27, 0.1), (0.27, 0.183), (0.27, 0.25), (0.5, 0.3)]
)
def test_segment_area_is_the_integral_of_the_chord(r, h):
  ref, err = integrate.quad(lambda s: chord(r, s), 0.0, h, epsabs=0.0, epsrel=1e-12, limit=200)
  assert err < 1e-10
  assert float(hydro.segment_area(r, h, xp=np)) == pytest.approx(ref, rel=TOL_AREA_REL)
  # The jnp (float32) version agrees with the numpy float64 one.
  assert float(hydro.segment_area(r, jnp.float32(h))) == pytest.approx(ref, rel=1e-5)


def test_sample_points_match_the_simulator():
  """Reference §4: 2 hulls x N samples at y = +-W/2, x = ((j - 0.5)/N - 0.5) L, j = 1..N."""
  pts = np.asarray(hydro.sample_points(P, xp=np))
  expected = {(x, y, 0.0) for x in (-1.5, 1.5) for y in (1.65, -1.65)}
  assert pts.shape == (4, 3)
  assert {tuple(np.round(p, 12)) for p in pts} == expected


# ------------------------------------------------------------------------------------------------
# Calm-water equilibrium and stiffness


@pytest.fixture(scope="module")
def ref_equilibrium():
  return hydro.calm_equilibrium(P, REF_MASS, np.zeros(3))


def test_calm_equilibrium_matches_reference(ref_equilibrium):
  z, roll, pitch = ref_equilibrium
  assert P.fluid_level_m - z == pytest.approx(REF_DRAFT, abs=TOL_EQ_M)
  assert z == pytest.approx(REF_HULL_Z, abs=TOL_EQ_M)
  assert roll == pytest.approx(0.0, abs=1e-9)
  assert pitch == pytest.approx(0.0, abs=1e-9)
  # Exact balance at the solution: 4 A_seg(draft) (L/N) rho g = M g (float64).
  area = hydro.segment_area(P.hull_radius_m, P.fluid_level_m - z, xp=np)
  fz = 4 * area * (P.length_m / P.n_samples) * P.density * P.gravity
  assert fz == pytest.approx(REF_MASS * P.gravity, rel=1e-9)


def test_buoyancy_at_equilibrium_balances_weight(ref_equilibrium):
  z, roll, pitch = ref_equilibrium
  f, tq = buoy(z, roll, pitch)
  np.testing.assert_allclose(f[:2], 0.0, atol=0)
  assert f[2] == pytest.approx(REF_MASS * G, rel=TOL_FORCE_REL_F32)
  np.testing.assert_allclose(tq, 0.0, atol=TOL_TORQUE_NM_F32)
  # Off equilibrium it does not balance (above: too little force, below: too much).
  assert buoy(z + 0.01)[0][2] < REF_MASS * G < buoy(z - 0.01)[0][2]


@pytest.mark.parametrize("com", [(0.0, 0.1, 0.3), (0.2, -0.05, 0.5), (-3.2e-5, 0.16, 0.34)])
def test_trimmed_equilibrium_balances_weight_and_moment(com):
  mass = 786.3
  com = np.array(com)
  z, roll, pitch = hydro.calm_equilibrium(P, mass, com)
  f, tq = buoy(z, roll, pitch)
  assert f[2] == pytest.approx(mass * G, rel=TOL_FORCE_REL_F32)
  # Moment about the COM (buoyancy torque is about the hull origin): tq - (R c) x F = 0.
  tq_com = tq - np.cross(rot_rp(roll, pitch) @ com, f)
  np.testing.assert_allclose(tq_com[:2], 0.0, atol=TOL_TORQUE_NM_F32)


def test_com_offset_lowers_that_side():
  z, roll, pitch = hydro.calm_equilibrium(P, REF_MASS, np.array([0.0, 0.1, 0.0]))
  assert roll < -1e-3  # R = Ry Rx(roll): a positive roll raises +y
  assert pitch == pytest.approx(0.0, abs=1e-9)
  world_z = (np.asarray(hydro.sample_points(P, xp=np)) @ rot_rp(roll, pitch).T)[:, 2]
  pts = np.asarray(hydro.sample_points(P, xp=np))
  assert world_z[pts[:, 1] > 0].max() < world_z[pts[:, 1] < 0].min()  # +y side lower
  # And a +x offset lowers the bow (+x) side.
  z, roll, pitch = hydro.calm_equilibrium(P, REF_MASS, np.array([0.1, 0.0, 0.0]))
  assert roll == pytest.approx(0.0, abs=1e-9)
  world_z = (pts @ rot_rp(roll, pitch).T)[:, 2]
  assert world_z[pts[:, 0] > 0].max() < world_z[pts[:, 0] < 0].min()
  # euler_rp_to_quat gives the same rotation as calm_equilibrium's Ry(pitch) Rx(roll).
  for r, p in ((0.1, -0.2), (-0.0076, 1e-3)):
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, hydro.euler_rp_to_quat(r, p))
    np.testing.assert_allclose(mat.reshape(3, 3), rot_rp(r, p), atol=1e-12)


def test_heave_roll_pitch_stiffness_match_reference(ref_equilibrium):
  z, _, _ = ref_equilibrium
  h = FD_STEP
  k_heave = -(buoy(z + h)[0][2] - buoy(z - h)[0][2]) / (2 * h)
  k_roll = -(buoy(z, roll=h)[1][0] - buoy(z, roll=-h)[1][0]) / (2 * h)
  k_pitch = -(buoy(z, pitch=h)[1][1] - buoy(z, pitch=-h)[1][1]) / (2 * h)
  assert k_heave == pytest.approx(REF_K_HEAVE, rel=TOL_STIFF_REL)
  assert k_roll == pytest.approx(REF_K_ROLL, rel=TOL_STIFF_REL)
  assert k_pitch == pytest.approx(REF_K_PITCH, rel=TOL_STIFF_REL)
  # And against the closed form: each point adds (L/N) rho g chord(draft) N/m of heave stiffness,
  # times y^2 (roll) or x^2 (pitch).
  k_point = (
    P.length_m / P.n_samples * P.density * P.gravity * chord(P.hull_radius_m, P.fluid_level_m - z)
  )
  assert k_heave == pytest.approx(4 * k_point, rel=1e-3)
  assert k_roll == pytest.approx(4 * k_point * 1.65**2, rel=1e-3)
  assert k_pitch == pytest.approx(4 * k_point * 1.5**2, rel=1e-3)


def test_buoyancy_uses_the_local_wave_elevation(ref_equilibrium):
  z, _, _ = ref_equilibrium
  # A uniform "wave" (k = omega = 0, no ramp) raises the water everywhere by a.
  a = 0.05
  flat = waves.WaveParams(
    amplitude=jnp.array([a]),
    omega=jnp.zeros(1),
    wavenumber=jnp.zeros(1),
    direction=jnp.zeros(1),
    phase=jnp.zeros(1),
    ramp_tau_s=jnp.asarray(0.0),
  )
  np.testing.assert_allclose(buoy(z, wave=flat)[0], buoy(z - a)[0], rtol=1e-5)
  # A zero-amplitude wave is calm water.
  calm = flat.replace(amplitude=jnp.zeros(1))
  np.testing.assert_allclose(buoy(z, wave=calm)[0], buoy(z)[0], rtol=1e-6)
  # A wave crest under the +x hull end only: more force there -> a bow-up (negative y) torque.
  wave = waves.WaveParams(
    amplitude=jnp.array([a]),
    omega=jnp.zeros(1),
    wavenumber=jnp.array([math.pi / 6.0]),
    direction=jnp.zeros(1),
    phase=jnp.array([-math.pi / 4]),
    ramp_tau_s=jnp.asarray(0.0),
  )
  eta = np.asarray(waves.elevation(wave, jnp.array([[1.5, 0.0], [-1.5, 0.0]]), 0.0))
  assert eta[0] > 0.04 and abs(eta[1]) < 1e-6
  _, tq = buoy(z, wave=wave)
  assert tq[1] < -100.0


def test_more_buoyancy_samples_average_short_waves_over_the_hull(ref_equilibrium):
  """Calm water: the level hull's buoyancy is the same for any number of sample points (the
  segments share the length equally). A 3 m wave along the hull (two wavelengths over its 6 m)
  puts the simulator's two points (x = +-1.5 m, one wavelength apart) both in its trough at
  t = 0, so the heave force is that of the whole sea a lower; with 24 points the integral over
  two wavelengths nearly cancels (0 for a force linear in the depth)."""
  import dataclasses

  z, _, _ = ref_equilibrium
  many = dataclasses.replace(P, n_samples=24)
  np.testing.assert_allclose(buoy(z, p=many)[0], buoy(z)[0], rtol=1e-5)
  a = 0.01
  wave = waves.WaveParams(
    amplitude=jnp.array([a]),
    omega=jnp.zeros(1),
    wavenumber=jnp.array([2 * math.pi / 3.0]),
    direction=jnp.zeros(1),
    phase=jnp.zeros(1),
    ramp_tau_s=jnp.asarray(0.0),
  )
  calm = buoy(z)[0][2]
  uniform_fall = buoy(z + a)[0][2] - calm  # the whole sea a lower (the hull a higher)
  two = buoy(z, wave=wave)[0][2] - calm
  avg = buoy(z, wave=wave, p=many)[0][2] - calm
  np.testing.assert_allclose(two, uniform_fall, rtol=1e-3)  # cos(k * +-1.5 m) = cos(pi) = -1
  assert uniform_fall < -500.0 and abs(avg) < 0.05 * abs(uniform_fall)


# ------------------------------------------------------------------------------------------------
# Drag


def drag(rot, lin_world, ang_body, p=P):
  f, t = hydro.drag(
    p,
    jnp.asarray(rot, jnp.float32),
    jnp.asarray(lin_world, jnp.float32),
    jnp.asarray(ang_body, jnp.float32),
  )
  return np.asarray(f, np.float64), np.asarray(t, np.float64)


LIN = np.array([51.3, 40.0, 500.0, 100.0, 100.0, 400.0])  # reference §4 drag table
QUAD = np.array([72.4, 0.0, 0.0, 0.0, 0.0, 0.0])


def expected_body_drag(nu):
  nu = np.asarray(nu, float)
  return -(LIN + QUAD * np.abs(nu)) * nu


def test_drag_surge_reference_value():
  f, t = drag(np.eye(3), [1.0, 0.0, 0.0], np.zeros(3))
  np.testing.assert_allclose(f, [-(51.3 + 72.4), 0.0, 0.0], rtol=1e-6, atol=1e-6)
  np.testing.assert_allclose(t, 0.0, atol=1e-6)
  # Quadratic term is odd in the velocity.
  f, _ = drag(np.eye(3), [-2.0, 0.0, 0.0], np.zeros(3))
  assert f[0] == pytest.approx(51.3 * 2 + 72.4 * 4, rel=1e-6)
  # Each axis with its own coefficient.
  for i in range(6):
    nu = np.zeros(6)
    nu[i] = 0.5
    f, t = drag(np.eye(3), nu[:3], nu[3:])
    np.testing.assert_allclose(np.concatenate([f, t]), expected_body_drag(nu), rtol=1e-6, atol=1e-6)


def test_drag_rotates_with_the_hull():
  rng = np.random.default_rng(3)
  for _ in range(3):
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, q)
    rot = rot.reshape(3, 3)
    nu = rng.uniform(-1.0, 1.0, 6)
    f, t = drag(rot, rot @ nu[:3], nu[3:])  # body-frame velocity nu, seen from the world
    fb = expected_body_drag(nu)
    np.testing.assert_allclose(f, rot @ fb[:3], rtol=1e-5, atol=1e-4)
    np.testing.assert_allclose(t, rot @ fb[3:], rtol=1e-5, atol=1e-4)
  # A yawed hull surging along its own x: the force points along -(its x axis) in the world.
  rot = rot_z(0.7)
  f, _ = drag(rot, rot @ [1.0, 0, 0], np.zeros(3))
  np.testing.assert_allclose(f, -(51.3 + 72.4) * rot[:, 0], rtol=1e-5, atol=1e-4)


def test_drag_is_relative_to_the_current():
  v = 0.4
  p = P.replace(current_velocity=jnp.array([v, 0.0]))
  f, t = drag(rot_z(0.3), [v, 0.0, 0.0], np.zeros(3), p=p)
  np.testing.assert_allclose(f, 0.0, atol=1e-5)
  np.testing.assert_allclose(t, 0.0, atol=1e-5)
  # A hull at rest in the current is pushed along it.
  f, _ = drag(np.eye(3), np.zeros(3), np.zeros(3), p=p)
  np.testing.assert_allclose(f, [51.3 * v + 72.4 * v * v, 0.0, 0.0], rtol=1e-5, atol=1e-5)


# ------------------------------------------------------------------------------------------------
# Station keeping


def keep(pos, rot, lin=np.zeros(3), ang=np.zeros(3), p=P):
  f, t = hydro.station_keeping(
    p,
    jnp.asarray(pos, jnp.float32),
    jnp.asarray(rot, jnp.float32),
    jnp.asarray(lin, jnp.float32),
    jnp.asarray(ang, jnp.float32),
  )
  return np.asarray(f, np.float64), np.asarray(t, np.float64)


def test_station_keeping_spring_and_damper():
  kxy = 2000.0
  cxy, cyaw = 1800.0, 4000.0
  f, t = keep([0.3, -0.2, 0.27], np.eye(3))
  np.testing.assert_allclose(f, [-kxy * 0.3, kxy * 0.2, 0.0], rtol=1e-6)
  np.testing.assert_allclose(t, 0.0, atol=1e-6)
  # Relative to the target.
  p = P.replace(keep_target=jnp.array([1.0, 2.0, 0.5]))
  f, t = keep([1.1, 2.0, 0.0], rot_z(0.5), p=p)
  np.testing.assert_allclose(f, [-kxy * 0.1, 0.0, 0.0], rtol=1e-5, atol=1e-4)
  np.testing.assert_allclose(t, 0.0, atol=1e-3)
  # Damping on the world velocity and the world yaw rate.
  f, t = keep(np.zeros(3), rot_z(0.0), lin=[0.2, -0.1, 0.5], ang=[0.0, 0.0, 0.3])
  np.testing.assert_allclose(f, [-cxy * 0.2, cxy * 0.1, 0.0], rtol=1e-6)
  np.testing.assert_allclose(t, [0.0, 0.0, -cyaw * 0.3], rtol=1e-6)
  # Body angular velocity about a tilted axis: only its world-z part is damped.
  rot = rot_rp(0.0, 1.2)  # body x = (cos 1.2, 0, -sin 1.2) in the world; yaw still 0
  _, t = keep(np.zeros(3), rot, ang=[0.3, 0.0, 0.0])
  np.testing.assert_allclose(t, [0.0, 0.0, cyaw * 0.3 * math.sin(1.2)], rtol=1e-5, atol=1e-3)


def test_station_keeping_yaw_error_wraps():
  kyaw = 4000.0
  _, t_wrapped = keep(np.zeros(3), rot_z(2 * math.pi - 0.1))
  _, t_small = keep(np.zeros(3), rot_z(-0.1))
  np.testing.assert_allclose(t_wrapped, [0.0, 0.0, kyaw * 0.1], rtol=1e-4, atol=1e-3)
  np.testing.assert_allclose(t_wrapped, t_small, rtol=1e-4, atol=1e-3)
  # Across +-pi: target 3.0, yaw -3.0 is +0.283 rad ahead, not -6.0.
  p = P.replace(keep_target=jnp.array([0.0, 0.0, 3.0]))
  _, t = keep(np.zeros(3), rot_z(-3.0), p=p)
  np.testing.assert_allclose(t[2], -kyaw * (2 * math.pi - 6.0), rtol=1e-4)


def test_hull_wrench_is_the_sum_of_its_parts(ref_equilibrium):
  z, _, _ = ref_equilibrium
  q = np.array([0.98, 0.05, -0.1, 0.15])
  q /= np.linalg.norm(q)
  rot = np.zeros(9)
  mujoco.mju_quat2Mat(rot, q)
  rot = rot.reshape(3, 3)
  np.testing.assert_allclose(hydro.quat_to_mat(jnp.asarray(q, jnp.float32)), rot, atol=1e-6)
  qpos7 = np.concatenate([[0.2, -0.1, z], q])
  qvel6 = np.array([0.3, -0.2, 0.1, 0.05, -0.02, 0.1])
  wave = waves.sample(jax.random.PRNGKey(0), "mbzirc", 2)
  t = 7.3
  w = np.asarray(
    hydro.hull_wrench(
      P, wave, jnp.asarray(qpos7, jnp.float32), jnp.asarray(qvel6, jnp.float32), jnp.float32(t)
    ),
    np.float64,
  )
  pos, rj, lin, ang = (jnp.asarray(x, jnp.float32) for x in (qpos7[:3], rot, qvel6[:3], qvel6[3:]))
  fb, tb = hydro.buoyancy(P, wave, pos, rj, jnp.float32(t))
  fd, td = hydro.drag(P, rj, lin, ang)
  fk, tk = hydro.station_keeping(P, pos, rj, lin, ang)
  np.testing.assert_allclose(w, np.concatenate([fb + fd + fk, tb + td + tk]), rtol=1e-5, atol=1e-2)
  assert w.shape == (6,)
