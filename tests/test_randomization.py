"""Wave-aware training (issue #7): per-episode sea states and currents drawn at reset, the
curriculum's difficulty, the drifting current, the hull-velocity observation and config errors.

The pure draws are checked over 4096 keys without MJX; the env is compiled twice: a batched
reset of a randomised dock env (difficulty as an argument), and 3 steps of a dock env with
randomisation off whose paper observation must equal the numbers of the code before this change.
"""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from dockgrasp_mjx import config, presets
from dockgrasp_mjx.agents.sac import trainer
from dockgrasp_mjx.envs.grasp import env as env_lib
from dockgrasp_mjx.physics import hydro, randomization, sim as sim_lib, waves

N_DRAWS = 4096
TOL_SHARE = 0.03  # ~4 sigma of a share near 0.5 over 4096 draws


def draw_indices(rcfg, n=N_DRAWS, difficulty=None, seed=0):
  keys = jax.random.split(jax.random.PRNGKey(seed), n)
  return np.asarray(
    jax.jit(jax.vmap(lambda k: randomization.sea_state_index(rcfg, k, difficulty)))(keys)
  )


def test_sea_state_draw_frequencies_uniform_and_weighted():
  uni = draw_indices(config.RandomizationConfig(sea_states=(0, 1, 2, 3, 4)))
  np.testing.assert_allclose(np.bincount(uni, minlength=5) / N_DRAWS, 0.2, atol=TOL_SHARE)
  weighted = draw_indices(
    config.RandomizationConfig(sea_states=(0, 2, 4), sea_state_weights=(1.0, 2.0, 5.0)), seed=1
  )
  assert set(np.unique(weighted)) == {0, 1, 2}
  np.testing.assert_allclose(
    np.bincount(weighted, minlength=3) / N_DRAWS, [1 / 8, 2 / 8, 5 / 8], atol=TOL_SHARE
  )


def test_difficulty_caps_the_sea_state_and_the_current():
  rcfg = config.RandomizationConfig(sea_states=(0, 1, 2, 3, 4), current_max_m_s=0.5)
  assert np.all(draw_indices(rcfg, difficulty=0.0) == 0)
  half = draw_indices(rcfg, difficulty=0.5)
  assert set(np.unique(half)) == {0, 1, 2}  # codes <= 0 + 0.5 * 4
  np.testing.assert_allclose(np.bincount(half) / N_DRAWS, 1 / 3, atol=TOL_SHARE)
  assert set(np.unique(draw_indices(rcfg, difficulty=1.0))) == {0, 1, 2, 3, 4}
  hull = config.HullConfig()
  keys = jax.random.split(jax.random.PRNGKey(2), N_DRAWS)
  for d, vmax in ((0.0, 0.0), (0.5, 0.25), (1.0, 0.5)):
    cur = jax.vmap(lambda k: randomization.sample_current(hull, rcfg, k, d))(keys)  # noqa: B023
    speed = np.asarray(cur.speed_m_s)
    assert speed.min() >= 0 and speed.max() <= vmax + 1e-7
    if vmax:
      assert speed.max() > 0.99 * vmax and abs(speed.mean() / vmax - 0.5) < TOL_SHARE
      assert np.ptp(np.asarray(cur.direction_rad)) > 0.9 * 2 * np.pi  # random base direction


def test_curriculum_difficulty_schedule():
  f = randomization.curriculum_difficulty
  assert float(f(0, 0)) == 1.0 and float(f(10**6, 0)) == 1.0  # no curriculum
  np.testing.assert_allclose(
    [float(f(s, 1000, 0.2)) for s in (0, 500, 1000, 5000)], [0.2, 0.6, 1.0, 1.0], rtol=1e-6
  )
  assert float(jax.jit(lambda s: f(s, 1000))(jnp.int32(250))) == pytest.approx(0.25)


