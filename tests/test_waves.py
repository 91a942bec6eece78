"""Tests of dockgrasp_mjx.physics.waves (reference: shared/reference/mbzirc_model.md section 5)."""

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from dockgrasp_mjx.physics import waves


# independent NumPy reference of the elevation -----------------------------------------------------
def np_elevation(amplitude, omega, wavenumber, direction, phase, tau, xy, t):
  """eta = ramp(t) * sum_i a_i cos(k_i (cos d_i x + sin d_i y) - w_i t + phi_i), float64 loops."""
  xy = np.asarray(xy, np.float64)
  t = np.broadcast_to(np.asarray(t, np.float64), xy.shape[:-1])
  out = np.zeros(xy.shape[:-1])
  for idx in np.ndindex(*xy.shape[:-1]):
    x, y = xy[idx]
    tt = t[idx]
    s = 0.0
    for a, w, k, d, p in zip(amplitude, omega, wavenumber, direction, phase):
      s += a * math.cos(k * (x * math.cos(d) + y * math.sin(d)) - w * tt + p)
    ramp = 1.0 - math.exp(-max(tt, 0.0) / tau) if tau > 0 else 1.0
    out[idx] = ramp * s
  return out


def random_params(rng, n, tau, dtype=np.float64):
  omega = rng.uniform(0.3, 3.0, n)
  return waves.WaveParams(
    amplitude=jnp.asarray(rng.uniform(0.0, 1.0, n), dtype),
    omega=jnp.asarray(omega, dtype),
    wavenumber=jnp.asarray(omega**2 / 9.81 * rng.uniform(0.8, 1.2, n), dtype),
    direction=jnp.asarray(rng.uniform(-np.pi, np.pi, n), dtype),
    phase=jnp.asarray(rng.uniform(0.0, 2 * np.pi, n), dtype),
    ramp_tau_s=jnp.asarray(tau, dtype),
  )


def np_fields(p):
  return [
    np.asarray(v, np.float64) for v in (p.amplitude, p.omega, p.wavenumber, p.direction, p.phase)
  ] + [float(p.ramp_tau_s)]


# WMO table ----------------------------------------------------------------------------------------
def test_wmo_table():
  expected = {
    0: (0.0, 0.0),
    1: (0.0, 0.1),
    2: (0.1, 0.5),
    3: (0.5, 1.25),
    4: (1.25, 2.5),
    5: (2.5, 4.0),
    6: (4.0, 6.0),
    7: (6.0, 9.0),
    8: (9.0, 14.0),
    9: (14.0, math.inf),
  }
  assert sorted(waves.SEA_STATES) == list(range(10))
  for code, (lo, hi) in expected.items():
    s = waves.SEA_STATES[code]
    assert s.code == code
    assert (s.height_min_m, s.height_max_m) == (lo, hi)
    assert isinstance(s.description, str) and s.description
  assert waves.SEA_STATES[0].description.startswith("Calm")
  assert waves.SEA_STATES[9].description == "Phenomenal"
  with pytest.raises(dataclasses.FrozenInstanceError):
    waves.SEA_STATES[3].height_max_m = 2.0
  assert waves.WAVE_MODELS == ("mbzirc", "regular", "spectral")


# MBZIRC PMS components ----------------------------------------------------------------------------
@pytest.mark.parametrize(
  "gain, amps", [(0.3, (0.0364, 0.0392, 0.0386)), (0.5, (0.0606, 0.0654, 0.0643))]
)
def test_mbzirc_components_match_reference(gain, amps):
  a, omega, k, d = waves.mbzirc_components(gain)
  np.testing.assert_allclose(a, amps, rtol=0.01)
  np.testing.assert_allclose(2 * np.pi / omega, (5.5, 5.0, 4.545), rtol=1e-3)
  np.testing.assert_allclose(2 * np.pi / k, (47.2, 39.0, 32.2), rtol=0.01)
  np.testing.assert_allclose(d, (-0.4, 0.0, 0.4), atol=1e-12)
  # the simulator's dispersion uses 9.8, not 9.81
  np.testing.assert_allclose(k, omega**2 / 9.8, rtol=1e-12)
  # rotated mean direction
  _, _, _, d2 = waves.mbzirc_components(gain, mean_direction_rad=1.0)
  np.testing.assert_allclose(d2, (0.6, 1.0, 1.4), atol=1e-12)


