"""DockGraspEnv: observation layout and stacking, resets, determinism, done flags, IK tracking,
the scripted controller, and config errors."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from dockgrasp_mjx import config, presets
from dockgrasp_mjx.envs.grasp import env as env_lib, scripted
from dockgrasp_mjx.evaluation import rollouts
from dockgrasp_mjx.physics import kinematics, scene

H = 5  # short horizon for the flag tests


@pytest.fixture(scope="module")
def env():
  return env_lib.DockGraspEnv(config.EnvConfig(horizon=H))


@pytest.fixture(scope="module")
def reset_b(env):
  return jax.jit(jax.vmap(env.reset))


@pytest.fixture(scope="module")
def step_b(env):
  return jax.jit(jax.vmap(env.step))


@pytest.fixture(scope="module")
def scripted_run(env):
  """4 static episodes of 100 control steps with the scripted controller (run twice)."""

  def rec(e, s):
    return s.metrics["success"], s.metrics["lift_m"], s.obs

  run = jax.jit(lambda k: rollouts.recorded_rollout(env, scripted.policy(), None, k, 100, rec))
  keys = jax.random.split(jax.random.PRNGKey(7), 4)
  return jax.device_get(run(keys)), jax.device_get(run(keys))


def test_observation_layout():
  sl = env_lib.obs_slices()
  assert env_lib.FRAME_SIZE == 10 and env_lib.OBS_SIZE == 30 and env_lib.ACTION_SIZE == 5
  assert [k for k, _ in env_lib.OBS_FIELDS] == [
    "p_cube",
    "p_gripper",
    "distance",
    "g_state",
    "psi_gripper",
    "psi_cube",
  ]
  assert sl["p_cube"] == slice(0, 3) and sl["p_gripper"] == slice(3, 6)
  assert sl["distance"] == slice(6, 7) and sl["psi_cube"] == slice(9, 10)


def test_reset_observation_matches_the_state(env, reset_b):
  keys = jax.random.split(jax.random.PRNGKey(0), 8)
  st = reset_b(keys)
  obs = np.asarray(st.obs)
  sl = env_lib.obs_slices()
  np.testing.assert_array_equal(obs[:, :10], obs[:, 10:20])  # stacked copies of frame 0
  np.testing.assert_array_equal(obs[:, :10], obs[:, 20:30])
  s = env.scene
  d = st.pipeline_state.data
  cube_w = np.asarray(d.xpos[:, s.cube_body])
  cube_t = (cube_w - s.task_pos) @ s.task_rot
  np.testing.assert_allclose(obs[:, sl["p_cube"]], cube_t, atol=1e-5)
  np.testing.assert_allclose(
    obs[:, sl["p_gripper"]], np.tile(scene.HOME_GRASP_TASK, (8, 1)), atol=2e-3
  )
  dist = np.linalg.norm(obs[:, sl["p_cube"]] - obs[:, sl["p_gripper"]], axis=1)
  np.testing.assert_allclose(obs[:, 6], dist, atol=1e-5)
  np.testing.assert_allclose(obs[:, 7], 1.0, atol=1e-3)  # fingers open
  assert np.all(np.abs(obs[:, 9]) <= np.pi / 4 + 1e-6)  # cube yaw modulo pi/2


@pytest.mark.slow
def test_reset_without_a_full_forward_changes_nothing(env, reset_b, step_b, monkeypatch):
  """sim.reset runs mjx.kinematics, not mjx.forward: the observation and the next two steps are
  those of the same reset with a full forward, to float32 rounding (XLA fuses the two programs
  differently: gripper z 2.5e-8 vs 2.1e-8 m)."""
  import types

  from dockgrasp_mjx.physics import sim as sim_lib
  from dockgrasp_mjx.physics.mjx_import import mjx

  keys = jax.random.split(jax.random.PRNGKey(5), 4)
  st = reset_b(keys)
  monkeypatch.setattr(
    sim_lib, "mjx", types.SimpleNamespace(**dict(vars(mjx), kinematics=mjx.forward))
  )
  full = jax.jit(jax.vmap(env.reset))(keys)  # traced now: its reset runs mjx.forward
  monkeypatch.undo()
  assert not np.array_equal(
    np.asarray(st.pipeline_state.data.qacc), np.asarray(full.pipeline_state.data.qacc)
  )  # the forward did run
  np.testing.assert_allclose(np.asarray(st.obs), np.asarray(full.obs), rtol=1e-6, atol=1e-7)
  a = jnp.tile(jnp.array([0.4, -0.2, -1.0, 0.3, -0.5]), (4, 1))
  for _ in range(2):
    st, full = step_b(st, a), step_b(full, a)
    np.testing.assert_allclose(np.asarray(st.obs), np.asarray(full.obs), rtol=1e-5, atol=1e-6)
    for f in ("qpos", "qvel", "ctrl"):
      np.testing.assert_allclose(
        np.asarray(getattr(st.pipeline_state.data, f)),
        np.asarray(getattr(full.pipeline_state.data, f)),
        rtol=1e-5,
        atol=1e-6,
        err_msg=f,
      )


def test_reset_distribution_inside_region(env, reset_b):
  keys = jax.random.split(jax.random.PRNGKey(1), 256)
  st = reset_b(keys)
  p = np.asarray(st.obs[:, 0:3])
  cfg = env.cfg
  assert np.all(p[:, 0] >= cfg.cube_region_x[0]) and np.all(p[:, 0] <= cfg.cube_region_x[1])
  assert np.all(p[:, 1] >= cfg.cube_region_y[0]) and np.all(p[:, 1] <= cfg.cube_region_y[1])
  np.testing.assert_allclose(p[:, 2], env.scene.support_z_task + 0.05, atol=2e-4)
  # spread over the region (uniform: a quarter of the range on each side of the centre)
  assert np.ptp(p[:, 0]) > 0.8 * (cfg.cube_region_x[1] - cfg.cube_region_x[0])
  assert np.ptp(p[:, 1]) > 0.8 * (cfg.cube_region_y[1] - cfg.cube_region_y[0])
  yaw = np.asarray(st.obs[:, 9])
  assert np.ptp(yaw) > 1.2  # covers most of [-pi/4, pi/4)


@pytest.mark.slow
def test_stacking_and_flags_over_an_episode(env, reset_b, step_b):
  keys = jax.random.split(jax.random.PRNGKey(2), 2)
  st = reset_b(keys)
  a = jnp.tile(jnp.array([0.5, -0.3, -1.0, 0.2, 1.0]), (2, 1))
  prev = np.asarray(st.obs)
  for t in range(1, H + 1):
    st = step_b(st, a)
    obs = np.asarray(st.obs)
    np.testing.assert_array_equal(obs[:, 10:30], prev[:, 0:20])  # t-1, t-2 shift down
    assert np.all(np.asarray(st.info["steps"]) == t)
    done = np.asarray(st.done)
    assert np.all(done == (1.0 if t == H else 0.0)), t
    assert np.all(np.asarray(st.info["truncation"]) == (1.0 if t == H else 0.0))
    prev = obs
  # The gripper moved down: the z action is honoured.
  assert np.all(prev[:, 5] < scene.HOME_GRASP_TASK[2] - 0.02)


def test_non_finite_state_terminates_without_truncation(env, reset_b, step_b):
  st = reset_b(jax.random.split(jax.random.PRNGKey(3), 2))
  d = st.pipeline_state.data
  qvel = d.qvel.at[0, env.scene.cube_dof].set(jnp.nan)
  st = st.replace(pipeline_state=st.pipeline_state.replace(data=d.replace(qvel=qvel)))
  st = step_b(st, jnp.zeros((2, 5)))
  assert float(st.done[0]) == 1.0 and float(st.info["truncation"][0]) == 0.0
  assert float(st.reward[0]) == 0.0 and np.all(np.isfinite(np.asarray(st.obs[0])))
  assert float(st.done[1]) == 0.0  # the other env is unaffected


def test_same_key_same_trajectory_and_scripted_lifts(scripted_run):
  (_, (succ, lift, obs)), (_, (succ2, lift2, obs2)) = scripted_run
  np.testing.assert_array_equal(obs, obs2)
  np.testing.assert_array_equal(lift, lift2)
  assert np.all(lift[:, -1] >= 0.20), lift[:, -1]
  assert np.all(succ[:, -1] == 1.0)


def test_different_keys_different_cubes(env, reset_b):
  st = reset_b(jax.random.split(jax.random.PRNGKey(4), 2))
  assert not np.allclose(np.asarray(st.obs[0, :3]), np.asarray(st.obs[1, :3]))


@pytest.mark.slow
def test_ik_tracks_random_targets_in_calm_water():
  """IK on the (calm) floating hull + the servos: steady-state error < 5 mm and < 1 deg."""
  e = env_lib.DockGraspEnv(config.EnvConfig(sim=config.SimConfig(scene="dock")))
  s = e.scene
  rng = np.random.default_rng(0)
  n = 6
  targets = np.stack(
    [
      rng.uniform(0.72, 0.98, n),
      rng.uniform(-0.2, 0.2, n),
      rng.uniform(s.support_z_task + 0.05, s.support_z_task + 0.4, n),
    ],
    -1,
  )
  yaws = rng.uniform(-0.7, 0.7, n)

  def track(key, target, yaw):
    st = e.sim.reset(key)
    d = st.data
    base_pos, base_rot = d.xpos[s.arm_base_body], d.xmat[s.arm_base_body].reshape(3, 3)
    task_pos, task_rot = jnp.asarray(s.task_pos), jnp.asarray(s.task_rot)
    p_b = base_rot.T @ (task_pos + task_rot @ target - base_pos)
    r_b = base_rot.T @ task_rot @ kinematics.top_grasp_rotation(yaw)
    q = kinematics.solve_ik(s.chain, jnp.asarray(s.home_q), p_b, r_b, iterations=40)
    ctrl = d.ctrl.at[s.arm_act].set(q)

    def body(st, _):
      return e.sim.step(st, ctrl, 20), None

    st, _ = jax.lax.scan(body, st, None, length=40)  # 4 s
    m = e.measure(st.data)
    err_p = jnp.linalg.norm(m["p_gripper"] - target)
    err_r = jnp.linalg.norm(
      kinematics.rotation_error(kinematics.top_grasp_rotation(yaw), m["r_gripper"])
    )
    return err_p, err_r

  keys = jax.random.split(jax.random.PRNGKey(5), n)
  err_p, err_r = jax.jit(jax.vmap(track))(
    keys, jnp.asarray(targets, jnp.float32), jnp.asarray(yaws, jnp.float32)
  )
  assert np.all(np.asarray(err_p) < 5e-3), err_p
  assert np.all(np.degrees(np.asarray(err_r)) < 1.0), np.degrees(err_r)


def test_rate_limit():
  q = kinematics.rate_limit(
    jnp.array([1.0, -1.0, 0.01]), jnp.zeros(3), jnp.array([0.2, 0.2, 0.2]), 0.1
  )
  np.testing.assert_allclose(q, [0.02, -0.02, 0.01], rtol=1e-6)


def test_gripper_yaw_roundtrip():
  for yaw in (-2.0, -0.3, 0.0, 0.7, 3.0):
    assert float(
      kinematics.gripper_yaw(kinematics.top_grasp_rotation(jnp.float32(yaw)))
    ) == pytest.approx(yaw, abs=1e-5)


@pytest.mark.parametrize(
  "change, match",
  [
    (dict(sim=config.SimConfig(scene="boat")), "static, dock"),
    (dict(horizon=0), "positive number of control steps"),
    (dict(horizon=-3), "positive number of control steps"),
    (dict(step_unit_m=0.0), "step_unit"),
    (dict(step_unit_rad=-1.0), "step_unit"),
    (dict(ctrl_dt=0.0123), "multiple of sim_dt"),
    (dict(speed_scale=0.0), "speed_scale"),
    (dict(cube_region_x=(1.0, 0.5)), "low <= high"),
  ],
)
def test_invalid_configs_raise(change, match):
  cfg = dataclasses.replace(config.EnvConfig(), **change)
  with pytest.raises(ValueError, match=match):
    env_lib.DockGraspEnv(cfg)


def test_env_presets():
  assert presets.env_preset("eval_dock").horizon == 300
  with pytest.raises(ValueError, match="train_static"):
    presets.env_preset("nope")


@pytest.mark.slow
def test_brax_wrappers_work(env):
  """brax's training wrappers accept the env (the Env/State API)."""
  from brax.envs.wrappers import training as wrappers

  w = wrappers.wrap(env, episode_length=3, action_repeat=1)
  st = jax.jit(w.reset)(jax.random.split(jax.random.PRNGKey(0), 2))
  st = jax.jit(w.step)(st, jnp.zeros((2, 5)))
  assert st.obs.shape == (2, 30)


