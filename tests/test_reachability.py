"""studies/arm_reach.py: the arm base on the hull against C MuJoCo, the IK residual
criterion on points of known reachability, calm water, a hull lifted out of reach, and the
per-episode summaries on hand-made flags."""

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from dockgrasp_mjx import config
from dockgrasp_mjx.physics import hydro, kinematics, scene as scene_lib
from dockgrasp_mjx.studies import arm_reach as rl, reachability

BASE_TOL_M = 1e-5  # arm-base pose from the hull qpos against C MuJoCo (float32 math)
HEIGHTS = (0.0, 0.20, 0.38)  # grasp, success lift, scripted lift target (m above rest)
OUT_OF_REACH_M = 2.5  # the arm's chain from base to grasp centre is ~1.4 m long


@pytest.fixture(scope="module")
def scene():
  return scene_lib.load_scene("dock")


@pytest.fixture(scope="module")
def mount(scene):
  return rl.ArmMount.from_scene(scene)


def region_xy():
  c = config.EnvConfig()
  (x0, x1), (y0, y1) = c.cube_region_x, c.cube_region_y
  return np.array([[(x0 + x1) / 2, (y0 + y1) / 2], [x0, y0], [x0, y1], [x1, y0], [x1, y1]])


def tilted_hull(mount, dz=0.0, roll=0.0, pitch=0.0):
  hq = np.array(mount.hull_qpos0, np.float64)
  hq[2] += dz
  hq[3:] = hydro.euler_rp_to_quat(roll, pitch)
  return hq


def test_base_pose_matches_mujoco(scene, mount):
  d = mujoco.MjData(scene.m)
  d.qpos[:] = scene.home_qpos
  hq = tilted_hull(mount, dz=0.3, roll=0.08, pitch=-0.12)
  hq[:2] = [0.2, -0.1]
  d.qpos[scene.hull_qpos : scene.hull_qpos + 7] = hq
  mujoco.mj_kinematics(scene.m, d)
  pos, rot = rl.base_pose(mount, jnp.asarray(hq, jnp.float32))
  b = scene.arm_base_body
  np.testing.assert_allclose(pos, d.xpos[b], atol=BASE_TOL_M)
  np.testing.assert_allclose(rot, d.xmat[b].reshape(3, 3), atol=BASE_TOL_M)
  # At the calm pose the arm base sits at the task frame's origin.
  pos0, _ = rl.base_pose(mount, jnp.asarray(mount.hull_qpos0, jnp.float32))
  np.testing.assert_allclose(pos0, mount.task_pos, atol=BASE_TOL_M)


def test_ik_criterion_known_points(mount):
  """A pose the arm reaches by construction (forward kinematics of joints near home, pointing
  down) passes with a tiny residual; a point out of the arm's reach and a demanded tilt that the
  wrist cannot give do not."""
  hq = jnp.asarray(mount.hull_qpos0, jnp.float32)
  seeds = jnp.asarray(np.stack([mount.home_q, mount.home_q]), jnp.float32)
  r_down = kinematics.top_grasp_rotation(jnp.float32(0.0))
  # Reachable: move the home grasp point 10 cm down and 5 cm sideways (FK of the IK'd joints).
  p_home = np.array(scene_lib.HOME_GRASP_TASK)
  target = p_home + np.array([0.0, 0.05, -0.10])
  ok = rl.solve_point(mount, hq, jnp.asarray(target, jnp.float32), r_down, seeds)
  assert bool(ok.reachable)
  assert float(ok.position_err_m) < 1e-3 and float(ok.rotation_err_rad) < 1e-2
  # The solution is within the joint limits and puts the grasp centre on the target.
  q = np.asarray(ok.q)
  assert np.all(q >= mount.chain.lower - 1e-6) and np.all(q <= mount.chain.upper + 1e-6)
  p_b, _ = rl.to_base(mount, hq, jnp.asarray(target, jnp.float32), r_down)
  np.testing.assert_allclose(kinematics.forward(mount.chain, ok.q)[0], p_b, atol=1e-3)
  # Unreachable: 2.5 m outboard of the base.
  far = rl.solve_point(
    mount, hq, jnp.asarray([OUT_OF_REACH_M, 0.0, -0.3], jnp.float32), r_down, seeds
  )
  assert not bool(far.reachable)
  assert float(far.position_err_m) > 0.5
  # The verdict is the residual criterion alone: the far point's residual e passes a position
  # tolerance just above e and fails one just below.
  e = float(far.position_err_m)
  p_far = jnp.asarray([OUT_OF_REACH_M, 0.0, -0.3], jnp.float32)
  for scale, verdict in ((1.01, True), (0.99, False)):
    tol = rl.Tolerances(position_m=scale * e, rotation_rad=4.0)
    assert bool(rl.solve_point(mount, hq, p_far, r_down, seeds, tol).reachable) is verdict