def test_current_direction_drifts_slowly_at_a_constant_speed():
  hull = config.HullConfig(current_direction_drift_rad=0.5, current_direction_period_s=120.0)
  rcfg = config.RandomizationConfig(current_max_m_s=0.5)
  keys = jax.random.split(jax.random.PRNGKey(3), 64)
  cur = jax.vmap(lambda k: randomization.sample_current(hull, rcfg, k))(keys)
  t = jnp.linspace(0.0, 240.0, 2401)  # two periods, 0.1 s apart
  vel = np.asarray(jax.vmap(lambda c: jax.vmap(lambda tt: hydro.current_velocity(c, tt))(t))(cur))
  speed = np.linalg.norm(vel, axis=-1)
  np.testing.assert_allclose(
    speed, np.broadcast_to(np.asarray(cur.speed_m_s)[:, None], speed.shape), rtol=1e-5, atol=1e-7
  )
  assert np.all(speed <= 0.5 + 1e-6)
  ang = np.unwrap(np.arctan2(vel[..., 1], vel[..., 0]), axis=1)
  fast = speed[:, 0] > 0.05  # direction well defined
  rate = np.abs(np.diff(ang[fast], axis=1)) / 0.1
  assert rate.max() <= 0.5 * 2 * np.pi / 120.0 * 1.01  # rad/s: slow
  np.testing.assert_allclose(np.ptp(ang[fast], axis=1), 2 * 0.5, rtol=0.01)  # +-drift
  assert np.ptp(np.asarray(cur.phase_rad)) > 3.0  # phase drawn per episode


def test_fixed_current_is_todays():
  """Without drift or randomisation the current is the constant HullParams field of before."""
  hull = config.HullConfig(current_speed=0.3, current_direction_rad=0.5)
  cur = randomization.sample_current(hull, config.RandomizationConfig(), jax.random.PRNGKey(0))
  assert float(cur.drift_rad) == 0.0 and float(cur.phase_rad) == 0.0
  np.testing.assert_allclose(
    hydro.current_velocity(cur, 37.0), sim_lib.hull_params(hull).current_velocity, rtol=1e-6
  )
  np.testing.assert_array_equal(
    sim_lib.hull_params(hull).current_velocity, jnp.array([0.3 * np.cos(0.5), 0.3 * np.sin(0.5)])
  )
  assert not hull.current_varies and config.HullConfig(current_random_direction=True).current_varies


def test_drifting_current_enters_the_hull_wrench():
  cfg = config.SimConfig(
    scene="dock",
    hull=config.HullConfig(current_direction_drift_rad=0.8, current_direction_period_s=20.0),
    randomize=config.RandomizationConfig(current_max_m_s=0.5),
  )
  s = sim_lib.Sim(cfg)
  st = s.reset(jax.random.PRNGKey(4))
  assert 0 < float(st.current.speed_m_s) <= 0.5
  h = s.scene
  angles = []
  for t in (0.0, 5.0, 12.5):
    d = st.data.replace(time=jnp.float32(t))
    got = s.hull_xfrc(d, st.wave, st.current)[h.hull_body]
    still = s.hull_xfrc(d, st.wave)[h.hull_body]  # the configured fixed current: none
    v = hydro.current_velocity(st.current, t)
    args = (
      st.wave,
      d.qpos[h.hull_qpos : h.hull_qpos + 7],
      d.qvel[h.hull_dof : h.hull_dof + 6],
      d.time,
    )
    want = hydro.hull_wrench(s.hull.replace(current_velocity=v), *args) - hydro.hull_wrench(
      s.hull, *args
    )
    np.testing.assert_allclose(got - still, want, rtol=1e-4, atol=1e-3)
    # The current drags the resting hull along it (positive-definite drag): the push from the
    # current alone has a positive component along the current at that time.
    push = np.asarray(got[:2] - still[:2])
    assert push @ np.asarray(v) > 0.5 * np.linalg.norm(push) * float(st.current.speed_m_s), t
    angles.append(np.arctan2(push[1], push[0]))
  assert np.ptp(np.unwrap(angles)) > 0.3  # the push turns with the current


def test_randomization_metrics():
  es = type("S", (), {})()
  es.info = {
    "sea_state": jnp.array([0, 0, 2, 2, 2, 4]),
    "current_speed": jnp.array([0.1, 0.2, 0.3, 0.0, 0.0, 0.6]),
  }
  es.metrics = {"success": jnp.array([1.0, 0.0, 1.0, 1.0, 0.0, 0.0])}
  m = trainer.randomization_metrics(config.RandomizationConfig(sea_states=(0, 2, 4, 6)), es, None)
  assert float(m["difficulty"]) == 1.0
  assert float(m["train_sea_state_mean"]) == pytest.approx(10 / 6)
  assert float(m["train_current_mean_m_s"]) == pytest.approx(0.2)
  assert [float(m[f"train_share/sea_state_{c}"]) for c in (0, 2, 4, 6)] == pytest.approx(
    [2 / 6, 3 / 6, 1 / 6, 0.0]
  )
  assert [float(m[f"train_success/sea_state_{c}"]) for c in (0, 2, 4, 6)] == pytest.approx(
    [0.5, 2 / 3, 0.0, 0.0]
  )


