"""The stow task (envs/stow): its scenes, staged reward terms against hand-worked values, success
on hand-placed states, the scripted baseline on a few episodes, and that it lives behind the
environment seam."""

import math
import pathlib
import re

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from dockgrasp_mjx import config
from dockgrasp_mjx.envs import registry
from dockgrasp_mjx.envs.stow import env as stow_env, rewards
from dockgrasp_mjx.evaluation import rollouts
from dockgrasp_mjx.physics import scene as scene_lib
from dockgrasp_mjx.physics.mjx_import import mjx

PACKAGE = pathlib.Path(__file__).resolve().parents[1] / "dockgrasp_mjx"
GRASP = config.RewardConfig()
STOW = rewards.StowReward()
BIN_GEOMS = ("bin_floor", "bin_wall_px", "bin_wall_nx", "bin_wall_py", "bin_wall_ny")


def _cfg(scene: str, sea_state: int = 0, horizon: int = stow_env.HORIZON) -> config.EnvConfig:
  waves = config.WaveConfig(model="mbzirc", sea_state=sea_state)
  return config.EnvConfig(
    name="stow", horizon=horizon, sim=config.SimConfig(scene=scene, waves=waves)
  )


@pytest.fixture(scope="module")
def static_env():
  return registry.make(_cfg("stow_static"))


# -- scenes -------------------------------------------------------------------------------------
def _bin_task(name: str) -> np.ndarray:
  s = scene_lib.load_scene(name)
  d = mujoco.MjData(s.m)
  d.qpos[:] = s.home_qpos
  mujoco.mj_kinematics(s.m, d)
  site = s.m.site("bin").id
  return s.task_rot.T @ (d.site_xpos[site] - s.task_pos), s.task_rot.T @ d.site_xmat[site].reshape(
    3, 3
  )


def test_static_bin_sits_where_the_floating_one_is_in_calm_water():
  p_float, r_float = _bin_task("stow")
  p_static, r_static = _bin_task("stow_static")
  # within 10 um and 1e-5 rad (the MJCF's 1.5708 for a quarter turn, placed in the hull's and in
  # the calm arm base's frame)
  np.testing.assert_allclose(p_static, p_float, atol=1e-5)
  np.testing.assert_allclose(r_static, r_float, atol=1e-5)
  # docs/stow.md: 0.15 m outboard of the arm base, 0.85 m along the hull, floor 0.36 m below
  np.testing.assert_allclose(p_float, [0.15, -0.85, -0.36], atol=0.02)
  # the floor 0.23 m above the dock top (more than the hull's heave at mbzirc 2)
  assert p_float[2] - scene_lib.load_scene("stow").support_z_task == pytest.approx(0.23, abs=0.01)


def test_bin_touches_only_the_cube_and_the_grasp_scenes_have_no_bin():
  for name in ("stow", "stow_static"):
    m = scene_lib.load_scene(name).m
    ids = {m.geom(g).id for g in BIN_GEOMS}
    assert all(m.geom_contype[i] == 0 and m.geom_conaffinity[i] == 0 for i in ids)
    pairs = {(int(a), int(b)) for a, b in zip(m.pair_geom1, m.pair_geom2)}
    with_bin = [p for p in pairs if ids & set(p)]
    assert sorted(with_bin) == sorted((i, m.geom("cube").id) for i in ids)
  for name in ("dock", "static"):
    m = scene_lib.load_scene(name).m
    assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "bin_floor") == -1


def test_calm_hull_and_home_pose_match_the_dock_scene():
  dock, stow = scene_lib.load_scene("dock"), scene_lib.load_scene("stow")
  assert stow.equilibrium == dock.equilibrium
  np.testing.assert_array_equal(stow.home_q, dock.home_q)
  np.testing.assert_array_equal(stow.task_pos, dock.task_pos)


# -- reward terms, hand-worked ------------------------------------------------------------------
def _terms(distance=0.3, both=False, lift=0.0, bin_d=1.0, placed=False, release=False, ok=False):
  b = lambda x: jnp.asarray(x)
  got = rewards.terms(GRASP, STOW, distance, b(both), lift, bin_d, b(placed), b(release), b(ok))
  return {k: float(v) for k, v in got.items()}


def test_reach_stage_alone():
  t = _terms(distance=0.3)
  assert t["reach"] == pytest.approx(1 - math.tanh(1.66 * 0.3), abs=1e-6)
  assert [t[k] for k in ("grasp", "lift", "carry", "place", "release", "success")] == [0] * 6


def test_grasp_and_lift_stages():
  t = _terms(distance=0.01, both=True, lift=0.005, bin_d=1.0)
  assert t["grasp"] == 0.5 and t["lift"] == 0.0 and t["carry"] == 0.0  # lifted < 1 cm
  t = _terms(distance=0.01, both=True, lift=0.05, bin_d=0.2)
  assert t["lift"] == 2.0
  assert t["carry"] == pytest.approx(2.0 * (1 - math.tanh(3.0 * 0.2)), abs=1e-6)  # 0.925


