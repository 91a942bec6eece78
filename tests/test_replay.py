"""Tests of the ring-buffer replay (dockgrasp_mjx.agents.sac.replay): shapes, counters, wrap-around, sampling
of valid entries only, the memory estimate and its guard."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from dockgrasp_mjx.agents.sac import replay

OBS, ACT = 3, 2


def batch(values, obs_size=OBS, act_size=ACT):
  """Transitions whose every field carries its marker value v (obs = v, next_obs = v + 0.5, ...)."""
  v = jnp.asarray(values, jnp.float32)
  n = v.shape[0]
  return replay.Transition(
    obs=jnp.broadcast_to(v[:, None], (n, obs_size)),
    action=jnp.broadcast_to(-v[:, None], (n, act_size)),
    reward=v * 10.0,
    discount=jnp.ones(n),
    next_obs=jnp.broadcast_to(v[:, None] + 0.5, (n, obs_size)),
    mask=jnp.ones(n),
  )


def test_init_shapes_and_zero_counters():
  buf = replay.init(7, OBS, ACT)
  assert buf.capacity == 7
  assert buf.data.obs.shape == (7, OBS) and buf.data.next_obs.shape == (7, OBS)
  assert buf.data.action.shape == (7, ACT)
  for f in (buf.data.reward, buf.data.discount, buf.data.mask):
    assert f.shape == (7,)
  assert all(x.dtype == jnp.float32 for x in jax.tree.leaves(buf.data))
  assert int(buf.position) == 0 and int(buf.size) == 0


def test_init_rejects_empty_capacity():
  with pytest.raises(ValueError, match="capacity"):
    replay.init(0, OBS, ACT)


def test_insert_sample_shapes_and_counters():
  buf = replay.init(10, OBS, ACT)
  buf = replay.insert(buf, batch([1.0, 2.0, 3.0]))
  assert (int(buf.position), int(buf.size)) == (3, 3)
  buf = replay.insert(buf, batch([4.0, 5.0]))
  assert (int(buf.position), int(buf.size)) == (5, 5)
  np.testing.assert_array_equal(buf.data.reward[:6], [10, 20, 30, 40, 50, 0])
  np.testing.assert_array_equal(buf.data.obs[:5, 0], [1, 2, 3, 4, 5])
  s = replay.sample(buf, jax.random.PRNGKey(0), 16)
  assert s.obs.shape == (16, OBS) and s.next_obs.shape == (16, OBS)
  assert s.action.shape == (16, ACT)
  assert s.reward.shape == s.discount.shape == s.mask.shape == (16,)
  # Each sampled row is one whole stored transition (fields stay together).
  v = np.asarray(s.obs[:, 0])
  np.testing.assert_array_equal(s.reward, v * 10)
  np.testing.assert_array_equal(s.action, -np.repeat(v[:, None], ACT, 1))
  np.testing.assert_array_equal(s.next_obs, np.repeat(v[:, None] + 0.5, OBS, 1))


def test_wrap_around_overwrites_oldest_in_ring_order():
  buf = replay.init(5, OBS, ACT)
  buf = replay.insert(buf, batch([1.0, 2.0, 3.0]))
  buf = replay.insert(buf, batch([4.0, 5.0, 6.0, 7.0]))
  assert int(buf.position) == 2
  assert int(buf.size) == 5
  # Slots 0..4 after writing 1,2,3 then 4,5 (slots 3,4), 6,7 wrapping to slots 0,1.
  np.testing.assert_array_equal(buf.data.obs[:, 0], [6, 7, 3, 4, 5])
  np.testing.assert_array_equal(buf.data.reward, [60, 70, 30, 40, 50])
  np.testing.assert_array_equal(buf.data.next_obs[:, 2], [6.5, 7.5, 3.5, 4.5, 5.5])
  np.testing.assert_array_equal(buf.data.action[:, 1], [-6, -7, -3, -4, -5])
  # One more insert continues from position 2 (overwrites the oldest remaining entry, 3).
  buf = replay.insert(buf, batch([8.0]))
  assert (int(buf.position), int(buf.size)) == (3, 5)
  np.testing.assert_array_equal(buf.data.obs[:, 0], [6, 7, 8, 4, 5])


def test_insert_exactly_capacity_wraps_to_start():
  buf = replay.init(4, OBS, ACT)
  buf = replay.insert(buf, batch([1.0, 2.0]))
  buf = replay.insert(buf, batch([3.0, 4.0, 5.0, 6.0]))
  assert (int(buf.position), int(buf.size)) == (2, 4)
  np.testing.assert_array_equal(buf.data.obs[:, 0], [5, 6, 3, 4])


def test_insert_more_than_capacity_raises():
  buf = replay.init(5, OBS, ACT)
  with pytest.raises(ValueError, match="capacity 5"):
    replay.insert(buf, batch(np.arange(6.0)))


def test_sample_returns_only_valid_entries():
  buf = replay.init(10, OBS, ACT)
  markers = [11.0, 22.0, 33.0]
  buf = replay.insert(buf, batch(markers))
  s = replay.sample(buf, jax.random.PRNGKey(3), 4000)
  seen = set(np.asarray(s.obs[:, 0]).tolist())
  assert seen == set(markers)  # never an empty (zero) slot, and all three show up
  # Roughly uniform over the 3 valid entries (each ~1/3 of 4000; 5 sigma ~ 150).
  counts = np.array([(np.asarray(s.obs[:, 0]) == m).sum() for m in markers])
  assert np.all(np.abs(counts - 4000 / 3) < 150), counts


def test_sample_under_jit_with_traced_size():
  buf = replay.insert(replay.init(10, OBS, ACT), batch([5.0, 6.0]))
  s = jax.jit(replay.sample, static_argnums=2)(buf, jax.random.PRNGKey(1), 500)
  assert set(np.asarray(s.reward).tolist()) == {50.0, 60.0}


def test_bytes_per_transition():
  assert replay.bytes_per_transition(30, 5) == 272
  assert replay.bytes_per_transition(1, 1) == 4 * (2 + 1 + 3)
  # It is the real storage of init().
  buf = replay.init(100, 30, 5)
  nbytes = sum(x.nbytes for x in jax.tree.leaves(buf.data))
  assert nbytes == 100 * replay.bytes_per_transition(30, 5)


def test_check_fits():
  need = 1_000_000 * 272
  assert replay.check_fits(1_000_000, 30, 5, None) == need  # unknown free memory: no check
  assert replay.check_fits(1_000_000, 30, 5, 2 * need) == need  # exactly half: fits
  with pytest.raises(ValueError, match=r"needs 0\.25 GiB") as e:
    replay.check_fits(1_000_000, 30, 5, 2 * need - 1)
  assert "--replay-size" in str(e.value)
  with pytest.raises(ValueError, match=r"needs 2\.53 GiB"):
    replay.check_fits(10_000_000, 30, 5, 4 * 2**30)


def test_n_step_transition_by_hand():
  """Rewards 1, 2, 3 with gamma 0.5: no terminal -> 1 + 0.5 * 2 + 0.25 * 3 = 2.75, discount
  0.25 (the target adds gamma * 0.25 * Q = gamma^3 Q); a terminal at the second step -> 1 + 0.5 *
  2 = 2, discount 0; obs/action/mask of the first step, next_obs of the last."""
  w = jax.tree.map(lambda x: x[:, None], batch([1.0, 2.0, 3.0]))  # 3 steps of 1 env
  w = w.replace(reward=jnp.array([[1.0], [2.0], [3.0]]))
  t = replay.n_step(w, jnp.float32(0.5))
  assert float(t.reward[0]) == 2.75 and float(t.discount[0]) == 0.25
  np.testing.assert_array_equal(t.obs, w.obs[0])
  np.testing.assert_array_equal(t.action, w.action[0])
  np.testing.assert_array_equal(t.next_obs, w.next_obs[2])
  ended = replay.n_step(w.replace(discount=jnp.array([[1.0], [0.0], [1.0]])), jnp.float32(0.5))
  assert float(ended.reward[0]) == 2.0 and float(ended.discount[0]) == 0.0
  one = replay.n_step(jax.tree.map(lambda x: x[:1], w), jnp.float32(0.5))
  assert float(one.reward[0]) == 1.0 and float(one.discount[0]) == 1.0  # k = 1: the transition
