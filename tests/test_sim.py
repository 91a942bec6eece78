"""Tests of the MJX stepping core dockgrasp_mjx.physics.sim (dock scene, waves, hull forcing).

All rollouts share one jitted chunk function (CHUNK substeps of `Sim.substep` in a lax.scan that
records qpos, time and the wave elevation at the hull origin), so the whole module pays for three
MJX compiles: the chunk, a jitted reset with qpos, and the vmapped `Sim.step`.

Inputs of jitted functions are committed to the device (`commit`): with jax 0.10 a call with
uncommitted arrays (fresh `reset` output, `jnp.asarray`) followed by a call with committed ones
(jit outputs) compiles the function twice (~10 s each on CPU).
"""

import types

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from dockgrasp_mjx import config
from dockgrasp_mjx.physics import scene as scene_lib, sim as sim_lib, waves

CHUNK = 200  # substeps per jitted call (1 s at sim_dt = 0.005)
DT = 0.005

TOL_EQ_Z_M = 5e-3
TOL_EQ_ANGLE_DEG = 0.2
TOL_SETTLED_PTP_M = 2e-3  # heave peak-to-peak over the last 5 s once settled
TOL_STILL_M = 2e-3
TOL_STILL_DEG = 0.05
TOL_HEAVE_RATIO = 0.25
TOL_MJX_C_POS_M = 1e-3
TOL_MJX_C_DEG = 0.05
TOL_MJX_C_JOINT_RAD = 1e-3


def commit(tree):
  return jax.device_put(tree, jax.devices()[0])


def quat_mul(a, b):
  aw, ax, ay, az = np.moveaxis(a, -1, 0)
  bw, bx, by, bz = np.moveaxis(b, -1, 0)
  return np.stack(
    [
      aw * bw - ax * bx - ay * by - az * bz,
      aw * bx + ax * bw + ay * bz - az * by,
      aw * by - ax * bz + ay * bw + az * bx,
      aw * bz + ax * by - ay * bx + az * bw,
    ],
    axis=-1,
  )


def quat_angle_deg(q1, q2):
  """Rotation angle (deg) between unit quaternions (w, x, y, z), well conditioned near 0."""
  q1 = np.asarray(q1, np.float64)
  q2 = np.asarray(q2, np.float64)
  q1 = q1 / np.linalg.norm(q1, axis=-1, keepdims=True)
  q2 = q2 / np.linalg.norm(q2, axis=-1, keepdims=True)
  rel = quat_mul(q1 * np.array([1, -1, -1, -1]), q2)
  return np.degrees(2 * np.arctan2(np.linalg.norm(rel[..., 1:], axis=-1), np.abs(rel[..., 0])))


def roll_pitch(q):
  """Roll and pitch (rad) of R = Rz(yaw) Ry(pitch) Rx(roll) from quaternions (..., 4)."""
  w, x, y, z = np.moveaxis(np.asarray(q, np.float64), -1, 0)
  r20 = 2 * (x * z - w * y)
  r21 = 2 * (y * z + w * x)
  r22 = 1 - 2 * (x * x + y * y)
  return np.arctan2(r21, r22), -np.arcsin(np.clip(r20, -1, 1))


# ------------------------------------------------------------------------------------------------
# Fixtures


@pytest.fixture(scope="module")
def sims():
  """Dock-scene Sims for mbzirc sea states 0, 1, 2 (same model and hull forcing; only the
  wave sampling differs)."""
  return {
    k: sim_lib.Sim(
      config.SimConfig(scene="dock", waves=config.WaveConfig(model="mbzirc", sea_state=k))
    )
    for k in (0, 1, 2)
  }


@pytest.fixture(scope="module")
def home_ctrl(sims):
  return commit(jnp.asarray(scene_lib.home_ctrl(sims[0].scene), jnp.float32))


