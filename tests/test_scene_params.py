"""Scene parameters (config.SceneParamsConfig, physics/scene_params.py) against analytic values:
the support offset moves the cube's reset height by itself, a cube's weight on its support is
m g, a larger edge moves the rest height by the half-edge difference, the applied fields equal
those of a compiled MJCF; the wave direction rotates the elevation field; the current direction
and every new flag reach the env config; each validation error names its fix."""

from __future__ import annotations

import dataclasses
import json
import pathlib
import typing

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from dockgrasp_mjx import config
from dockgrasp_mjx.cli import eval as eval_cli
from dockgrasp_mjx.envs.grasp import env as env_lib, scripted
from dockgrasp_mjx.evaluation import evaluate as ev, tables
from dockgrasp_mjx.physics import (
  randomization,
  scene as scene_lib,
  scene_params as sp,
  sim as sim_lib,
  waves,
)
from dockgrasp_mjx.physics.mjx_import import mjx

ROOT = pathlib.Path(__file__).resolve().parents[1]
SCENES = ("static", "dock")
G = 9.81  # assets/mjcf/common.xml keeps MuJoCo's default gravity

TOL_F32_M = 1e-6  # float32 task-frame positions, m
TOL_F64 = 1e-12  # float64 model fields
TOL_WEIGHT = 1e-3  # settled contact normal force / (m g) - 1
TOL_REST_M = 1e-3  # settled cube height above its support + half edge (contact penetration), m
TOL_ETA_M = 1e-5  # wave elevation, m (float32)


def _env(scene: str, **params) -> env_lib.DockGraspEnv:
  sim = config.SimConfig(scene=scene, scene_params=config.SceneParamsConfig(**params))
  return env_lib.DockGraspEnv(config.EnvConfig(sim=sim))


def test_default_parameters_keep_the_loaded_scene():
  """All parameters at their defaults: the scene as loaded, the very same model (bit for bit)."""
  for name in SCENES:
    assert sp.load(name) is scene_lib.load_scene(name)
    assert sp.with_params(scene_lib.load_scene(name), config.SceneParamsConfig()) is (
      scene_lib.load_scene(name)
    )
  assert sim_lib.Sim(config.SimConfig(scene="static")).scene is scene_lib.load_scene("static")


@pytest.mark.parametrize("name", SCENES)
def test_a_higher_support_raises_the_cube_reset_by_the_offset(name):
  offset = 0.1
  e0, e1 = _env(name), _env(name, support_offset_m=offset)
  key = jax.random.PRNGKey(3)
  (p0, yaw0), (p1, yaw1) = e0.cube_pose(key), e1.cube_pose(key)
  np.testing.assert_allclose(p1 - p0, [0.0, 0.0, offset], atol=TOL_F32_M)
  assert float(yaw0) == float(yaw1)
  s0, s1 = e0.scene, e1.scene
  assert s1.support_z_task - s0.support_z_task == pytest.approx(offset, abs=TOL_F64)
  sup = s0.geom["support"]
  assert s1.m.geom_pos[sup, 2] - s0.m.geom_pos[sup, 2] == pytest.approx(offset, abs=TOL_F64)
  cz = s0.cube_qpos + 2
  assert s1.home_qpos[cz] - s0.home_qpos[cz] == pytest.approx(offset, abs=TOL_F64)
  np.testing.assert_array_equal(np.delete(s1.home_qpos, cz), np.delete(s0.home_qpos, cz))
  # The lift (rewards, success) and the target box are measured from the moved support.
  assert e1.rest_z() - e0.rest_z() == pytest.approx(offset, abs=TOL_F64)
  np.testing.assert_allclose(e1.target_lo - e0.target_lo, [0, 0, offset], atol=TOL_F32_M)
  np.testing.assert_allclose(e1.target_hi - e0.target_hi, [0, 0, offset], atol=TOL_F32_M)
  # The model MJX runs is the moved one.
  assert float(e1.sim.mx.geom_pos[sup, 2]) == pytest.approx(s1.m.geom_pos[sup, 2], abs=TOL_F32_M)
  if name == "dock":  # the hull is not moved: the dock rises relative to the floating arm
    hull = s0.hull_qpos
    np.testing.assert_array_equal(s1.m.qpos0[hull : hull + 7], s0.m.qpos0[hull : hull + 7])