# ------------------------------------------------------------------------------------------------
# Config errors

DOCK = config.SimConfig(scene="dock")


def rnd(**kw):
  return dataclasses.replace(DOCK, randomize=config.RandomizationConfig(**kw))


@pytest.mark.parametrize(
  "make, match",
  [
    (
      lambda: rnd(sea_states=(0, 3)),
      r"randomize.sea_states: sea state 3 is not defined for wave "
      r"model 'mbzirc'; valid codes: 0, 1, 2",
    ),
    (lambda: rnd(sea_states=(0, 1, 1)), "repeated codes"),
    (lambda: rnd(sea_states=(0, 1), sea_state_weights=(1.0,)), "one weight per code"),
    (lambda: rnd(sea_state_weights=(1.0, 2.0)), "needs randomize.sea_states"),
    (lambda: rnd(sea_states=(0, 1), sea_state_weights=(1.0, 0.0)), "leave a code out"),
    (lambda: rnd(current_max_m_s=-0.1), "current_max_m_s must be a finite speed >= 0"),
    (lambda: rnd(mbzirc_fraction=1.5), r"mbzirc_fraction must be a share in \[0, 1\]"),
    (lambda: rnd(mbzirc_fraction=0.5), "set waves.model='spectral' \\(got 'mbzirc'\\)"),
    (
      lambda: dataclasses.replace(DOCK, hull=config.HullConfig(current_direction_drift_rad=-1.0)),
      "current_direction_drift_rad must be a finite number >= 0",
    ),
    (
      lambda: dataclasses.replace(DOCK, hull=config.HullConfig(current_direction_period_s=0.0)),
      "current_direction_period_s must be a finite number > 0",
    ),
  ],
)
def test_invalid_randomization_configs_raise(make, match):
  with pytest.raises(ValueError, match=match):
    make().validate()


def test_curriculum_config_errors_and_presets():
  smoke = presets.train_preset("smoke")
  with pytest.raises(ValueError, match="curriculum_env_steps needs randomisation"):
    dataclasses.replace(smoke, curriculum_env_steps=100).validate()
  with pytest.raises(ValueError, match=r"curriculum_start must be in \[0, 1\]"):
    dataclasses.replace(
      presets.train_preset("smoke", "waves_spectral"), curriculum_start=1.5
    ).validate()
  fw, fast = presets.train_preset("fast", "waves_spectral"), presets.train_preset("fast")
  fw.validate()
  assert dataclasses.replace(fw, env=fast.env, curriculum_env_steps=0) == fast  # fast + waves
  r = fw.env.sim.randomize
  assert fw.env.sim.scene == "dock" and fw.env.sim.waves.model == "spectral"
  assert r.sea_states == (0, 1, 2, 3, 4) and r.current_max_m_s == 0.5
  cw, cpu = presets.train_preset("cpu", "waves_mbzirc"), presets.train_preset("cpu")
  cw.validate()
  assert dataclasses.replace(cw, env=cpu.env) == cpu  # cpu + the paper's seas and a current
  assert cw.env.sim.waves.model == "mbzirc" and cw.env.sim.randomize.sea_states == (0, 1, 2)
  cw30 = presets.train_preset("cpu", "waves_mbzirc_30s")
  cw30.validate()
  assert cw30.env.horizon == 300 and dataclasses.replace(cw30.env, horizon=100) == cw.env
  cs30 = presets.train_preset("cpu", "waves_spectral_30s")
  cs30.validate()
  assert dataclasses.replace(cs30.env, horizon=100) == fw.env and cs30.env.horizon == 300
  assert dataclasses.replace(cs30, env=cpu.env) == cpu  # cpu + waves_spectral's seas, 30 s
  mixed = presets.train_preset("cpu", "waves_mixed_30s")
  mixed.validate()
  assert mixed.env.sim.randomize.mbzirc_fraction == 0.5
  assert dataclasses.replace(mixed.env.sim.randomize, mbzirc_fraction=0.0) == cs30.env.sim.randomize
  assert dataclasses.replace(mixed, env=cs30.env) == cs30  # waves_spectral_30s + mbzirc seas
  assert not config.TrainConfig().env.sim.randomize.active  # off by default