def _hull_roll_deg(qpos: np.ndarray) -> np.ndarray:
  w, x, y, z = (qpos[..., i] for i in range(3, 7))
  return np.degrees(np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)))


@pytest.mark.slow
def test_scripted_holds_the_cube_for_30_s_on_the_calm_floating_hull():
  """Regression: with the simulator's roll/pitch damping (100 N m s/rad, damping ratio ~0.004) the
  arm's 10 Hz servo loop pumped the ~2 Hz roll mode while holding the cube, the roll grew to ~2 deg
  and about half the cubes fell within 30 s at sea state 0. The hull's roll must stay quiet."""
  cfg = config.EnvConfig(sim=config.SimConfig(scene="dock"), horizon=300)
  env = env_lib.DockGraspEnv(cfg)

  def rec(e, s):
    return s.metrics["success"], s.pipeline_state.data.qpos[:7]

  run = jax.jit(
    lambda k: rollouts.recorded_rollout(env, scripted.policy(), None, k, cfg.horizon, rec)
  )
  _, (succ, qpos) = jax.device_get(run(jax.random.split(jax.random.PRNGKey(3), 4)))
  roll = _hull_roll_deg(np.asarray(qpos))
  assert np.all(np.asarray(succ)[:, -1] == 1.0)
  # Roll about its mean over the last 10 s (the arm holds the lifted cube): < 0.05 deg.
  assert np.all(roll[:, 200:].std(axis=1) < 0.05), roll[:, 200:].std(axis=1)