def _settle(s: scene_lib.Scene, seconds: float = 1.0) -> mujoco.MjData:
  """C MuJoCo from the home state for `seconds`, arm servos at home (static scene)."""
  d = mujoco.MjData(s.m)
  d.qpos[:] = s.home_qpos
  d.ctrl[:] = scene_lib.home_ctrl(s)
  for _ in range(int(round(seconds / s.m.opt.timestep))):
    mujoco.mj_step(s.m, d)
  return d


@pytest.mark.parametrize("mass_kg", [0.4, 3.0])
def test_a_heavier_cube_weighs_more_on_its_support(mass_kg):
  """Settled on the (moved) support, the cube's contact normal forces sum to m g, and its centre
  rests half an edge above the support."""
  p = config.SceneParamsConfig(support_offset_m=-0.05, cube_edge_m=0.12, cube_mass_kg=mass_kg)
  s = sp.load("static", p)
  d = _settle(s)
  f, total = np.zeros(6), 0.0
  for i in range(d.ncon):
    c = d.contact[i]
    if s.geom["cube"] in (c.geom1, c.geom2):
      assert s.geom["support"] in (c.geom1, c.geom2)  # nothing else touches the cube
      mujoco.mj_contactForce(s.m, d, i, f)
      total += f[0]
  assert total / (mass_kg * G) - 1 == pytest.approx(0.0, abs=TOL_WEIGHT)
  z_task = (s.task_rot.T @ (d.xpos[s.cube_body] - s.task_pos))[2]
  assert z_task - s.support_z_task == pytest.approx(0.06, abs=TOL_REST_M)


def test_a_bigger_cube_changes_its_size_and_rest_height_by_the_half_edge_difference():
  e0, e1 = _env("static"), _env("static", cube_edge_m=0.14)
  s0, s1 = e0.scene, e1.scene
  dh = 0.07 - s0.cube_half_m
  g = s0.geom["cube"]
  np.testing.assert_allclose(s1.m.geom_size[g], [0.07] * 3, atol=TOL_F64)
  assert s1.cube_half_m == 0.07 and s1.m.geom_rbound[g] == pytest.approx(0.07 * np.sqrt(3))
  key = jax.random.PRNGKey(0)
  np.testing.assert_allclose(e1.cube_pose(key)[0] - e0.cube_pose(key)[0], [0, 0, dh], atol=1e-6)
  assert e1.rest_z() - e0.rest_z() == pytest.approx(dh, abs=TOL_F64)
  cz = s0.cube_qpos + 2
  assert s1.home_qpos[cz] - s0.home_qpos[cz] == pytest.approx(dh, abs=TOL_F64)
  # Mass kept (the MJCF's), inertia of a solid cube of that mass and edge.
  b = s0.cube_body
  assert s1.m.body_mass[b] == s0.m.body_mass[b]
  np.testing.assert_allclose(s1.m.body_inertia[b], s0.m.body_mass[b] * 0.14**2 / 6, rtol=1e-12)
  # The scripted controller opens wider for it; the MJCF's cube keeps its open_rad.
  cfg = scripted.ScriptedConfig()
  assert scripted.opening_rad(e0, cfg) == cfg.open_rad
  wide = scripted.opening_rad(e1, cfg)
  assert wide > cfg.open_rad
  assert sp.finger_gap_m(s1, wide) >= 0.14 + cfg.open_clearance_m


