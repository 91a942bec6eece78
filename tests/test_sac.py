"""Tests of SAC (dockgrasp_mjx.agents.sac.losses, networks) on synthetic transitions with known answers.

Value probes: a one-step terminal problem (Q = r), a two-step chain (Q = r + gamma Q'), a 1-D
continuous bandit SAC must solve; then the temperature, Polyak averaging, masking, the
tanh-Gaussian log-density, determinism and config validation.
Training loops run inside one jitted `lax.scan`, so each probe costs one compile plus milliseconds
per update.
"""

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from dockgrasp_mjx import config, presets
from dockgrasp_mjx.agents.sac import losses, networks
from dockgrasp_mjx.agents.sac.replay import Transition

SMALL = dict(actor_hidden=(32, 32), critic_hidden=(32, 32), learning_rate=1e-3)


def small_cfg(**kw) -> config.SACConfig:
  return config.SACConfig(**{**SMALL, **kw})


def setup(obs_size, act_size, seed=0, **kw):
  cfg = small_cfg(**kw)
  nets = losses.make_nets(cfg, act_size)
  state = losses.init(nets, cfg, jax.random.PRNGKey(seed), obs_size, act_size)
  return cfg, nets, state


def run_updates(nets, state, make_batch, n, key):
  """n SAC updates in one jitted scan; make_batch(state, key) -> Transition (fresh every step)."""
  update = losses.make_update(nets)

  @jax.jit
  def go(state, key):
    def body(s, k):
      kb, ku = jax.random.split(k)
      s, m = update(s, make_batch(s, kb), ku)
      return s, m

    return jax.lax.scan(body, state, jax.random.split(key, n))

  return go(state, key)


def freeze_alpha(state, alpha=1e-8):
  """Temperature ~0 and frozen (alpha optimiser learning rate 0): entropy terms vanish."""
  opt = state.alpha_opt
  opt.hyperparams["learning_rate"] = jnp.zeros((), jnp.float32)
  return state.replace(log_alpha=jnp.log(jnp.float32(alpha)), alpha_opt=opt)


def q_values(nets, state, obs, act):
  return np.asarray(nets.critic.apply(state.critic, state.normalizer(obs, nets.normalize), act))


def uniform_actions(key, n, act_size):
  return jax.random.uniform(key, (n, act_size), minval=-1.0, maxval=1.0)


# -------------------------------------------------------------------------------------------------
# Value probes


def test_probe_one_step_terminal_q_equals_reward():
  obs_size, act_size, n = 3, 2, 64
  _, nets, state = setup(obs_size, act_size)
  obs = jnp.full((n, obs_size), 0.3)

  def make_batch(s, k):
    return Transition(
      obs=obs,
      action=uniform_actions(k, n, act_size),
      reward=jnp.ones(n),
      discount=jnp.zeros(n),
      next_obs=obs,
      mask=jnp.ones(n),
    )

  q0 = q_values(nets, state, obs[:1], jnp.zeros((1, act_size)))
  assert np.all(np.abs(q0 - 1.0) > 0.3)  # the freshly initialised critics are far from r
  state, m = run_updates(nets, state, make_batch, 1500, jax.random.PRNGKey(1))
  a = uniform_actions(jax.random.PRNGKey(99), 256, act_size)
  q = q_values(nets, state, jnp.full((256, obs_size), 0.3), a)
  assert q.shape == (256, 2)
  np.testing.assert_allclose(q, 1.0, atol=0.05)  # both critics, random actions
  assert float(m["critic_loss"][-1]) < 1e-3