@pytest.fixture(scope="module")
def rollout(sims, home_ctrl):
  """run(state, seconds) -> (final state, qpos (n, nq), time (n,), eta at hull origin (n,))."""
  s = sims[0]
  h = s.scene.hull_qpos
  # The chunk is built on sims[0]; it is valid for the other sea states because substep depends
  # on the wave only through its argument.
  for other in sims.values():
    assert other.m.opt.timestep == s.m.opt.timestep and other.cfg.hull == s.cfg.hull

  @jax.jit
  def chunk(state, ctrl):
    d = state.data.replace(ctrl=ctrl)

    def body(d, _):
      d = s.substep(d, state.wave)
      eta = waves.elevation(state.wave, d.qpos[h : h + 2], d.time)
      return d, (d.qpos, d.time, eta)

    d, out = jax.lax.scan(body, d, None, length=CHUNK)
    return state.replace(data=d), out

  def run(state, seconds):
    n = int(round(seconds / (CHUNK * DT)))
    state = commit(state)
    outs = []
    for _ in range(n):
      state, out = chunk(state, home_ctrl)
      outs.append(out)
    qpos, t, eta = (np.concatenate([np.asarray(o[i], np.float64) for o in outs]) for i in range(3))
    return state, qpos, t, eta

  return run


@pytest.fixture(scope="module")
def sea_state_runs(sims, rollout):
  """50 s at sea states 1 and 2 (same key), from the calm equilibrium."""
  key = jax.random.PRNGKey(1)
  return {k: rollout(sims[k].reset(key), 50.0) for k in (1, 2)}


# ------------------------------------------------------------------------------------------------
# Calm water


def test_calm_water_settles_at_the_equilibrium(sims, rollout):
  s = sims[0]
  sc = s.scene
  h = sc.hull_qpos
  z_eq, roll_eq, pitch_eq = sc.equilibrium
  qpos = sc.home_qpos.copy()
  qpos[h + 2] += 0.02
  state = jax.jit(s.reset)(commit(jax.random.PRNGKey(0)), commit(jnp.asarray(qpos, jnp.float32)))
  assert float(state.data.qpos[h + 2]) == pytest.approx(z_eq + 0.02, abs=1e-6)
  np.testing.assert_allclose(state.wave.amplitude, 0.0, atol=0)  # sea state 0
  _, q, t, _ = rollout(state, 20.0)
  assert t[-1] == pytest.approx(20.0, abs=1e-3)
  assert q[: int(1 / DT), h + 2].min() < z_eq + 0.005  # it did move down from +2 cm
  last = t > t[-1] - 5.0
  z = q[last, h + 2]
  roll, pitch = roll_pitch(q[last, h + 3 : h + 7])
  assert z.mean() == pytest.approx(z_eq, abs=TOL_EQ_Z_M)
  assert np.degrees(abs(roll.mean() - roll_eq)) < TOL_EQ_ANGLE_DEG
  assert np.degrees(abs(pitch.mean() - pitch_eq)) < TOL_EQ_ANGLE_DEG
  assert np.ptp(z) < TOL_SETTLED_PTP_M
  # The arm is held at home throughout the last 5 s.
  np.testing.assert_allclose(
    q[last][:, sc.arm_qpos], np.broadcast_to(sc.home_q, (last.sum(), 6)), atol=5e-3
  )


def test_calm_water_from_equilibrium_stays_still(sims, rollout):
  s = sims[0]
  h = s.scene.hull_qpos
  state = s.reset(jax.random.PRNGKey(0))
  p0 = np.asarray(state.data.qpos[h : h + 7], np.float64)
  np.testing.assert_allclose(p0, s.scene.home_qpos[h : h + 7], atol=1e-6)
  _, q, _, eta = rollout(state, 20.0)
  disp = np.linalg.norm(q[:, h : h + 3] - p0[:3], axis=1)
  assert disp.max() < TOL_STILL_M, disp.max()
  assert quat_angle_deg(q[:, h + 3 : h + 7], p0[3:]).max() < TOL_STILL_DEG
  np.testing.assert_allclose(eta, 0.0, atol=0)


# ------------------------------------------------------------------------------------------------
# Waves


def heave_and_wave_ptp(run, h):
  _, q, t, eta = run
  sel = t > 10.0
  return np.ptp(q[sel, h + 2]), np.ptp(eta[sel]), np.corrcoef(q[sel, h + 2], eta[sel])[0, 1]