def test_calm_hull_reaches_everything(mount):
  """At the calm hull pose the grasp and both hold poses are reachable over the whole cube
  region (its centre and corners), and calm water (sea state 0) keeps the hull there."""
  points = rl.points_task(mount, region_xy(), np.array(HEIGHTS))
  solver = rl.make_solver(mount, points)
  hq = np.tile(mount.hull_qpos0, (1, 3, 1)).astype(np.float32)
  reach = solver(hq)
  assert reach.reachable.shape == (1, 3, len(points))
  assert bool(np.all(reach.reachable))
  assert float(np.max(reach.position_err_m)) < 1e-3

  cfg = config.SimConfig(scene="dock", hull=config.HullConfig(buoyancy_samples=16))

  rec = reachability.rigid_record(cfg, seconds=2.0, envs=2, key=jax.random.PRNGKey(0))
  assert rec.hull_qpos.shape == (2, 20, 7)
  np.testing.assert_allclose(rec.hull_qpos[..., 2], mount.hull_qpos0[2], atol=2e-3)
  calm = solver(rec.hull_qpos.astype(np.float32))
  assert bool(np.all(calm.reachable))
  grasp = np.asarray(calm.reachable[..., 0])
  s = rl.episode_summary(grasp, np.asarray(calm.reachable[..., 1]), 0.1)
  np.testing.assert_array_equal(s["grasp_share"], 1.0)
  np.testing.assert_array_equal(s["ideal"], True)
  np.testing.assert_allclose(s["longest_both_s"], 2.0)


@pytest.mark.parametrize("dz", [OUT_OF_REACH_M, -OUT_OF_REACH_M])
def test_hull_out_of_reach(mount, dz):
  """A hull lifted (or sunk) by more than the arm's length leaves no dock point reachable."""
  points = rl.points_task(mount, region_xy()[:1], np.array(HEIGHTS))
  solver = rl.make_solver(mount, points)
  hq = np.stack([tilted_hull(mount), tilted_hull(mount, dz=dz)])[None].astype(np.float32)
  reach = solver(hq)
  assert bool(np.all(reach.reachable[0, 0]))
  assert not bool(np.any(reach.reachable[0, 1]))
  assert float(np.min(reach.position_err_m[0, 1])) > 0.5


def test_summaries_on_known_flags():
  grasp = np.array([[1, 1, 0, 1, 1, 1, 0, 0], [0, 0, 0, 0, 0, 0, 0, 1]], bool)
  hold = np.array([[1, 1, 1, 1, 1, 0, 1, 1], [1, 1, 1, 1, 1, 1, 1, 1]], bool)
  np.testing.assert_array_equal(rl.longest_run(grasp), [3, 1])
  s = rl.episode_summary(grasp, hold, dt=0.5)
  np.testing.assert_allclose(s["grasp_share"], [5 / 8, 1 / 8])
  np.testing.assert_allclose(s["hold_share"], [7 / 8, 1.0])
  np.testing.assert_array_equal(s["hold_end"], [True, True])
  np.testing.assert_allclose(s["longest_both_s"], [1.0, 0.5])  # steps (3, 4) / step 7
  # Episode 2 reaches the grasp pose only at its last step: no time left to lift.
  np.testing.assert_array_equal(s["ideal"], [True, False])


def test_joint_rates_against_limits():
  q = np.zeros((1, 3, 6))
  q[0, 1, 0] = 0.01  # 0.1 rad/s on the azimuth at dt 0.1 s
  q[0, 2, 0] = 0.04  # 0.3 rad/s
  rate = rl.joint_rates(q, 0.1)
  np.testing.assert_allclose(rate[0, :, 0], [0.0, 0.1, 0.3])
  ok = rl.within_rates(rate, kinematics.ARM_VELOCITY_LIMITS)  # azimuth limit 0.17 rad/s
  np.testing.assert_array_equal(ok[0], [True, True, False])


def test_velocity_limited_bound():
  """The grasp pose must be followed within the rate limits for the closing time before the end."""
  limits = np.full(6, 0.2)
  reach = np.ones((2, 6), bool)
  rate = np.zeros((2, 6, 6))
  rate[1, 2, 3] = 0.5  # episode 2 breaks its tracking at step 2
  g = rl.tracked(reach, rate, limits)
  np.testing.assert_array_equal(g[0], True)
  np.testing.assert_array_equal(g[1], [True, True, False, True, True, True])
  hold_end = np.array([True, True])
  # Steps 0-4 precede the last: episode 1 has 5 tracked, episode 2 at most 2 in a row.
  np.testing.assert_array_equal(rl.ideal_with_rates(g, hold_end, 3), [True, False])
  np.testing.assert_array_equal(rl.ideal_with_rates(g, hold_end, 2), [True, True])
  np.testing.assert_array_equal(rl.ideal_with_rates(g, ~hold_end, 1), [False, False])
