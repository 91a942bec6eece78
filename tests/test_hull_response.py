"""studies/hull_rao.py: the rigid hull's response to regular waves, against closed forms
(the point sum and strip integral of a wave along the pontoon), the calm equilibrium of
hydro.py, the long-wave limit and its own time simulation."""

import numpy as np
import pytest

from dockgrasp_mjx import config
from dockgrasp_mjx.physics import hydro, sim, waves
from dockgrasp_mjx.studies import hull_rao as hr

# Tolerances (dimensionless RAO: heave / A, rotation / (k A)).
LONG_WAVE_TOL = 0.03  # heave within 3% of 1 at 12 s, of a 6 m hull (k L ~ 0.17)
STRIP_REL_TOL = 0.01  # 256 midpoint points against the Gauss-Legendre strip integral
SIM_TOL = 0.02  # time simulation (2 cm waves) against the linearised model
EQUILIBRIUM_TOL_M = 1e-4  # the settled pose against hydro.calm_equilibrium (m, rad)


@pytest.fixture(scope="module")
def body():
  return hr.rigid_hull()


@pytest.fixture(scope="module")
def params():
  return sim.hull_params(config.HullConfig())


def test_rigid_hull_is_the_scene_floating_body(body):
  from dockgrasp_mjx.physics import scene as scene_lib

  s = scene_lib.load_scene("dock")
  assert body.mass_kg == pytest.approx(s.floating_mass)
  eig = np.linalg.eigvalsh(body.inertia_com)
  assert eig.min() > 0
  # At least the hull's own inertia about its origin-centred axes (the arm only adds).
  assert np.all(np.diag(body.inertia_com) > [935.0, 1285.0, 2072.0])


@pytest.mark.parametrize("points", [2, 8, None])
def test_heave_excitation_is_the_point_sum_or_strip_integral_of_the_wave(body, params, points):
  """Head seas: F_z / K_zz = (1/N) sum_j cos(k x_j) = sin(kL/2) / (N sin(kL/2N)) for N midpoint
  points, sin(kL/2) / (kL/2) for the strip integral, with no sin part (the hull is symmetric in
  x)."""
  omega = np.array([1.0, 2.5, 4.0, 6.0])
  lin = hr.linearize(body, params, points, omega, hr.HEAD)
  half_kl = omega**2 / waves.G * params.length_m / 2
  if points is None:
    want = np.sin(half_kl) / half_kl
  else:
    want = np.sin(half_kl) / (points * np.sin(half_kl / points))
  ratio = lin.excitation[:, 2] / lin.stiffness[2, 2]
  np.testing.assert_allclose(ratio.real, want, rtol=1e-3, atol=1e-4)
  np.testing.assert_allclose(ratio.imag, 0.0, atol=1e-4)


def test_long_waves_lift_the_hull_by_the_wave(body, params):
  omega = 2 * np.pi / np.array([12.0, 60.0])
  for points in (32, None):
    for heading in (hr.HEAD, hr.BEAM):
      rao = hr.linear_rao(body, params, points, omega, heading).normalized()
      assert abs(rao["heave"][0] - 1.0) < LONG_WAVE_TOL
      assert abs(rao["heave"][1] - 1.0) < 0.005
      # the hull takes the slope of a long wave
      assert abs(rao["pitch" if heading == hr.HEAD else "roll"][1] - 1.0) < 0.02


def test_many_points_converge_to_the_strip_integral_and_two_do_not(body, params):
  omega = 2 * np.pi / np.array([0.6, 1.0, 2.0, 5.0])
  strip = hr.linear_rao(body, params, None, omega, hr.HEAD).normalized()
  fine = hr.linear_rao(body, params, 256, omega, hr.HEAD).normalized()
  two = hr.linear_rao(body, params, 2, omega, hr.HEAD).normalized()
  for r in ("heave", "pitch"):
    np.testing.assert_allclose(fine[r], strip[r], rtol=STRIP_REL_TOL, atol=1e-3)
  # 2 points 3 m apart see a 3 m wave (period 1.39 s) in phase: at 1 s and 2 s they heave the
  # hull far more than a 6 m hull averaging the wave.
  assert two["heave"][1] > 5 * strip["heave"][1]
  assert two["pitch"][2] > 1.5 * strip["pitch"][2]
  # Beam seas: every point of a pontoon sees the same wave, so N does not matter.
  beam = [hr.linear_rao(body, params, n, omega, hr.BEAM).heave for n in (2, None)]
  np.testing.assert_allclose(beam[0], beam[1], rtol=1e-3)


def test_a_uniform_rise_of_the_water_lifts_the_hull_to_its_calm_equilibrium(body, params):
  """Started 3 cm below the pose of the old water level, tilted, the simulated hull settles where
  hydro.calm_equilibrium puts it for the raised level: 2 cm higher, the same trim."""
  rise = 0.02
  start = hr.equilibrium(body, params, 2)
  start = start - np.array([0, 0, 0.03, 0, 0, 0, 0])
  start[3:] = hydro.euler_rp_to_quat(0.02, -0.01)
  raised = params.replace(fluid_level_m=params.fluid_level_m + rise)
  _, z, roll, pitch = (
    np.asarray(a) for a in hr.simulate(body, raised, 2, None, 30.0, qpos_start=start)
  )
  z_eq, roll_eq, pitch_eq = hydro.calm_equilibrium(raised, body.mass_kg, body.com_body)
  z0, roll0, pitch0 = hydro.calm_equilibrium(params, body.mass_kg, body.com_body)
  assert z_eq - z0 == pytest.approx(rise, abs=1e-9)
  assert (roll_eq, pitch_eq) == pytest.approx((roll0, pitch0), abs=1e-9)
  assert abs(z[-1] - z_eq) < EQUILIBRIUM_TOL_M
  assert abs(roll[-1] - roll_eq) < EQUILIBRIUM_TOL_M
  assert abs(pitch[-1] - pitch_eq) < EQUILIBRIUM_TOL_M
  assert z[0] - z_eq < -0.04  # it started 5 cm low


def test_simulated_response_matches_the_linearised_one(body, params):
  periods = np.array([2.0, 3.0, 5.0])
  simulated = hr.simulated_rao(
    body, params, 2, periods, hr.HEAD, amplitude_m=0.02, settle_s=20.0, window_s=5.0
  ).normalized()
  linear = hr.linear_rao(body, params, 2, 2 * np.pi / periods, hr.HEAD).normalized()
  for r in ("heave", "pitch"):
    np.testing.assert_allclose(simulated[r], linear[r], atol=SIM_TOL)
  assert linear["heave"].min() < 0.2 and linear["pitch"].max() > 0.9  # not a flat response


def test_spectral_band_is_the_model_band_at_the_middle_of_the_height_range():
  lo, hi = hr.spectral_band(2)
  omega_p = float(waves.pm_peak_omega(0.3))
  assert (lo, hi) == pytest.approx((0.5 * omega_p, 3.0 * omega_p))
  assert hr.spectral_band(4)[0] < hr.spectral_band(1)[0]  # higher seas, longer waves