def test_probe_two_step_chain_discounts_next_value():
  obs_size, act_size, n, gamma = 2, 2, 64, 0.9
  _, nets, state = setup(obs_size, act_size, gamma=gamma, tau=0.02)
  state = freeze_alpha(state)
  A, B = jnp.array([1.0, 0.0]), jnp.array([0.0, 1.0])
  half = n // 2
  obs = jnp.concatenate([jnp.tile(A, (half, 1)), jnp.tile(B, (half, 1))])
  nxt = jnp.concatenate([jnp.tile(B, (half, 1)), jnp.tile(A, (half, 1))])  # B's next is ignored
  reward = jnp.concatenate([jnp.full(half, 1.0), jnp.full(half, 2.0)])
  discount = jnp.concatenate([jnp.ones(half), jnp.zeros(half)])

  def make_batch(s, k):
    return Transition(
      obs=obs,
      action=uniform_actions(k, n, act_size),
      reward=reward,
      discount=discount,
      next_obs=nxt,
      mask=jnp.ones(n),
    )

  state, m = run_updates(nets, state, make_batch, 2500, jax.random.PRNGKey(2))
  assert float(m["alpha"][-1]) == pytest.approx(1e-8, rel=1e-4)  # the temperature stayed frozen
  a = uniform_actions(jax.random.PRNGKey(7), 128, act_size)
  qa = q_values(nets, state, jnp.tile(A, (128, 1)), a)
  qb = q_values(nets, state, jnp.tile(B, (128, 1)), a)
  np.testing.assert_allclose(qb, 2.0, atol=0.1)
  np.testing.assert_allclose(qa, 1.0 + gamma * 2.0, atol=0.1)


def test_sac_solves_continuous_bandit():
  n, best = 128, 0.6
  _, nets, state = setup(1, 1, seed=3)
  obs = jnp.ones((n, 1))

  def make_batch(s, k):
    a, _ = losses.policy_sample(nets, s, obs, k)
    return Transition(
      obs=obs,
      action=a,
      reward=-((a[:, 0] - best) ** 2),
      discount=jnp.zeros(n),
      next_obs=obs,
      mask=jnp.ones(n),
    )

  mode0 = float(losses.policy_mode(nets, state.actor, state.normalizer, obs[:1])[0, 0])
  assert abs(mode0 - best) > 0.3  # the initial policy is not already there
  state, m = run_updates(nets, state, make_batch, 2000, jax.random.PRNGKey(4))
  mode = float(losses.policy_mode(nets, state.actor, state.normalizer, obs[:1])[0, 0])
  assert abs(mode - best) < 0.1, (mode, {k: float(v[-1]) for k, v in m.items()})
  assert all(np.isfinite(np.asarray(v)).all() for v in m.values())


# -------------------------------------------------------------------------------------------------
# Temperature, Polyak, masking


def _random_batch(key, n, obs_size, act_size, mask=None):
  ko, ka, kr, kn, kd = jax.random.split(key, 5)
  return Transition(
    obs=jax.random.normal(ko, (n, obs_size)),
    action=uniform_actions(ka, n, act_size),
    reward=jax.random.normal(kr, (n,)),
    discount=(jax.random.uniform(kd, (n,)) > 0.2).astype(jnp.float32),
    next_obs=jax.random.normal(kn, (n, obs_size)),
    mask=jnp.ones(n) if mask is None else mask,
  )


@pytest.mark.parametrize("target_entropy, direction", [(5.0, +1), (-50.0, -1)])
def test_temperature_moves_toward_entropy_target(target_entropy, direction):
  # 2-D actions: a tanh-Gaussian's entropy is at most 2 log 2 ~ 1.39 < 5, and far above -50.
  obs_size, act_size = 4, 2
  _, nets, state = setup(obs_size, act_size, target_entropy=target_entropy)
  assert float(state.hyper.target_entropy) == target_entropy
  la0 = float(state.log_alpha)
  b = _random_batch(jax.random.PRNGKey(0), 64, obs_size, act_size)
  state, m = run_updates(nets, state, lambda s, k: b, 5, jax.random.PRNGKey(1))
  ent = np.asarray(m["entropy"])
  assert np.all(ent < 5.0) and np.all(ent > -50.0)
  steps = np.diff(np.concatenate([[la0], np.log(np.asarray(m["alpha"]))]))
  assert np.all(np.sign(steps) == direction), steps
  # Adam's first steps move log alpha by ~lr each.
  assert abs(float(state.log_alpha) - la0) == pytest.approx(5 * 1e-3, rel=0.05)


def test_default_target_entropy_is_minus_action_size():
  _, _, state = setup(3, 5)
  assert float(state.hyper.target_entropy) == -5.0
  assert float(jnp.exp(state.log_alpha)) == pytest.approx(0.5)