def test_mbzirc_sample_uses_gains_and_time_offset():
  for code, amps in ((1, (0.0364, 0.0392, 0.0386)), (2, (0.0606, 0.0654, 0.0643))):
    p = waves.sample(jax.random.PRNGKey(code), "mbzirc", code)
    np.testing.assert_allclose(p.amplitude, amps, rtol=0.01)
    np.testing.assert_allclose(p.direction, (-0.4, 0.0, 0.4), atol=1e-6)
    assert float(p.ramp_tau_s) == 2.0
  # With t0 < 1 s (shorter than every period) t0 is recoverable from each phase:
  # phase_i = -omega_i t0 mod 2 pi must give the same t0 for all three components.
  t0s = []
  for seed in range(5):
    p = waves.sample(jax.random.PRNGKey(seed), "mbzirc", 1, time_offset_max_s=1.0)
    ph = np.asarray(p.phase, np.float64)
    assert np.all((ph >= 0) & (ph < 2 * np.pi))
    t0 = np.mod(-ph, 2 * np.pi) / np.asarray(p.omega, np.float64)
    np.testing.assert_allclose(t0, t0[1], atol=1e-5)
    assert 0.0 <= t0[1] < 1.0
    t0s.append(t0[1])
    # and the field equals the simulator's zero-phase field shifted by t0 (after the ramp)
    a, w, k, d = waves.mbzirc_components(0.3)
    xy = np.array([[3.0, -2.0], [10.0, 4.0]])
    for t in (20.0, 33.3):
      ref = np_elevation(a, w, k, d, np.zeros(3), 0.0, xy, t + t0[1])
      ramp = 1 - math.exp(-t / 2.0)
      np.testing.assert_allclose(waves.elevation(p, xy, t), ramp * ref, atol=2e-6)
  assert np.ptp(t0s) > 0.1  # varies between keys


def test_mbzirc_random_direction():
  means = []
  for seed in range(6):
    p = waves.sample(jax.random.PRNGKey(seed), "mbzirc", 2, random_direction=True)
    d = np.asarray(p.direction, np.float64)
    np.testing.assert_allclose(np.diff(d), (0.4, 0.4), atol=1e-5)
    assert 0.0 <= d[1] < 2 * np.pi
    means.append(d[1])
  assert np.ptp(means) > 0.5
  p = waves.sample(jax.random.PRNGKey(0), "mbzirc", 2, mean_direction_rad=0.7)
  np.testing.assert_allclose(p.direction, (0.3, 0.7, 1.1), atol=1e-6)


# elevation ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("tau", [1.5, 0.0, -1.0])
def test_elevation_matches_numpy_reference_x64(tau):
  rng = np.random.default_rng(42)
  with jax.enable_x64(True):
    p = random_params(rng, 7, tau)
    xy = rng.uniform(-50, 50, (3, 4, 2))
    t_arr = rng.uniform(0.0, 8.0, (3, 4))  # inside the ramp's rise
    got = np.asarray(waves.elevation(p, xy, t_arr))
    ref = np_elevation(*np_fields(p), xy, t_arr)
    assert got.shape == (3, 4)
    np.testing.assert_allclose(got, ref, rtol=1e-5, atol=1e-12)
    for t in (0.0, 0.7, 4.2):  # scalar t
      got = np.asarray(jax.jit(waves.elevation)(p, xy, t))
      np.testing.assert_allclose(got, np_elevation(*np_fields(p), xy, t), rtol=1e-5, atol=1e-12)
    if tau > 0:
      np.testing.assert_array_equal(np.asarray(waves.elevation(p, xy, 0.0)), 0.0)
      unramped = p.replace(ramp_tau_s=jnp.asarray(0.0))
      np.testing.assert_allclose(
        waves.elevation(p, xy, tau),
        (1 - math.exp(-1)) * waves.elevation(unramped, xy, tau),
        rtol=1e-12,
      )