def test_mbzirc_fraction_mixes_the_papers_seas_into_spectral_ones():
  """Spectral sea state 3 with mbzirc_fraction 0.5: about half the episodes get mbzirc codes 0-2
  (uniform), each with exactly the padded mbzirc waves of its key; the rest keep their spectral
  waves. Fraction 1: all mbzirc; fraction 0: the spectral draw alone."""
  base = config.SimConfig(scene="dock", waves=config.WaveConfig(model="spectral", n_spectral=16))
  keys = jax.random.split(jax.random.PRNGKey(8), 2048)

  def draw(fraction):
    cfg = dataclasses.replace(
      base, randomize=config.RandomizationConfig(sea_states=(3,), mbzirc_fraction=fraction)
    )
    return jax.jit(jax.vmap(sim_lib.Sim(cfg).sample_sea))(keys)

  code, w = draw(0.5)
  code = np.asarray(code)
  m = code != 3
  assert set(np.unique(code)) == {0, 1, 2, 3} and abs(m.mean() - 0.5) < TOL_SHARE * 1.5
  np.testing.assert_allclose(np.bincount(code[m], minlength=3) / m.sum(), 1 / 3, atol=0.05)
  np.testing.assert_array_equal(np.asarray(w.amplitude)[m][:, 3:], 0.0)
  code0, w0 = draw(0.0)
  assert np.all(np.asarray(code0) == 3)
  for x, y in zip(jax.tree.leaves(w), jax.tree.leaves(w0)):  # spectral episodes unchanged
    np.testing.assert_array_equal(np.asarray(x)[~m], np.asarray(y)[~m])
  for b in np.nonzero(m)[0][:6]:
    k_wave = jax.random.split(jax.random.fold_in(keys[b], 3), 3)[2]
    ref = waves.pad(waves.sample(k_wave, "mbzirc", int(code[b])), 16)
    for x, y in zip(jax.tree.leaves(w), jax.tree.leaves(ref)):
      np.testing.assert_allclose(np.asarray(x)[b], np.asarray(y), rtol=1e-6, atol=1e-7)
  code1, _ = draw(1.0)
  assert set(np.unique(np.asarray(code1))) == {0, 1, 2}


# ------------------------------------------------------------------------------------------------
# The env


@pytest.fixture(scope="module")
def rand_env():
  return env_lib.DockGraspEnv(presets.train_preset("smoke", "waves_spectral").env)


@pytest.fixture(scope="module")
def rand_reset(rand_env):
  return jax.jit(jax.vmap(rand_env.reset, in_axes=(0, None)))


def test_randomised_reset_draws_sea_states_and_currents(rand_env, rand_reset):
  cfg = rand_env.cfg.sim
  keys = jax.random.split(jax.random.PRNGKey(5), 256)
  st = rand_reset(keys, jnp.float32(1.0))
  ss = np.asarray(st.info["sea_state"])
  assert set(np.unique(ss)) == set(cfg.randomize.sea_states)
  np.testing.assert_allclose(np.bincount(ss, minlength=5) / 256, 0.2, atol=0.1)
  # The waves are those of the drawn code, sampled directly with the same key.
  w = st.pipeline_state.wave
  k_wave = jax.vmap(lambda k: jax.random.split(k)[1])(keys)
  for c in cfg.randomize.sea_states:
    wc = dataclasses.replace(cfg.waves, sea_state=c)
    ref = jax.jit(jax.vmap(lambda k, wc=wc: sim_lib.sample_waves(wc, k)))(k_wave)
    for x, y in zip(jax.tree.leaves(w), jax.tree.leaves(ref)):
      np.testing.assert_allclose(
        np.asarray(x)[ss == c], np.asarray(y)[ss == c], rtol=1e-5, atol=1e-7
      )
  hs = 4 * np.sqrt(np.sum(np.asarray(w.amplitude, np.float64) ** 2, axis=1) / 2)
  lo = np.array([waves.SEA_STATES[c].height_min_m for c in ss])
  hi = np.array([waves.SEA_STATES[c].height_max_m for c in ss])
  assert np.all((hs >= lo - 1e-6) & (hs <= hi * (1 + 1e-5)))
  speed = np.asarray(st.info["current_speed"])
  assert speed.min() >= 0 and speed.max() <= 0.5 and speed.max() > 0.45
  np.testing.assert_array_equal(speed, np.asarray(st.pipeline_state.current.speed_m_s))
  assert np.ptp(np.asarray(st.info["current_direction_rad"])) > 5.0
  assert st.obs.shape == (256, 30)  # the paper's observation is kept
  # Difficulty 0: the calmest code and no current.
  calm = rand_reset(keys, jnp.float32(0.0))
  assert np.all(np.asarray(calm.info["sea_state"]) == 0)
  assert np.all(np.asarray(calm.info["current_speed"]) == 0)