def test_polyak_tau_one_copies_critic():
  _, nets, state = setup(4, 2, tau=1.0)
  b = _random_batch(jax.random.PRNGKey(0), 32, 4, 2)
  new, _ = jax.jit(losses.make_update(nets))(state, b, jax.random.PRNGKey(1))
  moved = jax.tree.map(lambda a, b: bool(jnp.any(a != b)), new.critic, state.critic)
  assert all(jax.tree.leaves(moved))  # the critic did change in the update
  for t, c in zip(jax.tree.leaves(new.target), jax.tree.leaves(new.critic)):
    np.testing.assert_array_equal(t, c)


def test_polyak_small_tau_moves_target_by_tau_of_the_difference():
  tau = 0.005
  cfg, nets, state = setup(4, 2, tau=tau)
  # A target far from the critic, so the step tau * (critic - target) is large and measurable.
  other = losses.init(nets, cfg, jax.random.PRNGKey(123), 4, 2)
  state = state.replace(target=other.critic)
  b = _random_batch(jax.random.PRNGKey(0), 32, 4, 2)
  new, _ = jax.jit(losses.make_update(nets))(state, b, jax.random.PRNGKey(1))
  t_old = np.asarray(state.target["params"]["q1"]["Dense_0"]["kernel"], np.float64)
  c_new = np.asarray(new.critic["params"]["q1"]["Dense_0"]["kernel"], np.float64)
  t_new = np.asarray(new.target["params"]["q1"]["Dense_0"]["kernel"], np.float64)
  diff = c_new - t_old
  assert np.abs(diff).max() > 0.1
  np.testing.assert_allclose(t_new - t_old, tau * diff, rtol=1e-3, atol=1e-7)
  # Every leaf obeys the same rule.
  for to, cn, tn in zip(
    jax.tree.leaves(state.target), jax.tree.leaves(new.critic), jax.tree.leaves(new.target)
  ):
    np.testing.assert_allclose(
      tn, (1 - tau) * np.asarray(to, np.float64) + tau * np.asarray(cn), atol=1e-6
    )


def test_masked_transitions_do_not_count():
  obs_size, act_size, n_real, n_pad = 4, 2, 24, 8
  _, nets, state = setup(obs_size, act_size)
  real = _random_batch(jax.random.PRNGKey(0), n_real, obs_size, act_size)
  kp = jax.random.PRNGKey(5)

  def padded(reward, obs_scale):
    pad = _random_batch(kp, n_pad, obs_size, act_size, mask=jnp.zeros(n_pad))
    pad = pad.replace(
      reward=jnp.full(n_pad, reward), obs=pad.obs * obs_scale, next_obs=pad.next_obs * obs_scale
    )
    return jax.tree.map(lambda a, b: jnp.concatenate([a, b]), real, pad)

  big = padded(1e6, 100.0)  # huge rewards and observations in the padding
  tame = padded(0.0, 1.0)
  # The row-wise noise of the tanh-Gaussian samples must not depend on the batch length for the
  # batch without the padding rows to see the same noise (true with jax_threefry_partitionable).
  k = jax.random.PRNGKey(9)
  assert bool(
    jnp.all(
      jax.random.normal(k, (n_real + n_pad, act_size))[:n_real]
      == jax.random.normal(k, (n_real, act_size))
    )
  ), "precondition of this test"

  update = jax.jit(losses.make_update(nets))
  key = jax.random.PRNGKey(1)
  ref, m_ref = update(state, real, key)
  for b in (big, tame):
    got, m = update(state, b, key)
    for name in ("critic_loss", "actor_loss", "alpha_loss", "entropy", "alpha"):
      np.testing.assert_allclose(m[name], m_ref[name], rtol=1e-5, atol=1e-6, err_msg=name)
    for part in ("critic", "actor", "target", "log_alpha"):
      for x, y in zip(jax.tree.leaves(getattr(got, part)), jax.tree.leaves(getattr(ref, part))):
        np.testing.assert_allclose(x, y, rtol=1e-5, atol=1e-6, err_msg=part)

  # Gradients of the critic loss directly: identical with and without the padding.
  critic_loss, _, _ = losses.make_losses(nets)
  grad = jax.jit(jax.grad(lambda c, b: critic_loss(c, state, b, key)[0]))
  g_ref, g_big = grad(state.critic, real), grad(state.critic, big)
  for x, y in zip(jax.tree.leaves(g_big), jax.tree.leaves(g_ref)):
    np.testing.assert_allclose(x, y, rtol=1e-4, atol=1e-6)
  # A fully unmasked big batch would have changed everything (the check above has teeth).
  loud = big.replace(mask=jnp.ones(n_real + n_pad))
  assert float(update(state, loud, key)[1]["critic_loss"]) > 1e6


