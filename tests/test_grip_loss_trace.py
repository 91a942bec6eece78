"""studies/grip_loss_trace.py: the rotation measure against known rotations, and the static
hold's pad contacts against the finger servos (C MuJoCo)."""

import dataclasses

import numpy as np
import pytest

from dockgrasp_mjx.studies import grip_loss_trace as glt


def _rodrigues(axis, angle):
  a = np.asarray(axis, float) / np.linalg.norm(axis)
  k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
  return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


@pytest.mark.parametrize(
  "axis, angle",
  [((1, 0, 0), 0.3), ((0.2, -0.5, 1.0), 1.7), ((0, 1, 1), np.pi - 1e-5), ((0, 0, 1), np.pi)],
)
def test_rotation_angle_axis_recovers_a_known_rotation(axis, angle):
  got_angle, got_axis = glt.rotation_angle_axis(_rodrigues(axis, angle))
  a = np.asarray(axis, float) / np.linalg.norm(axis)
  assert got_angle == pytest.approx(angle, abs=1e-6)
  # near pi the axis' sign is arbitrary (a rotation by pi about a is one about -a)
  assert min(np.abs(got_axis - a).max(), np.abs(got_axis + a).max()) < 1e-4


def test_rotation_angle_axis_of_the_identity_is_zero():
  angle, axis = glt.rotation_angle_axis(np.eye(3))
  assert angle == 0.0 and not axis.any()


def test_static_hold_pads_lie_flat_on_the_cube_and_balance_the_finger_servos():
  hold = glt.pad_forces(None)
  pads = [c["pad"] for c in hold["contacts"]]
  assert sorted(pads) == ["pad_left"] * 4 + ["pad_right"] * 4  # the linked pads' faces: 4 corners
  for c in hold["contacts"]:
    x, _, z = c["at_in_pad_m"]
    # pad half sizes 0.015 (along the finger) x 0.019 (hinge axis): the face's corners
    assert abs(x) == pytest.approx(0.015, abs=5e-4) and abs(z) == pytest.approx(0.019, abs=5e-4)
    assert c["normal_N"] > 0
  for f in hold["fingers"].values():
    # at rest the contacts' torque about the hinge balances the servo's: -kp q (target closed,
    # below its 30 N m limit), so the squeeze grows with the cube's width
    assert f["contact_torque_Nm"] == pytest.approx(-f["servo_torque_Nm"], rel=0.02)
    assert -f["servo_torque_Nm"] == pytest.approx(
      f["servo_kp_Nm_per_rad"] * f["angle_rad"], rel=0.03
    )


def test_with_scene_changes_only_the_given_scene_fields():
  from dockgrasp_mjx import config

  cfg = config.EnvConfig()
  assert glt.with_scene(cfg, None) is cfg
  got = glt.with_scene(cfg, None, friction=0.8, mass_kg=2.0).sim.scene_params
  want = cfg.sim.scene_params
  assert (got.cube_mass_kg, got.cube_friction, got.cube_edge_m) == (2.0, 0.8, want.cube_edge_m)
  assert got.support_offset_m == want.support_offset_m
  dock = glt.with_scene(cfg, None, support_offset_m=-0.15).sim.scene_params
  assert dock == dataclasses.replace(want, support_offset_m=-0.15)