def test_hull_attitude_observation_is_the_hulls_up_axis_in_the_task_frame():
  """env.obs_hull_attitude: the frame's last 3 numbers are the hull's z axis in the task frame,
  here for a hull rolled 0.2 rad and pitched -0.1 rad, against C MuJoCo's kinematics of the same
  qpos ((0, 0, 1) in the static scene, about that at rest in calm water)."""
  import mujoco

  from dockgrasp_mjx.physics.mjx_import import mjx

  cfg = config.EnvConfig(sim=config.SimConfig(scene="dock"), obs_hull_attitude=True)
  e = env_lib.DockGraspEnv(cfg)
  assert e.frame_size == 13 and e.observation_size == 39
  m, s = e.sim.m, e.sim.scene
  d = mujoco.MjData(m)
  q = np.zeros(4)
  mujoco.mju_euler2Quat(q, np.array([0.2, -0.1, 0.0]), "xyz")
  d.qpos[s.hull_qpos + 3 : s.hull_qpos + 7] = q
  mujoco.mj_kinematics(m, d)
  want = np.asarray(s.task_rot).T @ d.xmat[s.hull_body].reshape(3, 3)[:, 2]
  assert abs(want[2] - np.cos(0.2) * np.cos(0.1)) < 1e-6  # tilted: not the calm (0, 0, 1)
  got = e.hull_attitude(mjx.put_data(m, d))["hull_up"]
  np.testing.assert_allclose(got, want, atol=1e-6)
  still = env_lib.DockGraspEnv(dataclasses.replace(cfg, sim=config.SimConfig(scene="static")))
  np.testing.assert_array_equal(still.hull_attitude(None)["hull_up"], [0.0, 0.0, 1.0])
  st = jax.jit(e.reset)(jax.random.PRNGKey(0))
  # At rest in calm water the arm's weight trims the hull by ~0.008 rad.
  np.testing.assert_allclose(st.obs[10:13], [0.0, 0.0, 1.0], atol=0.01)