# Frame t of the paper observation after 3 steps of GOLDEN_CFG from PRNGKey(11) with GOLDEN_ACTION,
# recorded with the code before randomisation existed (commit d255d0a, 2-core CPU).
GOLDEN_OBS = np.array(
  [
    [
      0.820404052734375,
      -0.16206613183021545,
      -0.5395434498786926,
      0.8776681423187256,
      -0.01130740623921156,
      -0.32632529735565186,
      0.26733753085136414,
      0.9977285265922546,
      0.025393009185791016,
      0.48122578859329224,
    ],
    [
      0.7361576557159424,
      -0.1779158115386963,
      -0.5395435094833374,
      0.8783788681030273,
      -0.012419766746461391,
      -0.3383631706237793,
      0.2967984974384308,
      0.9981642961502075,
      0.025348901748657227,
      0.12030887603759766,
    ],
  ]
)
GOLDEN_ACTION = jnp.array([0.5, -0.3, -1.0, 0.2, 1.0])
TOL_GOLDEN = 1e-5  # XLA version / fusion differences only; a changed key or force moves it more


@pytest.mark.slow
def test_randomisation_off_keeps_todays_numbers_and_hull_velocity_obs():
  """Randomisation off: the paper part of the observation after 3 dock steps (mbzirc sea state 2,
  0.3 m/s current) equals the numbers of before. The same env appends the hull velocity (task
  frame) to each frame: 16 numbers, stacked to 48."""
  cfg = config.EnvConfig(
    sim=config.SimConfig(
      scene="dock",
      waves=config.WaveConfig(model="mbzirc", sea_state=2),
      hull=config.HullConfig(current_speed=0.3, current_direction_rad=0.5),
    ),
    horizon=5,
    obs_hull_velocity=True,
  )
  e = env_lib.DockGraspEnv(cfg)
  assert e.observation_size == env_lib.observation_size(cfg) == 48 and e.frame_size == 16
  assert env_lib.observation_size(dataclasses.replace(cfg, obs_hull_velocity=False)) == 30
  reset, step = env_lib.make_batched(e)
  st = reset(jax.random.split(jax.random.PRNGKey(11), 2))
  assert np.all(np.asarray(st.info["sea_state"]) == 2)
  np.testing.assert_allclose(st.info["current_speed"], 0.3, rtol=1e-7)
  np.testing.assert_array_equal(np.asarray(st.obs[:, 10:16]), 0.0)  # the hull starts at rest
  a = jnp.tile(GOLDEN_ACTION, (2, 1))
  for _ in range(3):
    prev = np.asarray(st.obs)
    st = step(st, a)
  obs = np.asarray(st.obs)
  np.testing.assert_allclose(obs[:, :10], GOLDEN_OBS, atol=TOL_GOLDEN, rtol=0)
  np.testing.assert_array_equal(obs[:, 16:48], prev[:, 0:32])  # frames shift by 16
  sl = env_lib.obs_slices(e.obs_fields)
  d = st.pipeline_state.data
  s = e.scene
  qv = np.asarray(d.qvel[:, s.hull_dof : s.hull_dof + 6], np.float64)
  rot = np.asarray(d.xmat[:, s.hull_body], np.float64).reshape(2, 3, 3)
  lin = qv[:, :3] @ s.task_rot  # task_rot.T @ v
  ang = np.einsum("ij,bjk,bk->bi", s.task_rot.T, rot, qv[:, 3:])
  np.testing.assert_allclose(obs[:, sl["hull_lin_vel"]], lin, rtol=1e-5, atol=1e-6)
  np.testing.assert_allclose(obs[:, sl["hull_ang_vel"]], ang, rtol=1e-5, atol=1e-6)
  assert np.abs(obs[:, sl["hull_lin_vel"]]).max() > 1e-3  # the waves move the hull