def test_heave_follows_the_waves(sims, sea_state_runs):
  h = sims[0].scene.hull_qpos
  heave2, eta2, corr2 = heave_and_wave_ptp(sea_state_runs[2], h)
  heave1, eta1, corr1 = heave_and_wave_ptp(sea_state_runs[1], h)
  # Quasi-static heave (natural frequency ~8.6 rad/s >> 1.26 rad/s): hull heave ~ wave height.
  assert abs(heave2 / eta2 - 1) < TOL_HEAVE_RATIO, (heave2, eta2)
  assert abs(heave1 / eta1 - 1) < TOL_HEAVE_RATIO, (heave1, eta1)
  assert corr2 > 0.9 and corr1 > 0.9  # in phase with the elevation at the hull origin
  # Sea state 2 (gain 0.5) moves more than sea state 1 (gain 0.3), which moves at all.
  assert heave2 > 0.1  # reference: max crest-trough ~0.38 m at sea state 2
  assert 0.01 < heave1 < heave2
  assert heave1 / heave2 == pytest.approx(0.3 / 0.5, rel=0.1)  # linear in the gain
  # Wave elevation p2p over 40 s is below the reference's max crest-trough (0.23 / 0.38 m).
  assert eta1 <= 0.23 + 1e-3 and eta2 <= 0.38 + 1e-3


def test_mjx_matches_c_mujoco(sims, rollout):
  s = sims[2]
  sc = s.scene
  h = sc.hull_qpos
  keys = jax.random.split(jax.random.PRNGKey(5), 2)
  batch = jax.vmap(s.reset)(keys)
  state0 = jax.tree.map(lambda x: x[0], batch)  # env 0
  wave0 = state0.wave
  assert float(jnp.max(wave0.amplitude)) > 0.05

  _, q_mjx, t_mjx, _ = rollout(state0, 2.0)
  assert len(q_mjx) == 400

  # C side: the same forcing, from the C data, through Sim.hull_xfrc (jax on the CPU).
  @jax.jit
  def xfrc(qpos, qvel, xipos, time, wave):
    return s.hull_xfrc(types.SimpleNamespace(qpos=qpos, qvel=qvel, xipos=xipos, time=time), wave)

  m = s.m
  assert m.opt.timestep == s.cfg.sim_dt == DT
  d = mujoco.MjData(m)
  d.qpos[:] = sc.home_qpos
  d.ctrl[:] = scene_lib.home_ctrl(sc)
  mujoco.mj_forward(m, d)
  # Same initial forcing as the MJX side.
  np.testing.assert_allclose(
    xfrc(d.qpos, d.qvel, d.xipos, d.time, wave0),
    s.hull_xfrc(state0.data, wave0),
    rtol=1e-5,
    atol=1e-2,
  )
  q_c, t_c = [], []
  for _ in range(400):
    d.xfrc_applied[:] = np.asarray(xfrc(d.qpos, d.qvel, d.xipos, d.time, wave0), np.float64)
    mujoco.mj_step(m, d)
    q_c.append(d.qpos.copy())
    t_c.append(d.time)
  q_c = np.array(q_c)
  np.testing.assert_allclose(t_mjx, t_c, atol=1e-5)
  # The hull really moved (waves ramping in), so the comparison is not trivial.
  assert np.ptp(q_c[:, h + 2]) > 0.01
  pos_err = np.linalg.norm(q_mjx[:, h : h + 3] - q_c[:, h : h + 3], axis=1).max()
  ang_err = quat_angle_deg(q_mjx[:, h + 3 : h + 7], q_c[:, h + 3 : h + 7]).max()
  joint_err = np.abs(q_mjx[:, sc.arm_qpos] - q_c[:, sc.arm_qpos]).max()
  print(
    f"MJX vs C over 400 substeps: pos {pos_err:.3g} m, angle {ang_err:.3g} deg, joints {joint_err:.3g} rad"
  )
  assert pos_err < TOL_MJX_C_POS_M, pos_err
  assert ang_err < TOL_MJX_C_DEG, ang_err
  assert joint_err < TOL_MJX_C_JOINT_RAD, joint_err