def test_elevation_float32_and_vmap_over_params():
  rng = np.random.default_rng(7)
  batch = [random_params(rng, 5, tau, np.float32) for tau in (2.0, 0.5, 0.0)]
  stacked = jax.tree.map(lambda *v: jnp.stack(v), *batch)
  xy = rng.uniform(-20, 20, (6, 2)).astype(np.float32)
  t = rng.uniform(0.0, 10.0, (6,)).astype(np.float32)
  got = jax.jit(jax.vmap(waves.elevation, in_axes=(0, None, None)))(stacked, xy, t)
  assert got.shape == (3, 6) and got.dtype == jnp.float32
  for b, p in enumerate(batch):
    ref = np_elevation(*np_fields(p), xy, t)
    np.testing.assert_allclose(got[b], ref, rtol=1e-5, atol=1e-5 * float(jnp.sum(p.amplitude)))


def test_elevation_broadcast_shapes():
  p = waves.sample(jax.random.PRNGKey(0), "spectral", 3)
  xy = jnp.zeros((4, 5, 2))
  assert waves.elevation(p, xy, 3.0).shape == (4, 5)
  assert waves.elevation(p, xy, jnp.ones((4, 5))).shape == (4, 5)
  assert waves.elevation(p, xy, jnp.ones((4, 1))).shape == (4, 5)
  assert waves.elevation(p, jnp.zeros((2,)), 3.0).shape == ()
  # a time series at one point
  t = jnp.linspace(0.0, 10.0, 11)
  assert waves.elevation(p, jnp.zeros((11, 2)), t).shape == (11,)


@pytest.mark.parametrize("model", waves.WAVE_MODELS)
def test_sea_state_zero_is_flat(model):
  xy = np.random.default_rng(0).uniform(-100, 100, (50, 2))
  t = np.linspace(0.0, 120.0, 50)
  for seed in range(3):
    p = waves.sample(jax.random.PRNGKey(seed), model, 0, random_direction=bool(seed % 2))
    assert p.amplitude.shape == (waves.num_components(model),)
    for leaf in jax.tree.leaves(p):
      assert np.all(np.isfinite(np.asarray(leaf)))
    np.testing.assert_array_equal(np.asarray(waves.elevation(p, xy, t)), 0.0)
    np.testing.assert_array_equal(np.asarray(waves.elevation(p, xy, 50.0)), 0.0)


# spectral model -----------------------------------------------------------------------------------
def _record_hs(p, duration_s=3 * 3600.0, rate_hz=2.0):
  t = jnp.arange(0.0, duration_s, 1.0 / rate_hz)
  eta = jax.jit(waves.elevation)(p, jnp.zeros((t.shape[0], 2)), t)
  return float(waves.significant_height(eta))


@pytest.mark.parametrize("spectrum", ["pm", "jonswap"])
def test_spectral_significant_height(spectrum):
  for code in range(1, 7):
    lo, hi = waves.SEA_STATES[code].height_min_m, waves.SEA_STATES[code].height_max_m
    hss = []
    for seed in range(2):
      p = waves.sample(jax.random.PRNGKey(1000 * code + seed), "spectral", code, spectrum=spectrum)
      assert p.amplitude.shape == (32,) and waves.num_components("spectral") >= 16
      a = np.asarray(p.amplitude, np.float64)
      hs = 4.0 * np.sqrt(np.sum(a**2) / 2.0)
      assert lo <= hs <= hi * (1 + 1e-6)
      assert hs > 0
      assert abs(_record_hs(p) / hs - 1.0) < 0.05, (code, seed, spectrum)
      hss.append(hs)
    assert hss[0] != hss[1]