# -------------------------------------------------------------------------------------------------
# Tanh-Gaussian


def _tanh_gauss_density(a, mean, std, h=1e-6):
  """Density of a = tanh(u), u ~ N(mean, std), by change of variables with a finite-difference
  Jacobian (float64)."""
  a = np.asarray(a, np.float64)
  u = np.arctanh(a)
  gauss = np.exp(-0.5 * ((u - mean) / std) ** 2) / (std * math.sqrt(2 * math.pi))
  dadu = (np.tanh(u + h) - np.tanh(u - h)) / (2 * h)
  return gauss / dadu


def test_tanh_gaussian_log_prob_matches_density():
  mean, std, n = 0.4, 0.7, 200_000
  m = jnp.full((n, 1), mean)
  ls = jnp.full((n, 1), math.log(std))
  a, logp = jax.jit(networks.sample_tanh_gaussian)(m, ls, jax.random.PRNGKey(0))
  a, logp = np.asarray(a[:, 0], np.float64), np.asarray(logp)
  assert logp.shape == (n,)
  assert np.all(np.abs(a) < 1.0)  # open interval
  # Pointwise: the returned log-prob is the change-of-variables density at the sample.
  ok = np.abs(a) < 0.999  # away from the float32 resolution of atanh near +-1
  assert ok.mean() > 0.99
  np.testing.assert_allclose(logp[ok], np.log(_tanh_gauss_density(a[ok], mean, std)), atol=2e-3)
  # The samples follow that density: histogram vs the density integrated over each bin.
  edges = np.linspace(-1, 1, 41)
  counts, _ = np.histogram(a, edges)
  expected = []
  for lo, hi in zip(edges[:-1], edges[1:]):
    x = np.linspace(lo, hi, 201)[1:-1]
    expected.append(np.mean(_tanh_gauss_density(x, mean, std)) * (hi - lo) * n)
  expected = np.array(expected)
  sigma = np.sqrt(expected + 1)
  assert np.all(np.abs(counts - expected) < 5 * sigma + 0.01 * expected), (counts, expected)
  # And exp(logp) integrates to ~1: E_p[1/p] over (-1, 1) is its length 2.
  assert np.mean(np.exp(-logp)) == pytest.approx(2.0, rel=0.05)


def test_tanh_gaussian_log_prob_sums_over_dimensions():
  means = jnp.array([[0.2, -1.0, 0.5]])
  stds = jnp.array([[0.5, 0.3, 1.2]])
  m = jnp.tile(means, (1000, 1))
  ls = jnp.log(jnp.tile(stds, (1000, 1)))
  a, logp = networks.sample_tanh_gaussian(m, ls, jax.random.PRNGKey(1))
  assert a.shape == (1000, 3) and logp.shape == (1000,)
  a = np.asarray(a, np.float64)
  ok = np.all(np.abs(a) < 0.999, axis=1)
  per_dim = sum(
    np.log(_tanh_gauss_density(a[:, j], float(means[0, j]), float(stds[0, j]))) for j in range(3)
  )
  np.testing.assert_allclose(np.asarray(logp)[ok], per_dim[ok], atol=5e-3)


def test_tanh_gaussian_extreme_inputs_stay_finite_and_bounded():
  m = jnp.array([[30.0], [-30.0], [0.0]])
  ls = jnp.full((3, 1), networks.LOG_STD_MAX)
  a, logp = networks.sample_tanh_gaussian(m, ls, jax.random.PRNGKey(2))
  assert np.all(np.isfinite(np.asarray(logp)))
  # float32 tanh saturates to exactly +-1 for |u| > ~9: closed interval at the extremes.
  assert np.all(np.abs(np.asarray(a)) <= 1.0)


def test_actor_log_std_is_clipped():
  actor = networks.Actor((8,), 2)
  params = actor.init(jax.random.PRNGKey(0), jnp.zeros((1, 3)))
  _, log_std = actor.apply(params, jnp.full((5, 3), 1e4) * jnp.array([1.0, -1.0, 0.5]))
  assert np.all(np.asarray(log_std) >= networks.LOG_STD_MIN)
  assert np.all(np.asarray(log_std) <= networks.LOG_STD_MAX)