def test_carry_pays_only_for_a_held_cube():
  assert _terms(distance=0.01, both=False, lift=0.3, bin_d=0.0)["carry"] == 0.0


def test_placed_and_released_keep_every_earlier_stage():
  t = _terms(distance=0.2, both=False, lift=-0.2, bin_d=0.0, placed=True, release=True, ok=True)
  assert t == {
    "reach": 1.0,
    "grasp": 0.5,
    "lift": 2.0,
    "carry": 2.0,
    "place": 3.0,
    "release": 2.0,
    "success": 5.0,
  }
  assert float(rewards.total(_terms(placed=True, release=True, ok=True))) == 15.5
  held = _terms(distance=0.01, both=True, lift=0.3, bin_d=0.0, placed=True)
  assert float(rewards.total(held)) == 1.0 + 0.5 + 2.0 + 2.0 + 3.0  # 8.5: release pays 7 more


@pytest.mark.parametrize(
  "p, inside",
  [
    ((0.0, 0.0, 0.05), True),
    ((0.06, -0.06, 0.05), True),  # 0.06 <= 0.12 - 0.05 - 0.01
    ((0.065, 0.0, 0.05), False),  # against the wall
    ((0.0, 0.0, 0.075), False),  # held above the floor (> half + 0.02)
    ((0.0, 0.0, -0.01), False),  # below the floor
  ],
)
def test_in_bin(p, inside):
  assert bool(rewards.in_bin(STOW, jnp.array(p), 0.05, 0.12)) is inside


def test_released_needs_open_clear_and_untouched():
  args = dict(placed=jnp.array(True), touching=jnp.array(False), g_state=0.5, distance_m=0.2)
  assert bool(rewards.released(STOW, **args))
  for change in (dict(touching=jnp.array(True)), dict(g_state=-0.5), dict(distance_m=0.05)):
    assert not bool(rewards.released(STOW, **{**args, **change}))
  assert bool(rewards.is_success(STOW, **args, speed_m_s=0.01))
  assert not bool(rewards.is_success(STOW, **args, speed_m_s=0.2))


# -- success on hand-placed states --------------------------------------------------------------
def _placed_state(env, offset=(0.0, 0.0), lift_m=0.0, fingers=None, speed=0.0):
  """The static scene's home state with the cube resting in the bin (offset in the bin's x, y;
  lifted by lift_m), the fingers at `fingers` rad (None: open), the cube moving at `speed` m/s."""
  s = env.scene
  state = _jit(env, "reset")(jax.random.PRNGKey(0))
  d = state.pipeline_state.data
  mj = mujoco.MjData(s.m)
  mj.qpos[:] = np.asarray(d.qpos)
  mujoco.mj_kinematics(s.m, mj)
  site = s.m.site("bin").id
  r = mj.site_xmat[site].reshape(3, 3)
  p = mj.site_xpos[site] + r @ np.array([offset[0], offset[1], s.cube_half_m + lift_m])
  qpos = np.asarray(d.qpos).copy()
  qpos[s.cube_qpos : s.cube_qpos + 3] = p
  q = np.zeros(4)
  mujoco.mju_mat2Quat(q, r.reshape(9))
  qpos[s.cube_qpos + 3 : s.cube_qpos + 7] = q
  if fingers is not None:
    scene_lib.set_fingers(s.m, qpos, fingers)
  qvel = np.zeros(s.m.nv)
  qvel[s.cube_dof] = speed
  d = _jit(env, "forward")(d.replace(qpos=jnp.asarray(qpos), qvel=jnp.asarray(qvel)))
  meas = _jit(env, "measure")(d)
  return {k: bool(v) for k, v in _jit(env, "stage")(meas).items()}, meas


_JITTED = {}


def _jit(env, name):
  """env's reset / measure / stage, or MJX's forward pass on its model, compiled once."""
  key = (id(env), name)
  if key not in _JITTED:
    fn = (lambda d: mjx.forward(env.sim.mx, d)) if name == "forward" else getattr(env, name)
    _JITTED[key] = jax.jit(fn)
  return _JITTED[key]


def test_a_cube_at_rest_in_the_bin_with_the_gripper_away_is_a_success(static_env):
  st, meas = _placed_state(static_env)
  assert st == {"grasped": False, "placed": True, "released": True, "success": True}
  assert float(meas["bin_distance_m"]) < 1e-4 and float(meas["speed_in_bin_m_s"]) < 1e-6