def test_mass_and_edge_set_what_compiling_the_mjcf_with_them_sets():
  """The cube's fields (and the mean inertia that scales the solver tolerance) equal those of the
  MJCF compiled with that mass, edge and inertia (MjSpec; the files are not touched)."""
  mass, half = 2.5, 0.07
  inertia = mass * (2 * half) ** 2 / 6

  def compiled(edit: bool) -> mujoco.MjModel:
    spec = mujoco.MjSpec.from_file(str(scene_lib.ASSETS / "scene_static.xml"))
    if edit:
      spec.body("cube").mass = mass
      spec.body("cube").inertia = [inertia] * 3
      spec.geom("cube").size = [half] * 3
    return spec.compile()

  c0, c1 = compiled(False), compiled(True)
  base = scene_lib.load_scene("static")
  s = sp.with_params(base, config.SceneParamsConfig(cube_edge_m=2 * half, cube_mass_kg=mass))
  b, g = base.cube_body, base.geom["cube"]
  dofs = slice(base.cube_dof, base.cube_dof + 6)
  for field, idx in (
    ("body_mass", b),
    ("body_inertia", b),
    ("body_invweight0", b),
    ("dof_invweight0", dofs),
    ("dof_M0", dofs),
    ("dof_length", dofs),
    ("geom_size", g),
    ("geom_rbound", g),
    ("geom_aabb", g),
  ):
    np.testing.assert_allclose(
      getattr(s.m, field)[idx], getattr(c1, field)[idx], rtol=1e-9, err_msg=field
    )
  for field in ("body_subtreemass",):
    np.testing.assert_allclose(
      getattr(s.m, field) - getattr(base.m, field),
      getattr(c1, field) - getattr(c0, field),
      atol=1e-9,
    )
  for stat in ("meaninertia", "meanmass"):
    d_applied = getattr(s.m.stat, stat) - getattr(base.m.stat, stat)
    assert d_applied == pytest.approx(getattr(c1.stat, stat) - getattr(c0.stat, stat), rel=1e-9)


def test_friction_sets_the_cube_gripper_pairs_only():
  e = _env("static", cube_friction=0.6)
  m0, m = scene_lib.load_scene("static").m, e.scene.m
  for i in range(m.npair):
    name = m.pair(i).name
    expect = m0.pair_friction[i].copy()
    if name in sp.CUBE_GRIPPER_PAIRS:
      expect[:2] = 0.6
    np.testing.assert_array_equal(m.pair_friction[i], expect, err_msg=name)
  np.testing.assert_allclose(np.asarray(e.sim.mx.pair_friction), m.pair_friction, rtol=1e-6)


class _Traced(typing.NamedTuple):
  support_offset_m: jax.Array
  cube_edge_m: jax.Array
  cube_mass_kg: jax.Array
  cube_friction: jax.Array


def test_the_fields_apply_to_an_mjx_model_inside_jit():
  """model_fields on an mjx.Model with traced values (the way to randomise them per episode)
  gives the model that put_model makes of the applied C model."""
  p = config.SceneParamsConfig(
    support_offset_m=0.05, cube_edge_m=0.12, cube_mass_kg=2.0, cube_friction=0.8
  )
  base = scene_lib.load_scene("dock")
  mx0 = mjx.put_model(base.m, impl="jax")

  @jax.jit
  def apply(values):
    return sp.set_mjx_fields(mx0, sp.model_fields(mx0, base, _Traced(*values)))

  got = apply(tuple(jnp.float32(v) for v in dataclasses.astuple(p)))
  want = mjx.put_model(sp.with_params(base, p).m, impl="jax")
  fields = sp.model_fields(mx0, base, p)
  assert set(sp.model_fields(base.m, base, p)) - set(fields) == {"dof_length"}  # C only
  for field in fields:
    a, b = ((x.stat, field[5:]) if field.startswith("stat.") else (x, field) for x in (got, want))
    np.testing.assert_allclose(
      np.asarray(getattr(*a)), np.asarray(getattr(*b)), rtol=1e-6, atol=1e-7, err_msg=field
    )


def _rot(theta: float) -> np.ndarray:
  c, s = np.cos(theta), np.sin(theta)
  return np.array([[c, -s], [s, c]])


@pytest.mark.parametrize("model, code", [("mbzirc", 2), ("regular", 2), ("spectral", 3)])
def test_the_mean_wave_direction_rotates_the_elevation_field(model, code):
  """eta_theta(p, t) = eta_0(R(-theta) p, t), the same key: a rotated sea."""
  theta = 1.1
  key = jax.random.PRNGKey(5)
  w0, w1 = (
    sim_lib.sample_waves(config.WaveConfig(model=model, sea_state=code, mean_direction_rad=a), key)
    for a in (0.0, theta)
  )
  pts = np.random.default_rng(0).uniform(-20, 20, size=(64, 2))
  for t in (3.0, 17.5):
    eta1 = waves.elevation(w1, jnp.asarray(pts), t)
    eta0 = waves.elevation(w0, jnp.asarray(pts @ _rot(-theta).T), t)
    assert float(jnp.max(jnp.abs(eta1))) > 1e-3  # a real sea
    np.testing.assert_allclose(eta1, eta0, atol=TOL_ETA_M)