def test_normalizer_matches_numpy_over_batches():
  rng = np.random.default_rng(0)
  xs = [rng.normal(3.0, 2.0, (n, 4)) for n in (7, 1, 20)]
  norm = networks.Normalizer.create(4)
  for x in xs:
    norm = norm.update(jnp.asarray(x, jnp.float32))
  allx = np.concatenate(xs)
  assert float(norm.count) == 28
  np.testing.assert_allclose(norm.mean, allx.mean(0), rtol=1e-5)
  np.testing.assert_allclose(norm.m2 / (norm.count - 1), allx.var(0, ddof=1), rtol=1e-4)
  y = np.asarray(norm(jnp.asarray(allx, jnp.float32)))
  np.testing.assert_allclose(y, (allx - allx.mean(0)) / allx.std(0, ddof=1), rtol=1e-3, atol=1e-4)
  # Fresh normaliser: identity (up to the 1e-6 variance floor); disabled: identity.
  x = jnp.array([[0.5, -2.0, 3.0, 1.0]])
  np.testing.assert_allclose(networks.Normalizer.create(4)(x), x, rtol=1e-5)
  np.testing.assert_array_equal(norm(x, enabled=False), x)


def test_policy_mode_is_tanh_of_mean():
  obs_size = 5
  _, nets, state = setup(obs_size, 3)
  obs = jax.random.normal(jax.random.PRNGKey(0), (6, obs_size))
  mean, _ = nets.actor.apply(state.actor, state.normalizer(obs))
  np.testing.assert_allclose(
    losses.policy_mode(nets, state.actor, state.normalizer, obs),
    np.tanh(np.asarray(mean)),
    rtol=1e-6,
  )
  # Stochastic samples scatter around it and lie in [-1, 1].
  a, logp = losses.policy_sample(nets, state, obs, jax.random.PRNGKey(1))
  assert a.shape == (6, 3) and logp.shape == (6,)
  assert np.all(np.abs(np.asarray(a)) <= 1.0)


# -------------------------------------------------------------------------------------------------
# Determinism


def test_same_key_is_bitwise_deterministic_different_keys_differ():
  obs_size, act_size = 4, 2

  def run(seed):
    _, nets, state = setup(obs_size, act_size, seed=seed)
    b = _random_batch(jax.random.PRNGKey(10), 32, obs_size, act_size)
    state, _ = run_updates(nets, state, lambda s, k: b, 20, jax.random.PRNGKey(seed + 100))
    return state

  s1, s2, s3 = run(0), run(0), run(1)
  leaves1, leaves2, leaves3 = (
    jax.tree.leaves((s.actor, s.critic, s.target, s.log_alpha)) for s in (s1, s2, s3)
  )
  for x, y in zip(leaves1, leaves2):
    np.testing.assert_array_equal(x, y)
  assert int(s1.grad_steps) == 20
  differ = [not np.array_equal(x, y) for x, y in zip(leaves1, leaves3)]
  assert sum(differ) >= len(differ) - 1  # (log_alpha may coincide: Adam moves it by +-lr)


# -------------------------------------------------------------------------------------------------
# Config validation


def test_default_configs_validate():
  config.SACConfig().validate()
  config.TrainConfig().validate()
  for name in presets.SCALES:
    presets.train_preset(name).validate()


@pytest.mark.parametrize(
  "cfg, match",
  [
    (config.SACConfig(gamma=1.0), r"gamma must be in \(0, 1\), got 1\.0; the paper uses 0\.98"),
    (config.SACConfig(gamma=0.0), r"gamma must be in \(0, 1\)"),
    (config.SACConfig(batch_size=0), r"batch_size must be >= 1, got 0"),
    (config.SACConfig(tau=0.0), r"tau must be in \(0, 1\]"),
    (config.SACConfig(learning_rate=0.0), r"learning_rate and init_alpha must be > 0"),
    (config.SACConfig(critic_hidden=()), r"at least one layer"),
  ],
)
def test_sac_config_validation(cfg, match):
  with pytest.raises(ValueError, match=match):
    cfg.validate()