def test_not_a_success_outside_moving_or_with_the_gripper_closed(static_env):
  assert not _placed_state(static_env, offset=(0.2, 0.0))[0]["placed"]  # beside the bin
  assert not _placed_state(static_env, lift_m=0.05)[0]["placed"]  # held above the floor
  moving = _placed_state(static_env, speed=0.3)[0]
  assert moving["released"] and not moving["success"]
  closed = _placed_state(static_env, fingers=0.0)[0]  # closed fingers: g_state = -1
  assert closed["placed"] and not closed["released"] and not closed["success"]


def test_observation_carries_the_bin_pose_and_touches(static_env):
  state = _jit(static_env, "reset")(jax.random.PRNGKey(1))
  assert state.obs.shape == (48,) == (registry.get("stow").observation_size(_cfg("stow_static")),)
  sl = {}
  i = 0
  for name, n in stow_env.obs_fields(static_env.cfg):
    sl[name] = slice(i, i + n)
    i += n
  p_bin, _ = _bin_task("stow_static")
  np.testing.assert_allclose(np.asarray(state.obs[sl["p_bin"]]), p_bin, atol=1e-5)
  np.testing.assert_array_equal(np.asarray(state.obs[sl["touch"]]), [0.0, 0.0])


# -- the scripted baseline ----------------------------------------------------------------------
def test_scripted_baseline_stows_the_cube_at_mbzirc_2():
  """At the paper's roughest sea (the calm scene's 256 episodes are in docs/stow.md)."""
  spec = registry.get("stow")
  cfg, n = _cfg("stow", 2), 3
  spec.validate(cfg)
  env = spec.make(cfg)
  keys = jax.random.split(jax.random.PRNGKey(3), n)
  run = jax.jit(lambda k: rollouts.recorded_rollout(env, spec.baseline("scripted"), None, k, 200))
  _, rec = run(keys)
  success = np.asarray(rec["success"])
  assert success[:, -1].tolist() == [1.0] * n  # at rest in the bin at the end of 20 s
  assert success[:, -20:].all()  # and for the last 2 s: released, it stays


# -- the seam -----------------------------------------------------------------------------------
def test_the_env_lives_behind_the_seam():
  """Only its own package and the registry's table line name the stow task in the package."""
  named = sorted(
    str(p.relative_to(PACKAGE))
    for p in PACKAGE.rglob("*.py")
    if re.search(r"\bstow\b", p.read_text())
    and not str(p.relative_to(PACKAGE)).startswith("envs/stow")
  )
  assert named == ["envs/registry.py"]
  table = (PACKAGE / "envs/registry.py").read_text()
  assert table.count("stow") == 2  # the one line: "stow": "dockgrasp_mjx.envs.stow"


def test_configs_for_the_env_get_its_episode_length():
  assert registry.config_for("stow").horizon == stow_env.HORIZON == 200
  assert registry.config_for("grasp").horizon == config.EnvConfig().horizon
  from dockgrasp_mjx.cli import train

  cfg = train.config_of(["--preset", "cpu", "--env", "stow"])
  assert cfg.env.name == "stow" and cfg.env.horizon == 200
  assert cfg.env.sim.scene == "stow_static"  # the preset's "static", this env's of that kind
  at_sea = train.config_of(["--preset", "cpu", "--conditions", "waves_mbzirc", "--env", "stow"])
  assert at_sea.env.sim.scene == "stow"
  registry.get("stow").validate(at_sea.env)
  assert train.config_of(["--preset", "cpu"]).env.horizon == 100
  longer = train.config_of(["--preset", "cpu", "--conditions", "waves_mbzirc_30s", "--env", "stow"])
  assert longer.env.horizon == 300


def test_the_bins_heights_are_in_reach_where_the_carry_turns_the_wrist():
  """The bin's centre at the heights a stow passes through (grasp centre: the cube resting on the
  floor, lowered to release, over the walls at the carry height) is in top-grasp reach within
  the joint limits at a yaw within 0.4 rad of the one the scripted carry turns the wrist to (the
  bin's azimuth about the arm base; the tool's 20-iteration IK misses some yaws between)."""
  from dockgrasp_mjx.envs.stow import scripted
  from dockgrasp_mjx.studies import reach_maps

  p_bin, _ = _bin_task("stow")
  half = scene_lib.load_scene("stow").cube_half_m
  heights = [half, half + scripted.ScriptedConfig.release_m, scripted.ScriptedConfig.carry_m]
  pts = np.array([[p_bin[0], p_bin[1], p_bin[2] + h] for h in heights])
  az = float(np.arctan2(p_bin[1], p_bin[0]))
  yaws = tuple(az + np.linspace(-0.4, 0.4, 9))
  assert reach_maps.reachable(pts, yaws=yaws).any(axis=1).all()
  # and not from the hull's top beside the arm's mount (task x < 0): why the bin is outboard
  deck = np.array([[-0.3, -0.85, p_bin[2] + half]])
  assert not reach_maps.reachable(deck).any()