def test_the_mean_wave_direction_reaches_randomised_seas():
  """With sea states drawn per episode and a share of mbzirc seas (the lax.switch and padding
  paths of Sim.sample_sea), every draw is the theta = 0 draw rotated."""
  theta = -0.7
  sims = [
    sim_lib.Sim(
      config.SimConfig(
        scene="dock",
        waves=config.WaveConfig(model="spectral", mean_direction_rad=a),
        randomize=config.RandomizationConfig(sea_states=(1, 2), mbzirc_fraction=0.5),
      )
    )
    for a in (0.0, theta)
  ]
  pts = np.random.default_rng(1).uniform(-20, 20, size=(16, 2))
  for k in range(4):
    key = jax.random.PRNGKey(k)
    (c0, w0), (c1, w1) = (s.sample_sea(key) for s in sims)
    assert int(c0) == int(c1)
    np.testing.assert_allclose(
      waves.elevation(w1, pts, 9.0), waves.elevation(w0, pts @ _rot(-theta).T, 9.0), atol=1e-5
    )


def test_the_current_direction_flag_reaches_the_hull():
  args = eval_cli.parse(
    eval_cli.commands(eval_cli.policy.Policy()),
    ["scripted", "--hull.current-speed", "0.5", "--hull.current-direction-rad", "1.2"],
  )
  hull = args.overrides.apply(config.EnvConfig()).sim.hull
  assert (hull.current_speed, hull.current_direction_rad) == (0.5, 1.2)
  v = np.asarray(sim_lib.hull_params(hull).current_velocity)
  np.testing.assert_allclose(v, 0.5 * np.array([np.cos(1.2), np.sin(1.2)]), rtol=1e-6)
  cur = randomization.sample_current(hull, config.RandomizationConfig(), jax.random.PRNGKey(0))
  assert float(cur.direction_rad) == pytest.approx(1.2)
  env = dataclasses.replace(config.EnvConfig(), sim=config.SimConfig(scene="dock", hull=hull))
  assert ev.condition_fields(env)["current_direction_rad"] == 1.2


SCENE_FLAGS = [
  "--scene-params.support-offset-m",
  "-0.1",
  "--scene-params.cube-edge-m",
  "0.08",
  "--scene-params.cube-mass-kg",
  "2",
  "--scene-params.cube-friction",
  "0.7",
  "--waves.mean-direction-rad",
  "0.5",
]


@pytest.mark.parametrize("command", ["policy", "scripted"])
def test_the_eval_cli_takes_the_scene_flags(command):
  args = eval_cli.parse(eval_cli.commands(eval_cli.policy.Policy()), [command, *SCENE_FLAGS])
  env = args.overrides.apply(config.EnvConfig())
  assert env.sim.scene_params == config.SceneParamsConfig(
    support_offset_m=-0.1, cube_edge_m=0.08, cube_mass_kg=2.0, cube_friction=0.7
  )
  assert env.sim.waves.mean_direction_rad == 0.5
  env_lib.check_scene(env)  # within the bounds
  row = ev.condition_fields(env)
  assert (row["scene_support_offset_m"], row["scene_cube_mass_kg"]) == (-0.1, 2.0)
  assert row["wave_direction_rad"] == 0.5
  label = tables.condition_label({"wave_model": "mbzirc", "sea_state": 1, **row})
  assert "(scene cube edge m 0.08)" in label and "(wave direction rad 0.5)" in label
  paper_row = {"scene": "dock", "wave_model": "mbzirc", "sea_state": 1}
  assert tables.paper_cell(paper_row) == "0.870" and tables.paper_cell({**paper_row, **row}) == ""
  # Left out: the defaults, and no extra row fields.
  args = eval_cli.parse(eval_cli.commands(eval_cli.policy.Policy()), [command])
  env = args.overrides.apply(config.EnvConfig())
  assert env == config.EnvConfig()
  assert not any(k.startswith("scene_") for k in ev.condition_fields(env))