def test_spectral_frequencies_and_peak():
  for spectrum in ("pm", "jonswap"):
    for seed in range(4):
      p = waves.sample(jax.random.PRNGKey(seed), "spectral", 4, spectrum=spectrum, n_spectral=40)
      a, w, k = (np.asarray(v, np.float64) for v in (p.amplitude, p.omega, p.wavenumber))
      hs = 4.0 * np.sqrt(np.sum(a**2) / 2.0)
      wp = 0.877 * np.sqrt(0.21 * 9.81 / hs)
      assert np.all(w >= 0.5 * wp * (1 - 1e-5)) and np.all(w <= 3.0 * wp * (1 + 1e-5))
      assert np.all(np.diff(w) > 0)  # one frequency per bin
      np.testing.assert_allclose(k, w**2 / 9.81, rtol=1e-5)
      # the largest component sits next to the spectral peak (bin width 2.5 wp / 40)
      assert abs(w[np.argmax(a)] / wp - 1.0) < 2 * 2.5 / 40
      ph = np.asarray(p.phase)
      assert np.all((ph >= 0) & (ph < 2 * np.pi))
  # fully developed PM: Tp ~ 5 s at Hs = 1 m
  assert abs(2 * np.pi / waves.pm_peak_omega(1.0) - 5.0) < 0.05
  assert np.isfinite(waves.pm_peak_omega(0.0))
  # JONSWAP concentrates energy at the peak more than PM (same key -> same Hs, frequencies)
  key = jax.random.PRNGKey(3)
  a_pm = np.asarray(waves.sample(key, "spectral", 4).amplitude)
  a_js = np.asarray(waves.sample(key, "spectral", 4, spectrum="jonswap").amplitude)
  assert a_js.max() > 1.3 * a_pm.max()
  np.testing.assert_allclose(np.sum(a_js**2), np.sum(a_pm**2), rtol=1e-5)


@pytest.mark.parametrize("s", [10.0, 2.0, 0.0])
def test_spectral_directional_spreading(s):
  # D(theta) ∝ cos^{2s}(theta/2): E[cos theta] = s / (s + 1)
  n = 4096
  p = waves.sample(
    jax.random.PRNGKey(11), "spectral", 3, n_spectral=n, spreading_s=s, mean_direction_rad=0.5
  )
  off = np.asarray(p.direction, np.float64) - 0.5
  assert np.all(np.abs(off) <= np.pi + 1e-6)
  assert abs(np.mean(np.cos(off)) - s / (s + 1.0)) < 0.03
  assert abs(np.mean(np.sin(off))) < 0.03  # symmetric about the mean direction


def test_spectral_component_count():
  assert waves.sample(jax.random.PRNGKey(0), "spectral", 2, n_spectral=16).amplitude.shape == (16,)
  for bad in (15, 0, 16.0, True):
    with pytest.raises(ValueError, match="16"):
      waves.sample(jax.random.PRNGKey(0), "spectral", 2, n_spectral=bad)
    with pytest.raises(ValueError, match="16"):
      waves.num_components("spectral", n_spectral=bad)
  assert waves.num_components("mbzirc") == 3
  assert waves.num_components("regular") == 1
  assert waves.num_components("spectral") == 32
  assert waves.num_components("spectral", 64) == 64


# sampling: determinism, keys, jit/vmap ------------------------------------------------------------
@pytest.mark.parametrize("model, code", [("mbzirc", 1), ("regular", 2), ("spectral", 3)])
def test_sample_deterministic_and_vmappable(model, code):
  keys = jax.random.split(jax.random.PRNGKey(5), 4)
  a = waves.sample(keys[0], model, code)
  b = waves.sample(keys[0], model, code)
  c = waves.sample(keys[1], model, code)
  for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b)):
    np.testing.assert_array_equal(x, y)
  assert not np.array_equal(a.phase, c.phase)
  batched = jax.jit(jax.vmap(lambda k: waves.sample(k, model, code)))(keys)
  n = waves.num_components(model)
  assert batched.amplitude.shape == (4, n) and batched.ramp_tau_s.shape == (4,)
  for i in range(4):
    single = waves.sample(keys[i], model, code)
    for x, y in zip(jax.tree.leaves(batched), jax.tree.leaves(single)):
      np.testing.assert_allclose(x[i], y, rtol=1e-6, atol=1e-6)
  # and the batch evaluates under vmap
  eta = jax.jit(jax.vmap(waves.elevation, in_axes=(0, None, None)))(batched, jnp.zeros((3, 2)), 7.0)
  assert eta.shape == (4, 3) and np.all(np.isfinite(eta))


