"""SAC losses and one update step (automatic temperature, twin target critics, Polyak averaging).

Continuous hyperparameters live in the state (`Hyper`, and the learning rates inside the optax
states via `inject_hyperparams`), so a sweep can vmap over them.
Masked means: transitions with mask 0 (padding) do not count.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import optax
from flax import struct

from dockgrasp_mjx.agents.sac import networks
from dockgrasp_mjx.agents.sac.replay import Transition
from dockgrasp_mjx.config import SACConfig


@struct.dataclass
class Hyper:
  """Per-run continuous hyperparameters (arrays, so sweeps can vmap them).

  Attributes:
    gamma: discount.
    tau: Polyak factor.
    target_entropy: entropy target of the temperature loss.
    reward_scale: reward multiplier in the critic target.
  """

  gamma: jax.Array
  tau: jax.Array
  target_entropy: jax.Array
  reward_scale: jax.Array


@struct.dataclass
class SACState:
  """Everything SAC learns.

  Attributes:
    actor, critic, target: network parameters (target = Polyak average of critic).
    log_alpha: log of the entropy temperature.
    actor_opt, critic_opt, alpha_opt: optax states (learning rate inside, injectable).
    hyper: continuous hyperparameters.
    normalizer: running observation statistics.
    grad_steps: gradient steps taken.
  """

  actor: dict
  critic: dict
  target: dict
  log_alpha: jax.Array
  actor_opt: optax.OptState
  critic_opt: optax.OptState
  alpha_opt: optax.OptState
  hyper: Hyper
  normalizer: networks.Normalizer
  grad_steps: jax.Array


@dataclasses.dataclass(frozen=True)
class Nets:
  """The (stateless) flax modules and optimizer of a configuration."""

  actor: networks.Actor
  critic: networks.TwinCritic
  optimizer: optax.GradientTransformation
  normalize: bool
  actor_every: int = 1
  support: tuple[float, ...] | None = None  # atoms of a categorical critic (None: scalar)

  def q(self, critic_params, obs: jax.Array, action: jax.Array) -> jax.Array:
    """Q of both critics, (..., 2): the critics' outputs, or a categorical critic's means."""
    out = self.critic.apply(critic_params, obs, action)
    if self.support is None:
      return out
    return jnp.sum(jax.nn.softmax(out, axis=-1) * jnp.asarray(self.support), axis=-1)


def make_nets(cfg: SACConfig, action_size: int) -> Nets:
  opt = optax.inject_hyperparams(optax.adam)(learning_rate=cfg.learning_rate)
  support = None
  if cfg.critic_atoms:
    support = tuple(
      float(z) for z in np.linspace(cfg.critic_v_min, cfg.critic_v_max, cfg.critic_atoms)
    )
  return Nets(
    networks.Actor(tuple(cfg.actor_hidden), action_size),
    networks.TwinCritic(tuple(cfg.critic_hidden), cfg.critic_layer_norm, cfg.critic_atoms),
    opt,
    cfg.normalize_obs,
    cfg.actor_every,
    support,
  )


def init(
  nets: Nets,
  cfg: SACConfig,
  key: jax.Array,
  obs_size: int,
  action_size: int,
  learning_rate: jax.Array | None = None,
) -> SACState:
  ka, kc = jax.random.split(key)
  obs = jnp.zeros((1, obs_size))
  act = jnp.zeros((1, action_size))
  actor = nets.actor.init(ka, obs)
  critic = nets.critic.init(kc, obs, act)
  log_alpha = jnp.log(jnp.float32(cfg.init_alpha))
  lr = jnp.float32(cfg.learning_rate) if learning_rate is None else learning_rate

  def opt_init(p):
    s = nets.optimizer.init(p)
    s.hyperparams["learning_rate"] = jnp.array(lr, jnp.float32, copy=True)
    return s

  te = -float(action_size) if cfg.target_entropy is None else cfg.target_entropy
  hyper = Hyper(
    gamma=jnp.float32(cfg.gamma),
    tau=jnp.float32(cfg.tau),
    target_entropy=jnp.float32(te),
    reward_scale=jnp.float32(cfg.reward_scale),
  )
  target = jax.tree.map(lambda x: jnp.array(x, copy=True), critic)  # distinct buffers (donation)
  return SACState(
    actor=actor,
    critic=critic,
    target=target,
    log_alpha=log_alpha,
    actor_opt=opt_init(actor),
    critic_opt=opt_init(critic),
    alpha_opt=opt_init(log_alpha),
    hyper=hyper,
    normalizer=networks.Normalizer.create(obs_size),
    grad_steps=jnp.zeros((), jnp.int32),
  )


def _masked_mean(x: jax.Array, mask: jax.Array, axis_name: str | None = None) -> jax.Array:
  """Mean of x over mask; with axis_name, this device's share of the mean over all devices'
  batches (psum the shares to get it)."""
  count = jnp.sum(mask)
  if axis_name is not None:
    count = jax.lax.psum(count, axis_name)
  return jnp.sum(x * mask) / jnp.maximum(count, 1.0)


def policy_sample(nets: Nets, state: SACState, obs: jax.Array, key=None, eps=None):
  """Stochastic action and log-prob for raw observations, from `key` or from the standard
  normal draws `eps` (of the actions' shape)."""
  mean, log_std = nets.actor.apply(state.actor, state.normalizer(obs, nets.normalize))
  if eps is None:
    eps = jax.random.normal(key, mean.shape)
  return networks.tanh_gaussian(mean, log_std, eps)


def policy_mode(nets: Nets, actor_params, normalizer: networks.Normalizer, obs: jax.Array):
  """Deterministic action tanh(mean) for raw observations."""
  mean, _ = nets.actor.apply(actor_params, normalizer(obs, nets.normalize))
  return jnp.tanh(mean)


def actor_policy(nets: Nets):
  """The deterministic actor (its action distribution's mode) as a policy `policy(params, env,
  state) -> action` with params = (actor params, normaliser): the policy every agent exports."""

  def policy(params, env, state):
    del env
    actor, normalizer = params
    return policy_mode(nets, actor, normalizer, state.obs)

  return policy


def make_losses(nets: Nets, axis_name: str | None = None):
  """Returns (critic_loss, actor_loss, alpha_loss) closures over the modules. With axis_name
  (under shard_map), each is this device's share of the loss over all devices' batches."""

  def _mm(x, mask):
    return _masked_mean(x, mask, axis_name)

  def sample(mean, log_std, key):  # this device's rows of the draws for all devices' batches
    if axis_name is None:
      return networks.sample_tanh_gaussian(mean, log_std, key)
    rows = mean.shape[0]
    eps = jax.random.normal(key, (jax.lax.axis_size(axis_name) * rows,) + mean.shape[1:])
    eps = jax.lax.dynamic_slice_in_dim(eps, jax.lax.axis_index(axis_name) * rows, rows)
    return networks.tanh_gaussian(mean, log_std, eps)

  def critic_loss(critic, state: SACState, batch: Transition, key):
    h = state.hyper
    alpha = jnp.exp(state.log_alpha)
    obs = state.normalizer(batch.obs, nets.normalize)
    nxt = state.normalizer(batch.next_obs, nets.normalize)
    mean, log_std = nets.actor.apply(state.actor, nxt)
    a2, logp2 = sample(mean, log_std, key)
    r = h.reward_scale * batch.reward
    g = h.gamma * batch.discount
    if nets.support is not None:
      return categorical_critic_loss(critic, state, obs, batch, nxt, a2, alpha * logp2, r, g)
    q_next = jnp.min(nets.critic.apply(state.target, nxt, a2), axis=-1) - alpha * logp2
    y = jax.lax.stop_gradient(r + g * q_next)
    q = nets.critic.apply(critic, obs, batch.action)
    err = jnp.sum((q - y[..., None]) ** 2, axis=-1)
    return 0.5 * _mm(err, batch.mask), _mm(jnp.mean(q, axis=-1), batch.mask)

  def categorical_critic_loss(critic, state, obs, batch, nxt, a2, entropy_term, r, g):
    # The target twin of the lower mean (clipped double Q), its atoms moved to
    # r + g (z - alpha log pi) and projected back onto the support; both critics fit it by
    # cross-entropy.
    z = jnp.asarray(nets.support)
    p_next = jax.nn.softmax(nets.critic.apply(state.target, nxt, a2), axis=-1)  # (B, 2, K)
    lower = jnp.argmin(jnp.sum(p_next * z, axis=-1), axis=-1)  # (B,)
    p_min = jnp.take_along_axis(p_next, lower[:, None, None], axis=1)[:, 0]  # (B, K)
    tz = r[:, None] + g[:, None] * (z - entropy_term[:, None])
    m = jax.lax.stop_gradient(networks.project_categorical(tz, p_min, z))
    logp = jax.nn.log_softmax(nets.critic.apply(critic, obs, batch.action), axis=-1)
    ce = -jnp.sum(m[:, None, :] * logp, axis=(-1, -2))  # both twins
    q = jnp.sum(jnp.exp(logp) * z, axis=-1)
    return _mm(ce, batch.mask), _mm(jnp.mean(q, axis=-1), batch.mask)

  def actor_loss(actor, state: SACState, batch: Transition, key):
    alpha = jnp.exp(state.log_alpha)
    obs = state.normalizer(batch.obs, nets.normalize)
    mean, log_std = nets.actor.apply(actor, obs)
    a, logp = sample(mean, log_std, key)
    q = jnp.min(nets.q(state.critic, obs, a), axis=-1)
    return _mm(alpha * logp - q, batch.mask), logp

  def alpha_loss(log_alpha, state: SACState, logp, mask):
    ent = jax.lax.stop_gradient(logp + state.hyper.target_entropy)
    return _mm(-log_alpha * ent, mask)

  return critic_loss, actor_loss, alpha_loss


def make_update(nets: Nets, axis_name: str | None = None):
  """Returns update(state, batch, key) -> (state, metrics): critic, actor, alpha, then targets.
  With axis_name (under shard_map, each device holding a share of the batch), the gradients and
  metrics are summed over the devices: every device takes the same step, that of the whole
  batch."""
  critic_loss, actor_loss, alpha_loss = make_losses(nets, axis_name)
  opt = nets.optimizer

  def total(tree):
    return tree if axis_name is None else jax.lax.psum(tree, axis_name)

  def update(state: SACState, batch: Transition, key: jax.Array):
    kc, ka = jax.random.split(key)
    (lc, q_mean), gc = jax.value_and_grad(critic_loss, has_aux=True)(state.critic, state, batch, kc)
    lc, q_mean, gc = total((lc, q_mean, gc))
    upd, critic_opt = opt.update(gc, state.critic_opt, state.critic)
    critic = optax.apply_updates(state.critic, upd)
    state = state.replace(critic=critic, critic_opt=critic_opt)

    def actor_and_alpha(state):
      (la, logp), ga = jax.value_and_grad(actor_loss, has_aux=True)(state.actor, state, batch, ka)
      la, ga = total((la, ga))
      upd, actor_opt = opt.update(ga, state.actor_opt, state.actor)
      actor = optax.apply_updates(state.actor, upd)
      lt, gt = total(jax.value_and_grad(alpha_loss)(state.log_alpha, state, logp, batch.mask))
      upd, alpha_opt = opt.update(gt, state.alpha_opt, state.log_alpha)
      log_alpha = optax.apply_updates(state.log_alpha, upd)
      entropy = -total(_masked_mean(logp, batch.mask, axis_name))
      new = state.replace(
        actor=actor, actor_opt=actor_opt, log_alpha=log_alpha, alpha_opt=alpha_opt
      )
      return new, (la, lt, entropy)

    if nets.actor_every == 1:
      state, (la, lt, entropy) = actor_and_alpha(state)
    else:  # delayed: actor and temperature step on every actor_every-th gradient step

      def skip(state):
        aux = jax.eval_shape(lambda s: actor_and_alpha(s)[1], state)
        return state, jax.tree.map(lambda z: jnp.full(z.shape, jnp.nan, z.dtype), aux)

      state, (la, lt, entropy) = jax.lax.cond(
        state.grad_steps % nets.actor_every == 0, actor_and_alpha, skip, state
      )

    tau = state.hyper.tau
    target = jax.tree.map(lambda t, c: (1 - tau) * t + tau * c, state.target, critic)
    state = state.replace(target=target, grad_steps=state.grad_steps + 1)
    metrics = {
      "critic_loss": lc,
      "actor_loss": la,
      "alpha_loss": lt,
      "alpha": jnp.exp(state.log_alpha),
      "q_mean": q_mean,
      "entropy": entropy,
    }
    return state, metrics

  return update