def test_stored_configs_without_the_fields_load_with_the_defaults():
  # a policy exported before the scene parameters and the wave direction existed
  body = json.loads(
    (ROOT / "policies" / "static_sac_gpu_3seeds" / "seed_00" / "policy.json").read_text()
  )["env"]
  assert "scene_params" not in body["sim"] and "mean_direction_rad" not in body["sim"]["waves"]
  env = config.from_dict(config.EnvConfig, body)
  assert env.sim.scene_params == config.SceneParamsConfig()
  assert env.sim.waves.mean_direction_rad == 0.0
  stored = json.loads(json.dumps(dataclasses.asdict(env)))
  assert config.from_dict(config.EnvConfig, stored) == env


@pytest.mark.parametrize(
  "sim_change, match",
  [
    (dict(scene_params=dict(cube_edge_m=0.0)), r"cube_edge_m must be a finite number > 0 m"),
    (dict(scene_params=dict(cube_edge_m=-0.1)), r"cube_edge_m must be a finite number > 0 m"),
    (dict(scene_params=dict(cube_mass_kg=0.0)), r"cube_mass_kg must be a finite number > 0 kg"),
    (dict(scene_params=dict(cube_friction=0.0)), r"cube_friction must be a finite number > 0"),
    (dict(scene_params=dict(cube_friction=-1.0)), r"cube_friction must be a finite number > 0"),
    (dict(scene_params=dict(support_offset_m=float("nan"))), r"support_offset_m must be a finite"),
    (
      dict(scene_params=dict(cube_edge_m=0.3)),
      r"does not fit between the open finger pads \(0\.274",
    ),
    (dict(scene_params=dict(cube_edge_m=0.003)), r"narrower than the closed finger pads' gap"),
    (
      dict(scene_params=dict(support_offset_m=-0.5)),
      r"out of the arm's reach: .*use an offset >= -0\.29",
    ),
    (
      dict(scene_params=dict(support_offset_m=0.3)),
      r"too high for a 0\.1 m cube: .*home pose.*<= 0\.19",
    ),
    (
      dict(waves=dict(mean_direction_rad=float("inf"))),
      r"waves.mean_direction_rad must be a finite",
    ),
    (dict(hull=dict(current_direction_rad=float("nan"))), r"current_direction_rad must be finite"),
  ],
)
@pytest.mark.parametrize("scene", SCENES)
def test_invalid_scene_parameters_name_the_fix(scene, sim_change, match):
  sub = {
    "scene_params": config.SceneParamsConfig,
    "waves": config.WaveConfig,
    "hull": config.HullConfig,
  }
  sim = config.SimConfig(scene=scene, **{k: sub[k](**v) for k, v in sim_change.items()})
  with pytest.raises(ValueError, match=match):
    env_lib.DockGraspEnv(config.EnvConfig(sim=sim))


def test_a_reach_bound_that_the_success_lift_sets():
  """A higher success lift lowers the highest offset below the home-pose bound (the lift at the
  far corner needs the wrist out of reach first)."""
  reward = config.RewardConfig(success_lift_m=0.5)
  sim = config.SimConfig(scene_params=config.SceneParamsConfig(support_offset_m=0.17))
  cfg = config.EnvConfig(sim=sim, reward=reward, workspace_z_top_m=0.6)
  with pytest.raises(ValueError, match=r"to lift it 0.5 m .*use an offset <= 0\.15"):
    env_lib.check_scene(cfg)


def test_the_eval_cli_rejects_a_bad_scene_in_one_line(capsys):
  code = eval_cli.main(["scripted", "--scene-params.cube-edge-m", "0.3", "--episodes", "1"])
  err = capsys.readouterr().err.strip().splitlines()
  assert code == 2 and len(err) == 1
  assert err[0].startswith("error: scene_params.cube_edge_m = 0.3 m does not fit")
