"""Scene parameters drawn per episode (RandomizationConfig.*_range*, issue #27) against analytic
values: the draws lie in their ranges, differ between episodes and follow the key; a drawn dock
height and cube edge move that episode's cube reset height by the offset and half-edge; a drawn
mass is what the episode's model has and what its settled cube weighs on the support (m g); the
curriculum shrinks the ranges about the fixed values; without ranges nothing is drawn and the
state is the one of before; each validation error names its fix; the new conditions train.

The pure draws are checked without MJX; one randomised static env is compiled (a batched reset,
and its step, 24-73 s on 2 cores shared with other work), the dock env's reset once (kinematics
only); one epoch of the smoke preset in the randomised dock conditions is `slow`.
"""

from __future__ import annotations

import dataclasses
import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import tyro
from mujoco.mjx._src import support as mjx_support

from dockgrasp_mjx import config, presets
from dockgrasp_mjx.agents.sac import trainer as trainer_lib
from dockgrasp_mjx.cli import train as train_cli
from dockgrasp_mjx.envs.grasp import env as env_lib
from dockgrasp_mjx.physics import randomization, scene as scene_lib
from dockgrasp_mjx.run import train_eval

G = 9.81  # assets/mjcf/common.xml keeps MuJoCo's default gravity
N_DRAWS = 4096
N_ENVS = 6
RANGES = presets.DEPLOYMENT_SCENE_RANGES
FIXED = {"support_offset_m": 0.0, "cube_edge_m": 0.1, "cube_mass_kg": 1.0, "cube_friction": 1.0}
FIELD_RANGE = {
  "support_offset_m": "support_offset_range_m",
  "cube_edge_m": "cube_edge_range_m",
  "cube_mass_kg": "cube_mass_range_kg",
  "cube_friction": "cube_friction_range",
}
TOL_F32_M = 1e-6  # float32 task-frame positions, m
TOL_SHARE = 0.03  # ~4 sigma of a share near 0.5 over 4096 draws
TOL_WEIGHT = 2e-2  # settled contact normal force / (m g) - 1 (MJX float32, 1 s of settling)
TOL_REST_M = 1e-3  # settled cube height above its support - half edge (contact penetration), m


def draws(rcfg, difficulty=None, n=N_DRAWS, seed=0):
  keys = jax.random.split(jax.random.PRNGKey(seed), n)
  f = jax.jit(jax.vmap(lambda k: randomization.sample_scene(rcfg, FIXED, k, difficulty)))
  return {k: np.asarray(v) for k, v in dataclasses.asdict(f(keys)).items()}


def test_draws_are_uniform_in_their_ranges_and_follow_the_key():
  rcfg = config.RandomizationConfig(**RANGES)
  d = draws(rcfg)
  for name, field in FIELD_RANGE.items():
    lo, hi = getattr(rcfg, field)
    u = (d[name] - lo) / (hi - lo)
    assert u.min() >= 0 and u.max() <= 1, name
    np.testing.assert_allclose(
      np.histogram(u, bins=4, range=(0, 1))[0] / N_DRAWS, 0.25, atol=TOL_SHARE
    )
  # The parameters are drawn independently of each other.
  assert abs(np.corrcoef(d["cube_edge_m"], d["cube_mass_kg"])[0, 1]) < TOL_SHARE
  again, other = draws(rcfg), draws(rcfg, seed=1)
  for name in FIELD_RANGE:
    np.testing.assert_array_equal(again[name], d[name])
    assert not np.any(other[name] == d[name])
  # Only the parameters with a range are drawn; the others keep their fixed values.
  mass_only = draws(config.RandomizationConfig(cube_mass_range_kg=(0.3, 2.0)))
  np.testing.assert_array_equal(mass_only["cube_mass_kg"], d["cube_mass_kg"])
  for name in ("support_offset_m", "cube_edge_m", "cube_friction"):
    np.testing.assert_array_equal(mass_only[name], np.float32(FIXED[name]))
  fixed = draws(config.RandomizationConfig(cube_edge_range_m=(0.08, 0.08)))  # low == high
  np.testing.assert_array_equal(fixed["cube_edge_m"], np.float32(0.08))


def test_the_curriculum_shrinks_the_ranges_about_the_fixed_values():
  rcfg = config.RandomizationConfig(**RANGES)
  calm = draws(rcfg, difficulty=0.0)
  for name, value in FIXED.items():
    np.testing.assert_allclose(calm[name], value, rtol=1e-6, atol=1e-7)
  half = draws(rcfg, difficulty=0.5)
  for name, field in FIELD_RANGE.items():
    lo, hi = getattr(rcfg, field)
    c = FIXED[name]
    lo_d, hi_d = c + 0.5 * (lo - c), c + 0.5 * (hi - c)
    x = half[name]
    assert x.min() >= lo_d - 1e-6 and x.max() <= hi_d + 1e-6, name
    assert x.min() < lo_d + 0.01 * (hi_d - lo_d) and x.max() > hi_d - 0.01 * (hi_d - lo_d)