def test_train_config_validation():
  with pytest.raises(
    ValueError,
    match=r"num_envs \(10\) must be a positive multiple of "
    r"num_groups \(4\)",
  ):
    config.TrainConfig(num_envs=10, num_groups=4).validate()
  with pytest.raises(ValueError, match=r"replay_size \(64\) .* at least one batched step \(128\)"):
    config.TrainConfig(num_envs=128, replay_size=64).validate()
  with pytest.raises(ValueError, match=r"batch_size \(30\) must be a multiple of num_groups \(4\)"):
    config.TrainConfig(num_envs=8, num_groups=4, sac=config.SACConfig(batch_size=30)).validate()
  with pytest.raises(ValueError, match=r"num_groups \(3\) must be a multiple of the 2 devices"):
    config.TrainConfig(
      num_envs=6, num_groups=3, sac=config.SACConfig(batch_size=6), replay_size=600
    ).validate(n_devices=2)
  with pytest.raises(ValueError, match=r"max_wall_s must be >= 0 \(0 = no limit\), got -1"):
    config.TrainConfig(max_wall_s=-1).validate()
  with pytest.raises(
    ValueError, match=r"target_success must be > 0 \(above 1 = no target\), got 0"
  ):
    config.TrainConfig(target_success=0.0).validate()
  config.TrainConfig(target_success=2.0).validate()  # never reached: train to the other limits
  with pytest.raises(ValueError, match=r"gamma"):  # nested SAC config is validated too
    config.TrainConfig(sac=config.SACConfig(gamma=1.5)).validate()
  # The valid neighbour of the first case passes.
  config.TrainConfig(num_envs=12, num_groups=4).validate()


def test_unknown_preset_names_valid_ones():
  with pytest.raises(
    ValueError,
    match=r"unknown preset 'nope'; scales: paper, fast, cpu, smoke$",
  ):
    presets.train_preset("nope")


def test_smoke_preset_numbers():
  cfg = presets.train_preset("smoke")
  assert cfg.epoch_env_steps == cfg.num_envs * cfg.env.horizon == 80
  assert dataclasses.replace(cfg, num_groups=2).sac.batch_size % 2 == 0


def test_delayed_actor_steps_on_every_kth_update_and_the_critic_on_every_one():
  _, nets, state = setup(3, 2, actor_every=3)
  obs = jnp.full((16, 3), 0.3)
  batch = Transition(obs, jnp.zeros((16, 2)), jnp.ones(16), jnp.ones(16), obs, jnp.ones(16))
  update = jax.jit(losses.make_update(nets))
  seen = [state]
  for i in range(4):
    s, m = update(seen[-1], batch, jax.random.PRNGKey(i))
    seen.append(s)
    assert np.isnan(float(m["actor_loss"])) == (i % 3 != 0)  # skipped steps report NaN

  def same(a, b):
    return all(np.array_equal(x, y) for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b)))

  moved = [not same(seen[i].actor, seen[i + 1].actor) for i in range(4)]
  assert moved == [True, False, False, True]
  assert all(not same(seen[i].critic, seen[i + 1].critic) for i in range(4))
  assert [float(seen[i + 1].log_alpha != seen[i].log_alpha) for i in range(4)] == [1, 0, 0, 1]


def test_layer_norm_critic_has_its_scales_and_still_learns_q_equals_reward():
  obs_size, act_size, n = 3, 2, 64
  _, nets, state = setup(obs_size, act_size, critic_layer_norm=True)
  assert "LayerNorm_0" in state.critic["params"]["q1"]
  obs = jnp.full((n, obs_size), 0.3)

  def make_batch(s, k):
    a = uniform_actions(k, n, act_size)
    return Transition(obs, a, jnp.ones(n), jnp.zeros(n), obs, jnp.ones(n))

  state, m = run_updates(nets, state, make_batch, 1000, jax.random.PRNGKey(1))
  q = q_values(nets, state, obs, uniform_actions(jax.random.PRNGKey(9), n, act_size))
  np.testing.assert_allclose(q, 1.0, atol=0.05)


def test_recipe_options_validate():
  for bad in (dict(actor_every=0), dict(n_step=0)):
    with pytest.raises(ValueError, match="actor_every and n_step must be >= 1"):
      config.SACConfig(**bad).validate()