@pytest.mark.parametrize(
  "model, codes", [("spectral", (0, 2, 4)), ("mbzirc", (0, 1, 2)), ("regular", (1, 3))]
)
def test_sample_among_equals_sample_of_the_indexed_code(model, codes):
  """A traced index (jit + vmap, as in a batched reset) picks exactly sample(key, codes[i])."""
  keys = jax.random.split(jax.random.PRNGKey(9), 6)
  idx = jnp.arange(6) % len(codes)
  opts = dict(n_spectral=16, random_direction=True, ramp_tau_s=1.5)
  got = jax.jit(jax.vmap(lambda k, i: waves.sample_among(k, model, codes, i, **opts)))(keys, idx)
  assert got.amplitude.shape == (6, waves.num_components(model, 16))
  for b in range(6):
    ref = waves.sample(keys[b], model, codes[int(idx[b])], **opts)
    for x, y in zip(jax.tree.leaves(got), jax.tree.leaves(ref)):
      np.testing.assert_allclose(x[b], y, rtol=1e-6, atol=1e-7)
  # different codes really give different waves (the index is not ignored)
  hs = 4 * np.sqrt(np.sum(np.asarray(got.amplitude, np.float64) ** 2, axis=1) / 2)
  assert len(set(np.round(hs, 6))) > 1
  with pytest.raises(ValueError, match="not defined for wave model 'mbzirc'"):
    waves.sample_among(keys[0], "mbzirc", (0, 5), 0)
  with pytest.raises(ValueError, match="at least one"):
    waves.sample_among(keys[0], "spectral", (), 0)


def test_pad_keeps_the_elevation_and_the_shape_of_the_other_model():
  """mbzirc's 3 components padded to spectral's 32: the same eta, numpy reference, x64."""
  with jax.enable_x64(True):
    p = waves.sample(jax.random.PRNGKey(4), "mbzirc", 2)
    q = waves.pad(p, 32)
    assert q.amplitude.shape == (32,) and q.amplitude.dtype == p.amplitude.dtype
    np.testing.assert_array_equal(np.asarray(q.amplitude[3:]), 0.0)
    xy = np.array([[0.3, -1.2], [5.0, 2.0], [-7.0, 0.4]])
    t = np.array([0.5, 3.0, 12.0])
    ref = np_elevation(*np_fields(p), xy, t)
    np.testing.assert_allclose(np.asarray(waves.elevation(q, xy, t)), ref, rtol=1e-12, atol=1e-12)
    assert np.abs(ref).max() > 0.01  # a sea state with waves
    assert waves.pad(p, 3).amplitude.shape == (3,)
    with pytest.raises(ValueError, match="cannot pad 3 wave components to 2"):
      waves.pad(p, 2)


def test_ramp_tau_option():
  p = waves.sample(jax.random.PRNGKey(0), "regular", 2, ramp_tau_s=0.0)
  assert float(p.ramp_tau_s) == 0.0
  # no ramp: the sinusoid's full value already at t = 0
  np.testing.assert_allclose(
    waves.elevation(p, jnp.zeros(2), 0.0), 0.5 * np.cos(float(p.phase[0])), rtol=1e-5
  )


# regular model ------------------------------------------------------------------------------------
@pytest.mark.parametrize("code, amp", [(1, 0.1), (2, 0.5), (3, 1.25), (6, 6.0)])
def test_regular(code, amp):
  p = waves.sample(jax.random.PRNGKey(code), "regular", code, mean_direction_rad=0.3)
  np.testing.assert_allclose(p.amplitude, [amp], rtol=1e-6)
  np.testing.assert_allclose(2 * np.pi / np.asarray(p.omega), [5.0], rtol=1e-6)
  np.testing.assert_allclose(p.wavenumber, np.asarray(p.omega) ** 2 / 9.81, rtol=1e-6)
  np.testing.assert_allclose(p.direction, [0.3], rtol=1e-6)
  xy = jnp.array([[2.0, -1.0]])
  t = jnp.linspace(40.0, 45.0, 2001)  # one period, long after the ramp (tau = 2 s)
  eta = waves.elevation(p, jnp.broadcast_to(xy, (t.shape[0], 2)), t)
  assert abs(float(jnp.max(eta) - jnp.min(eta)) / (2 * amp) - 1.0) < 1e-3
  # periodic with T = 5 s
  np.testing.assert_allclose(
    waves.elevation(p, xy, 41.3), waves.elevation(p, xy, 46.3), atol=1e-5 * amp
  )
  # during the ramp the swing is smaller
  t0 = jnp.linspace(0.0, 5.0, 2001)
  eta0 = waves.elevation(p, jnp.broadcast_to(xy, (t0.shape[0], 2)), t0)
  assert float(jnp.max(eta0) - jnp.min(eta0)) < 0.999 * 2 * amp