# ------------------------------------------------------------------------------------------------
# The env


@pytest.fixture(scope="module")
def static_env():
  return env_lib.DockGraspEnv(presets.train_preset("smoke", "static_randomized").env)


@pytest.fixture(scope="module")
def static_reset(static_env):
  return jax.jit(jax.vmap(static_env.reset))


def cube_task(env, st) -> np.ndarray:
  """(B, 3) cube centres in the task frame, m."""
  s = env.scene
  p = np.asarray(st.pipeline_state.data.xpos[:, s.cube_body], np.float64)
  return (p - s.task_pos) @ s.task_rot


def keys(seed=0, n=N_ENVS):
  return jax.random.split(jax.random.PRNGKey(seed), n)


def check_reset_heights(env, st):
  """Each env's cube rests (less the start penetration) half its drawn edge above its drawn
  support, and its model has that support, edge, mass and friction."""
  info = {k: np.asarray(st.info[k], np.float64) for k in env_lib.SCENE_INFO}
  for k in env_lib.SCENE_INFO:
    np.testing.assert_array_equal(st.info[k], getattr(st.pipeline_state.scene, k))
  support = env.scene.support_z_task + info["support_offset_m"]
  want = support + 0.5 * info["cube_edge_m"] - scene_lib.CUBE_START_PENETRATION_M
  np.testing.assert_allclose(cube_task(env, st)[:, 2], want, atol=TOL_F32_M)
  np.testing.assert_allclose(st.metrics["lift_m"], -scene_lib.CUBE_START_PENETRATION_M, atol=1e-6)
  mx = jax.vmap(env.sim.model)(st.pipeline_state.scene)
  s, m0 = env.scene, scene_lib.load_scene(env.cfg.sim.scene).m
  sup = s.geom["support"]
  np.testing.assert_allclose(
    mx.geom_pos[:, sup, 2], m0.geom_pos[sup, 2] + info["support_offset_m"], atol=TOL_F32_M
  )
  np.testing.assert_allclose(
    mx.geom_size[:, s.geom["cube"]], 0.5 * info["cube_edge_m"][:, None] * np.ones(3), rtol=1e-6
  )
  np.testing.assert_allclose(mx.body_mass[:, s.cube_body], info["cube_mass_kg"], rtol=1e-6)
  pad = m0.pair("pad_left_cube").id
  np.testing.assert_allclose(
    mx.pair_friction[:, pad, :2], np.repeat(info["cube_friction"][:, None], 2, 1), rtol=1e-6
  )
  return info


def test_a_drawn_dock_height_and_edge_set_each_episodes_cube_reset(static_env, static_reset):
  st = static_reset(keys())
  info = check_reset_heights(static_env, st)
  for k in env_lib.SCENE_INFO:  # every episode draws its own
    assert len(np.unique(info[k])) == N_ENVS, k
  lo, hi = RANGES["support_offset_range_m"]
  assert np.all((info["support_offset_m"] >= lo) & (info["support_offset_m"] <= hi))
  assert st.obs.shape == (N_ENVS, 30)  # the paper's observation: no size or mass in it
  # Same key, same draws and cubes; the cube's x, y and yaw do not depend on the scene draw.
  again = static_reset(keys())
  for k in env_lib.SCENE_INFO:
    np.testing.assert_array_equal(again.info[k], st.info[k])
  np.testing.assert_array_equal(again.obs, st.obs)
  plain = env_lib.DockGraspEnv(presets.train_preset("smoke", "static").env)
  k_cube = jax.vmap(lambda k: env_lib.reset_keys(k)[0])(keys())
  p0 = np.asarray(jax.vmap(plain.cube_pose)(k_cube)[0])
  np.testing.assert_allclose(cube_task(static_env, st)[:, :2], p0[:, :2], atol=TOL_F32_M)


def test_the_dock_task_draws_the_scene_waves_and_current_per_episode():
  env = env_lib.DockGraspEnv(presets.train_preset("smoke", "waves_mbzirc_randomized").env)
  st = jax.jit(jax.vmap(env.reset))(keys(1))
  check_reset_heights(env, st)
  hull = env.scene.hull_qpos  # the hull is not moved by a tide: the dock is
  np.testing.assert_allclose(
    st.pipeline_state.data.qpos[:, hull : hull + 7],
    np.broadcast_to(env.scene.home_qpos[hull : hull + 7], (N_ENVS, 7)),
    atol=TOL_F32_M,
  )
  assert len(np.unique(np.asarray(st.info["current_direction_rad"]))) == N_ENVS
  w = st.pipeline_state.wave  # mbzirc: the middle component runs along the mean direction
  assert np.ptp(np.asarray(w.direction)[:, 1]) > 1.0