@pytest.mark.slow
def test_batched_reset_and_step(sims, rollout, home_ctrl):
  s = sims[2]
  h = s.scene.hull_qpos
  keys = jnp.stack(
    [jax.random.PRNGKey(0), jax.random.PRNGKey(1), jax.random.PRNGKey(2), jax.random.PRNGKey(0)]
  )
  batch = jax.vmap(s.reset)(keys)
  assert batch.data.qpos.shape == (4, s.m.nq)
  ph = np.asarray(batch.wave.phase)
  assert ph.shape == (4, 3)
  # Different keys: different wave phases; same key: identical waves.
  assert np.abs(ph[0] - ph[1]).max() > 1e-2 and np.abs(ph[0] - ph[2]).max() > 1e-2
  for leaf in jax.tree.leaves(batch.wave):
    np.testing.assert_array_equal(leaf[0], leaf[3])
  np.testing.assert_allclose(batch.wave.amplitude, np.broadcast_to(batch.wave.amplitude[0], (4, 3)))

  step = jax.jit(jax.vmap(lambda st, c: s.step(st, c, CHUNK), in_axes=(0, None)))
  batch = commit(batch)
  out = step(batch, home_ctrl)
  qpos = np.asarray(out.data.qpos)
  assert np.all(np.isfinite(qpos))
  np.testing.assert_allclose(np.asarray(out.data.time), CHUNK * DT, rtol=1e-5)
  # Determinism: identical keys -> identical results, bit for bit, and again on a second call.
  np.testing.assert_array_equal(qpos[0], qpos[3])
  np.testing.assert_array_equal(np.asarray(out.data.qvel[0]), np.asarray(out.data.qvel[3]))
  out2 = step(batch, home_ctrl)
  np.testing.assert_array_equal(np.asarray(out2.data.qpos), qpos)
  # Different waves -> different hull heave after 1 s.
  assert abs(qpos[0, h + 2] - qpos[1, h + 2]) > 1e-3
  # The batched Sim.step equals the single-environment substep rollout.
  _, q_single, _, _ = rollout(jax.tree.map(lambda x: x[1], batch), CHUNK * DT)
  np.testing.assert_allclose(qpos[1], q_single[-1], atol=1e-5)


# ------------------------------------------------------------------------------------------------
# Configuration


def test_config_validation():
  config.SimConfig().validate()
  config.SimConfig(scene="static", sim_dt=0.004).validate()
  with pytest.raises(ValueError) as e:  # the scene table's check (EnvSpec.validate calls it)
    scene_lib.check(config.SimConfig(scene="boat"))
  assert "static" in str(e.value) and "dock" in str(e.value)
  with pytest.raises(ValueError, match="scene must name a scene"):
    config.SimConfig(scene="").validate()
  with pytest.raises(ValueError, match="static"):
    sim_lib.Sim(config.SimConfig(scene="boat"))
  for dt in (0.01, 0.0, -0.001):
    with pytest.raises(ValueError, match="sim_dt"):
      config.SimConfig(sim_dt=dt).validate()
  with pytest.raises(ValueError, match="wave model"):
    config.WaveConfig(model="gerstner").validate()
  with pytest.raises(ValueError, match="valid codes"):
    config.WaveConfig(model="mbzirc", sea_state=3).validate()
  with pytest.raises(ValueError):
    config.WaveConfig(model="regular", sea_state=7).validate()
  with pytest.raises(ValueError):
    config.SimConfig(waves=config.WaveConfig(sea_state=4)).validate()
  config.WaveConfig(model="spectral", sea_state=6).validate()


def test_sim_does_not_modify_the_cached_scene():
  s = sim_lib.Sim(config.SimConfig(sim_dt=0.004))
  assert s.m.opt.timestep == 0.004
  assert scene_lib.load_scene("dock").m.opt.timestep == 0.005
  assert s.scene is scene_lib.load_scene("dock")