def test_categorical_projection_by_hand():
  """Support 0, 1, 2, 3: mass at 1.25 splits 0.75 / 0.25 between atoms 1 and 2; an atom on the
  support keeps its mass; points beyond the ends go to the ends; the total stays 1."""
  z = jnp.array([0.0, 1.0, 2.0, 3.0])
  pts = jnp.array([[1.25, 2.0, -4.0, 7.0]])
  probs = jnp.array([[0.4, 0.3, 0.2, 0.1]])
  m = networks.project_categorical(pts, probs, z)
  np.testing.assert_allclose(m, [[0.2, 0.4 * 0.75, 0.4 * 0.25 + 0.3, 0.1]], atol=1e-7)
  np.testing.assert_allclose(jnp.sum(m), 1.0, atol=1e-7)


def categorical_q(nets, state, obs, act):
  return np.asarray(nets.q(state.critic, state.normalizer(obs, nets.normalize), act))


def test_categorical_critic_probe_one_step_terminal_mean_equals_reward():
  """Q = r = 1 lies between two atoms of [-2, 2] (51 atoms, 0.08 apart): the learned
  distribution splits its mass between them and its mean is 1."""
  obs_size, act_size, n = 3, 2, 64
  _, nets, state = setup(obs_size, act_size, critic_atoms=51, critic_v_min=-2.0, critic_v_max=2.0)
  logits = nets.critic.apply(state.critic, jnp.zeros((1, obs_size)), jnp.zeros((1, act_size)))
  assert logits.shape == (1, 2, 51)
  obs = jnp.full((n, obs_size), 0.3)

  def make_batch(s, k):
    a = uniform_actions(k, n, act_size)
    return Transition(obs, a, jnp.ones(n), jnp.zeros(n), obs, jnp.ones(n))

  state, m = run_updates(nets, state, make_batch, 1500, jax.random.PRNGKey(1))
  q = categorical_q(nets, state, obs, uniform_actions(jax.random.PRNGKey(9), n, act_size))
  assert q.shape == (n, 2)
  np.testing.assert_allclose(q, 1.0, atol=0.05)
  # the cross-entropy's floor is the entropy of the two-atom target (0.5 / 0.5 at r = 1)
  z = np.linspace(-2, 2, 51)
  b = (1.0 + 2.0) / (z[1] - z[0])
  w = b - np.floor(b)
  h = -(w * np.log(w) + (1 - w) * np.log(1 - w)) if 0 < w < 1 else 0.0
  assert float(m["critic_loss"][-1]) == pytest.approx(2 * h, abs=0.05)


def test_categorical_critic_probe_two_step_chain_discounts_next_value():
  obs_size, act_size, n, gamma = 2, 2, 64, 0.9
  kw = dict(gamma=gamma, tau=0.02, critic_atoms=41, critic_v_min=0.0, critic_v_max=4.0)
  _, nets, state = setup(obs_size, act_size, **kw)
  state = freeze_alpha(state)
  A, B = jnp.array([1.0, 0.0]), jnp.array([0.0, 1.0])
  half = n // 2
  obs = jnp.concatenate([jnp.tile(A, (half, 1)), jnp.tile(B, (half, 1))])
  nxt = jnp.concatenate([jnp.tile(B, (half, 1)), jnp.tile(A, (half, 1))])
  reward = jnp.concatenate([jnp.full(half, 1.0), jnp.full(half, 2.0)])
  discount = jnp.concatenate([jnp.ones(half), jnp.zeros(half)])

  def make_batch(s, k):
    a = uniform_actions(k, n, act_size)
    return Transition(obs, a, reward, discount, nxt, jnp.ones(n))

  state, _ = run_updates(nets, state, make_batch, 2500, jax.random.PRNGKey(2))
  a = uniform_actions(jax.random.PRNGKey(7), 128, act_size)
  np.testing.assert_allclose(categorical_q(nets, state, jnp.tile(B, (128, 1)), a), 2.0, atol=0.1)
  qa = categorical_q(nets, state, jnp.tile(A, (128, 1)), a)
  np.testing.assert_allclose(qa, 1.0 + gamma * 2.0, atol=0.1)


def test_categorical_critic_options_validate():
  with pytest.raises(ValueError, match="critic_atoms must be 0 .* or >= 2, got 1"):
    config.SACConfig(critic_atoms=1).validate()
  with pytest.raises(ValueError, match="critic_v_min .* must be below critic_v_max"):
    config.SACConfig(critic_atoms=51, critic_v_min=5.0, critic_v_max=5.0).validate()
  config.SACConfig(critic_atoms=101).validate()