def contact_normal_force_n(env, mx, d, geom_a, geom_b) -> jax.Array:
  """Sum of the normal forces of the contacts between two geoms, N (one env)."""
  c = d._impl.contact  # pylint: disable=protected-access
  total = jnp.zeros(())
  for i in range(c.geom.shape[0]):
    hit = ((c.geom[i, 0] == geom_a) & (c.geom[i, 1] == geom_b)) | (
      (c.geom[i, 0] == geom_b) & (c.geom[i, 1] == geom_a)
    )
    total = total + jnp.where(hit, mjx_support.contact_force(mx, d, i)[0], 0.0)
  return total


def test_a_drawn_cube_weighs_its_mass_and_rests_half_its_edge_up(static_env, static_reset):
  """After 1 s with the arm holding at home, each env's cube presses on its support with its own
  m g, and its centre rests half its drawn edge above its drawn support."""
  env = static_env
  st = static_reset(keys(2))
  step = jax.jit(jax.vmap(env.step))
  hold = jnp.tile(jnp.array([0.0, 0.0, 0.0, 0.0, 1.0]), (N_ENVS, 1))
  for _ in range(10):
    st = step(st, hold)
  mx = jax.vmap(env.sim.model)(st.pipeline_state.scene)
  g = env.scene.geom
  force = jax.jit(
    jax.vmap(lambda m, d: contact_normal_force_n(env, m, d, g["cube"], g["support"]))
  )(mx, st.pipeline_state.data)
  mass = np.asarray(st.info["cube_mass_kg"], np.float64)
  np.testing.assert_allclose(np.asarray(force) / (mass * G) - 1, 0.0, atol=TOL_WEIGHT)
  assert np.ptp(mass) > 0.5  # the test tells masses apart
  support = env.scene.support_z_task + np.asarray(st.info["support_offset_m"], np.float64)
  rest = cube_task(env, st)[:, 2] - support
  np.testing.assert_allclose(rest, 0.5 * np.asarray(st.info["cube_edge_m"]), atol=TOL_REST_M)
  np.testing.assert_allclose(st.metrics["lift_m"], 0.0, atol=TOL_REST_M)  # lift from its rest
  terminal = np.asarray(st.done) * (1 - np.asarray(st.info["truncation"]))
  assert np.all(terminal == 0)  # no cube counts as fallen off its moved support


def test_without_ranges_nothing_is_drawn_and_the_state_is_todays():
  """Ranges off (every existing config): no draw, the base model, the info of before."""
  e = env_lib.DockGraspEnv(config.EnvConfig(horizon=5))
  assert e.sim.sample_scene(jax.random.PRNGKey(0)) is None
  assert e.sim.model(None) is e.sim.mx
  st = jax.jit(e.reset)(jax.random.PRNGKey(0))
  assert st.pipeline_state.scene is None
  assert set(st.info) == {
    "steps",
    "truncation",
    "success",
    "sea_state",
    "current_speed",
    "current_direction_rad",
  }
  p, _ = e.cube_pose(env_lib.reset_keys(jax.random.PRNGKey(0))[0])
  assert float(p[2]) == np.float32(e.rest_z() - scene_lib.CUBE_START_PENETRATION_M)
  assert not config.RandomizationConfig().scene_active
  assert e.cube_edge_max_m == 2 * e.scene.cube_half_m


# ------------------------------------------------------------------------------------------------
# Config errors and the conditions

STATIC = presets.train_preset("smoke", "static_randomized").env


def with_ranges(**kw) -> config.EnvConfig:
  r = dataclasses.replace(STATIC.sim.randomize, **kw)
  return dataclasses.replace(STATIC, sim=dataclasses.replace(STATIC.sim, randomize=r))