def test_significant_height():
  t = np.linspace(0.0, 1000.0, 100001)
  eta = 0.7 * np.sin(2 * np.pi * t / 5.0)
  hs = waves.significant_height(eta)
  assert isinstance(hs, (float, np.floating))
  np.testing.assert_allclose(hs, 4 * 0.7 / np.sqrt(2), rtol=1e-3)
  hs_j = waves.significant_height(jnp.asarray(eta))
  assert isinstance(hs_j, jax.Array)
  np.testing.assert_allclose(hs_j, hs, rtol=1e-4)
  np.testing.assert_allclose(
    waves.significant_height(np.stack([eta, 2 * eta]), axis=-1), [hs, 2 * hs], rtol=1e-9
  )


# validation ---------------------------------------------------------------------------------------
def test_validate_accepts_supported():
  for model, codes in (("mbzirc", range(3)), ("regular", range(7)), ("spectral", range(7))):
    for c in codes:
      waves.validate(model, c)
    waves.validate(model, np.int64(0))


@pytest.mark.parametrize("model", ["foo", "MBZIRC", "", None, 3])
def test_validate_bad_model(model):
  with pytest.raises(ValueError, match="valid: mbzirc, regular, spectral"):
    waves.validate(model, 1)
  with pytest.raises(ValueError, match="valid: mbzirc, regular, spectral"):
    waves.sample(jax.random.PRNGKey(0), model, 1)
  with pytest.raises(ValueError, match="valid: mbzirc, regular, spectral"):
    waves.num_components(model)


@pytest.mark.parametrize(
  "model, code, valid",
  [
    ("mbzirc", 3, "0, 1, 2"),
    ("mbzirc", 9, "0, 1, 2"),
    ("regular", 7, "0, 1, 2, 3, 4, 5, 6"),
    ("spectral", 7, "0, 1, 2, 3, 4, 5, 6"),
    ("spectral", -1, "0, 1, 2, 3, 4, 5, 6"),
    ("spectral", 10, "0, 1, 2, 3, 4, 5, 6"),
    ("mbzirc", -1, "0, 1, 2"),
    ("regular", 1.5, "0, 1, 2, 3, 4, 5, 6"),
    ("spectral", 2.0, "0, 1, 2, 3, 4, 5, 6"),
    ("mbzirc", True, "0, 1, 2"),
    ("mbzirc", "1", "0, 1, 2"),
    ("spectral", None, "0, 1, 2, 3, 4, 5, 6"),
  ],
)
def test_validate_bad_code(model, code, valid):
  with pytest.raises(ValueError, match=f"valid codes.*: {valid}$") as exc:
    waves.validate(model, code)
  assert repr(model) in str(exc.value)
  with pytest.raises(ValueError, match=f"valid codes.*: {valid}$"):
    waves.sample(jax.random.PRNGKey(0), model, code)


def test_validate_messages():
  with pytest.raises(ValueError) as exc:
    waves.validate("foo", 1)
  assert str(exc.value) == "unknown wave model 'foo'; valid: mbzirc, regular, spectral"
  with pytest.raises(ValueError) as exc:
    waves.validate("mbzirc", 7)
  assert (
    str(exc.value) == "sea state 7 is not defined for wave model 'mbzirc'; valid codes: 0, 1, 2"
  )
  with pytest.raises(ValueError) as exc:
    waves.validate("spectral", 10)
  assert "0, 1, 2, 3, 4, 5, 6, 7, 8, 9" in str(exc.value)  # the WMO list


def test_sample_bad_options():
  key = jax.random.PRNGKey(0)
  with pytest.raises(ValueError, match="pm, jonswap"):
    waves.sample(key, "spectral", 2, spectrum="bretschneider")
  with pytest.raises(ValueError, match="jonswap_gamma"):
    waves.sample(key, "spectral", 2, spectrum="jonswap", jonswap_gamma=0.5)
  with pytest.raises(ValueError, match="spreading_s"):
    waves.sample(key, "spectral", 2, spreading_s=-1.0)
  with pytest.raises(ValueError, match="time_offset_max_s"):
    waves.sample(key, "mbzirc", 1, time_offset_max_s=-1.0)
