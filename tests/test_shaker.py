"""The shaker test of the grip (dockgrasp_mjx/studies/shaker_rig.py): the static hold against the
servo's torque, the fingers' inertia against the measured normal force, and slip against the
Coulomb bound (C MuJoCo; docs/physics_validation.md#grip-under-base-acceleration-shaker-test)."""

from __future__ import annotations

import numpy as np
import pytest

from dockgrasp_mjx.physics import scene as scene_lib
from dockgrasp_mjx.studies import shaker_rig as shaker

CUBE_KG = 1.0
TORQUE_RTOL = 0.02  # the pads' friction and the fingers' gravity feed-forward add ~0.3%
K_RTOL = 0.15  # the finger-inertia coefficient k against the normal force's measured drop
COULOMB_RTOL = 0.05  # the shipped (elliptic) contact: the measured loss against the bound


@pytest.fixture(scope="module")
def scene():
  return scene_lib.load_scene("static")


@pytest.fixture(scope="module")
def held(scene):
  sh = shaker.build(scene)
  return sh, shaker.hold(sh, scene)


@pytest.fixture(scope="module")
def bound(held):
  sh, d0 = held
  return shaker.coulomb_slip_accel(shaker.grip(sh, d0), CUBE_KG, mu=1.0)["bound"]


def test_static_hold_normal_force_is_the_servo_torque_over_the_lever_arm(held):
  sh, d0 = held
  g = shaker.grip(sh, d0)
  assert np.all(g.contacts >= 1)
  q = d0.qpos[[sh.m.joint(j).qposadr[0] for j in ("finger_left", "finger_right")]]
  kp = sh.m.actuator_gainprm[sh.finger_act, 0]
  # The position servo at target 0 and rest: torque -kp q, inside its 30 N m force range.
  np.testing.assert_allclose(g.finger_torque_nm, -kp * q, rtol=1e-3)
  assert np.all(np.abs(g.finger_torque_nm) < sh.m.actuator_forcerange[sh.finger_act, 1])
  # Joint-space balance of each finger: N * lever = servo torque.
  np.testing.assert_allclose(g.normal_n * g.lever_m, np.abs(g.finger_torque_nm), rtol=TORQUE_RTOL)
  # The lever arm is the pad's distance from the finger axis (~0.13 m), so N ~ 150 N per pad,
  # ~30 times the cube's weight shared by the two pads.
  assert 0.10 < g.lever_m.min() and g.lever_m.max() < 0.15
  np.testing.assert_allclose(g.tangential_n.sum(), CUBE_KG * 9.81, rtol=0.05)


def test_finger_inertia_coefficient_matches_the_normal_force_drop(held):
  sh, d0 = held
  g = shaker.grip(sh, d0)
  a = 100.0
  r = shaker.shake(sh, d0, a, 5.0, cycles=2.0)
  assert not r.dropped
  # Weakest grip at the strongest downward acceleration: N = N0 - |k| a per pad.
  drop = (g.normal_n.sum() - r.min_normal_n) / 2.0 / a
  assert g.opening_n_per_ms2 < 0  # the fingers squeeze harder when the base accelerates up
  np.testing.assert_allclose(drop, abs(g.opening_n_per_ms2), rtol=K_RTOL)


def test_no_slip_well_below_the_coulomb_bound(held, bound):
  sh, d0 = held
  r = shaker.shake(sh, d0, 0.5 * bound, 5.0)
  assert not r.dropped
  assert r.slip_m < 2e-3
  np.testing.assert_allclose(r.peak_grasp_accel, 0.5 * bound, rtol=0.03)  # the drive is exact


def test_the_cube_is_lost_well_above_the_coulomb_bound(held, bound):
  sh, d0 = held
  assert shaker.shake(sh, d0, 1.25 * bound, 5.0).dropped


# The gripper-cube contact before 0.11 (pyramidal cone, solimp 0.95/0.99 with a 1 mm width):
# soft friction that creeps (docs/physics_validation.md#grip-under-base-acceleration-shaker-test).
EARLIER_CONTACT = shaker.ContactParams(
  cone="pyramidal", solimp=(0.95, 0.99, 0.001, 0.5, 2.0), solreffriction=(0.0, 0.0)
)
CREEP_MAX_MM_S = 0.15  # the shipped contact's static creep, at most


@pytest.fixture(scope="module")
def earlier_held(scene):
  sh = shaker.build(scene, contact=EARLIER_CONTACT)
  return sh, shaker.hold(sh, scene)


def _creep_mm_s(sh, d0, seconds):
  ref = shaker.reference(sh, d0, 1.0 / seconds, cycles=1.0)  # unshaken for `seconds`
  return (ref[-1, 0] - ref[0, 0]) / seconds * 1e3


@pytest.mark.parametrize("freq_hz", [0.2, 1.0, 5.0])
def test_the_shipped_contact_loses_the_cube_at_the_bound_at_every_frequency(held, bound, freq_hz):
  """Coulomb friction holds the cube up to the bound and loses it there; the shipped contact
  (elliptic cone, solimp 0.95/0.995 within 0.3 mm, friction rows damped at 350 /s) does so within
  5% from 0.2 to 5 Hz (the contact before 0.11 crept and lost it at 0.2 Hz at ~0.7 of the bound)."""
  sh, d0 = held
  measured = shaker.slip_accel(sh, d0, freq_hz, shaker.DROP_M, lo=120.0, hi=260.0, tol=2.0)
  np.testing.assert_allclose(measured, bound, rtol=COULOMB_RTOL)


def test_the_shipped_contact_creeps_several_times_slower_than_the_earlier_one(held, earlier_held):
  """Under gravity alone a Coulomb contact does not move; soft friction creeps: the shipped
  contact <= 0.15 mm/s (4.5 mm over a 30 s episode), the earlier one several times faster."""
  shipped = _creep_mm_s(*held, seconds=5.0)
  earlier = _creep_mm_s(*earlier_held, seconds=2.0)
  assert 0.0 < shipped <= CREEP_MAX_MM_S
  assert earlier > 4.0 * shipped


def test_soft_contact_displacement_below_the_bound_scales_with_amplitude_over_frequency(
  earlier_held,
):
  """MuJoCo's soft friction (the earlier contact) lets the cube move with the load even far below
  the bound (a Coulomb contact would not move at all): ~proportional to a / f."""
  sh, d0 = earlier_held
  low = shaker.shake(sh, d0, 10.0, 0.2, cycles=1.0).slip_m
  high = shaker.shake(sh, d0, 10.0, 1.0, cycles=1.0).slip_m
  double = shaker.shake(sh, d0, 20.0, 1.0, cycles=1.0).slip_m
  assert 1e-4 < high < low < 5e-3
  assert 3.5 < low / high < 6.5
  np.testing.assert_allclose(double / high, 2.0, rtol=0.15)