@pytest.mark.parametrize(
  "change, match",
  [
    (dict(cube_edge_range_m=(0.12, 0.06)), r"cube_edge_range_m must be \(low, high\) with low <= "),
    (dict(cube_mass_range_kg=(0.0, 2.0)), r"cube_mass_range_kg must be .*numbers > 0 in kg"),
    (dict(cube_friction_range=(1.0,)), r"cube_friction_range must be \(low, high\), two finite"),
    (dict(support_offset_range_m=(float("nan"), 0.1)), r"support_offset_range_m must be .*finite"),
    (
      dict(cube_edge_range_m=(0.06, 0.3)),
      r"an end of randomize.cube_edge_range_m = 0.3 m does not fit .*use an edge <= 0\.26",
    ),
    (dict(cube_edge_range_m=(0.003, 0.1)), r"cube_edge_range_m = 0.003 m is narrower than"),
    (
      dict(support_offset_range_m=(-0.15, 0.19)),  # with the 0.12 m cube at its end
      r"support_offset_range_m = 0.19 m is too high for a 0.12 m cube: .*<= 0\.17",
    ),
    (
      dict(support_offset_range_m=(-0.35, 0.15)),  # with the 0.06 m cube at its end
      r"support_offset_range_m = -0.35 m puts the cube out of the arm's reach.*>= -0\.27",
    ),
  ],
)
def test_invalid_scene_ranges_name_the_fix(change, match):
  with pytest.raises(ValueError, match=match):
    env_lib.DockGraspEnv(with_ranges(**change))


def test_the_randomised_conditions():
  for scale in ("smoke", "cpu"):
    for conditions, base in (
      ("static_randomized", "static"),
      ("waves_mbzirc_randomized", "waves_mbzirc"),
    ):
      cfg, ref = presets.train_preset(scale, conditions), presets.train_preset(scale, base)
      cfg.validate()
      env_lib.check_scene(cfg.env)
      r = cfg.env.sim.randomize
      assert dataclasses.replace(r, **{k: None for k in RANGES}) == ref.env.sim.randomize
      assert {k: getattr(r, k) for k in RANGES} == RANGES
      waves = dataclasses.replace(cfg.env.sim.waves, random_direction=False)
      assert waves == ref.env.sim.waves
      assert cfg.env.sim.waves.random_direction == (cfg.env.sim.scene == "dock")
      assert cfg.env.sim.hull == ref.env.sim.hull and r.current_max_m_s == (
        ref.env.sim.randomize.current_max_m_s
      )
      assert dataclasses.replace(cfg, env=ref.env) == ref
  # A curriculum may act on the scene ranges alone.
  dataclasses.replace(
    presets.train_preset("smoke", "static_randomized"), curriculum_env_steps=100
  ).validate()


def test_the_train_cli_and_stored_configs_take_the_ranges():
  base = presets.train_preset("cpu", "static_randomized")
  flags = ["--env.sim.randomize.cube-mass-range-kg", "0.5", "1.5", "--curriculum-env-steps", "200"]
  flags += ["--env.sim.randomize.support-offset-range-m", "None"]
  args = tyro.cli(train_cli.Train, default=train_cli.Train(cfg=base), args=flags)
  r = args.cfg.env.sim.randomize
  assert r.cube_mass_range_kg == (0.5, 1.5) and r.support_offset_range_m is None
  assert r.cube_edge_range_m == RANGES["cube_edge_range_m"] and args.cfg.curriculum_env_steps == 200
  args.cfg.validate()
  stored = json.loads(json.dumps(dataclasses.asdict(args.cfg)))
  assert config.from_dict(config.TrainConfig, stored) == args.cfg


def test_scene_randomisation_metrics():
  es = type("S", (), {})()
  es.info = {"cube_mass_kg": jnp.array([0.5, 1.5]), "cube_edge_m": jnp.array([0.06, 0.1])}
  es.metrics = {"success": jnp.zeros(2)}
  rcfg = config.RandomizationConfig(cube_mass_range_kg=(0.3, 2.0), cube_edge_range_m=(0.06, 0.12))
  m = trainer_lib.randomization_metrics(rcfg, es, jnp.float32(0.5))
  assert set(m) == {"difficulty", "train_scene_mean/cube_mass_kg", "train_scene_mean/cube_edge_m"}
  assert float(m["train_scene_mean/cube_mass_kg"]) == pytest.approx(1.0)
  assert float(m["difficulty"]) == 0.5


@pytest.mark.slow
def test_the_smoke_preset_trains_an_epoch_on_the_randomised_dock_task():
  cfg = presets.train_preset("smoke", "waves_mbzirc_randomized")
  tr = trainer_lib.Trainer(cfg)
  ts = tr.init(jax.random.PRNGKey(0))
  ts, m = tr.epoch(ts)
  m = jax.device_get(m)
  assert int(ts.epoch) == 1 and int(ts.env_steps) == cfg.epoch_env_steps
  assert all(np.all(np.isfinite(v)) for v in m.values())
  for name, field in FIELD_RANGE.items():
    lo, hi = RANGES[field]
    assert lo <= float(m[f"train_scene_mean/{name}"]) <= hi
  ev = train_eval.TrainingEval(tr)
  assert 0.0 <= ev.success(ts, ev.key(1)) <= 1.0
