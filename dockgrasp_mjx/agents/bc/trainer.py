"""Behaviour cloning of the environment's scripted baseline, as a jitted epoch like SAC's.

Epoch (jitted, state donated): reset all envs, then for each of `horizon` control steps: the
expert (the env's "scripted" baseline) gives its action a* for every env; the envs step with
a* + N(0, action_noise) clipped to [-1, 1] (noise injected into the demonstrations, so that they
cover the states a slightly wrong policy reaches, and a* labels each of them); (observation, a*)
goes into a ring buffer; `updates_per_step` gradient steps fit the actor's mode tanh(mean) to a*
(mean squared error over a minibatch of the buffer). The actor and the observation normaliser are
SAC's (agents/sac/: the `actor_hidden` and `normalize_obs` of cfg.sac), so the exported policy
has the same file format and a SAC run can start from it (`--init-from`).

The state's interface is the one run/loop.py drives (agents/registry.py). A sweep's members
(leading axis M: learning rate and seed of each; gamma and tau are SAC's and unused here) are one
vmapped epoch on one device.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import optax
from flax import struct

from dockgrasp_mjx import config
from dockgrasp_mjx.agents import training_state
from dockgrasp_mjx.agents.sac import losses, networks, replay as replay_lib
from dockgrasp_mjx.envs import registry


@struct.dataclass
class BCState:
  """The learner: actor params, its optimiser, the observation normaliser, gradient steps."""

  actor: object
  opt: object
  normalizer: networks.Normalizer
  grad_steps: jax.Array


@struct.dataclass
class TrainerState(training_state.TrainingState):
  """The full training state (what a checkpoint holds): the learner, the demonstrations (a ring
  buffer whose `action` is the expert's label), the run's key and counters."""

  LEARNER = "bc"

  bc: BCState
  replay: replay_lib.Replay
  key: jax.Array
  env_steps: jax.Array
  epoch: jax.Array

  def learned_from(self, got: TrainerState) -> TrainerState:
    """This fresh state with `got`'s learner, keeping this state's learning rate."""
    opt = got.bc.opt
    lr = self.bc.opt.hyperparams["learning_rate"]
    opt = opt._replace(hyperparams={**opt.hyperparams, "learning_rate": lr})
    return self.replace(bc=got.bc.replace(opt=opt))


def usable_devices(cfg: config.TrainConfig, members: int | None = None) -> list:
  """One device: behaviour cloning's epoch is small (a sweep's members share it too)."""
  del cfg, members
  return jax.local_devices()[:1]


class Trainer:
  """Builds the jitted epoch of behaviour cloning for a TrainConfig (cfg.bc, cfg.sac's actor)."""

  def __init__(self, cfg: config.TrainConfig, devices=None, members: int | None = None):
    self.cfg = cfg  # validated where the run starts (run/loop.py)
    self.devices = list(devices) if devices is not None else usable_devices(cfg, members)
    if len(self.devices) != 1:
      raise ValueError(f"behaviour cloning runs on one device, got {len(self.devices)}")
    self.members = members
    self.env = registry.make(cfg.env)
    self.expert = registry.of(cfg.env).baseline("scripted")
    self.obs_size = self.env.observation_size
    self.act_size = self.env.action_size
    self.nets = losses.make_nets(cfg.sac, self.act_size)
    self.optimizer = optax.inject_hyperparams(optax.adam)(learning_rate=cfg.bc.learning_rate)
    self.policy = losses.actor_policy(self.nets)
    self.export_meta = {
      "actor_hidden": list(cfg.sac.actor_hidden),
      "normalize_obs": cfg.sac.normalize_obs,
    }
    epoch = self._epoch if members is None else jax.vmap(self._epoch)
    self.epoch = jax.jit(epoch, donate_argnums=0)

  def init(self, key: jax.Array, learning_rate=None) -> TrainerState:
    """A fresh training state on the device."""
    ts = self.init_state(key, learning_rate)
    return self.place(jax.tree.map(lambda x: jnp.array(x, copy=True), ts))

  def init_members(self, members: list[tuple[float, float, float, int]]) -> TrainerState:
    """The stacked initial state of a sweep's members, each (learning rate, gamma, tau, seed)
    (config.SweepConfig.members; gamma and tau unused)."""
    if self.members != len(members):
      raise ValueError(f"this Trainer was built for {self.members} members, got {len(members)}")
    lr = jnp.array([m[0] for m in members], jnp.float32)
    keys = jnp.stack([jax.random.PRNGKey(m[3]) for m in members])
    return self.place(jax.jit(jax.vmap(self.init_state))(keys, lr))

  def init_state(self, key: jax.Array, learning_rate=None) -> TrainerState:
    """Pure (vmappable) initial state; learning_rate may be a traced scalar."""
    k_actor, k_run = jax.random.split(key)
    actor = self.nets.actor.init(k_actor, jnp.zeros((1, self.obs_size)))
    opt = self.optimizer.init(actor)
    lr = self.cfg.bc.learning_rate if learning_rate is None else learning_rate
    opt.hyperparams["learning_rate"] = jnp.array(lr, jnp.float32, copy=True)
    bc = BCState(
      actor=actor,
      opt=opt,
      normalizer=networks.Normalizer.create(self.obs_size),
      grad_steps=jnp.zeros((), jnp.int32),
    )
    return TrainerState(
      bc=bc,
      replay=replay_lib.init(self.cfg.replay_size, self.obs_size, self.act_size),
      key=k_run,
      env_steps=jnp.zeros((), jnp.int32),
      epoch=jnp.zeros((), jnp.int32),
    )

  def place(self, ts: TrainerState) -> TrainerState:
    return jax.device_put(ts, self.devices[0])

  def loss(self, actor, normalizer, batch: replay_lib.Transition) -> jax.Array:
    """Mean squared error of the actor's mode against the expert's action, over real rows."""
    act = losses.policy_mode(self.nets, actor, normalizer, batch.obs)
    err = jnp.sum((act - batch.action) ** 2, axis=-1)
    return jnp.sum(err * batch.mask) / jnp.maximum(jnp.sum(batch.mask), 1.0)

  def _epoch(self, ts: TrainerState):
    cfg, env = self.cfg, self.env
    n = cfg.num_envs
    key, k_reset, k_loop = jax.random.split(ts.key, 3)
    env_state = jax.vmap(env.reset)(jax.random.split(k_reset, n))
    expert = jax.vmap(lambda s: self.expert(None, env, s))

    def update(bc: BCState, k: jax.Array, replay):
      batch = replay_lib.sample(replay, k, cfg.bc.batch_size)
      loss, grads = jax.value_and_grad(self.loss)(bc.actor, bc.normalizer, batch)
      upd, opt = self.optimizer.update(grads, bc.opt, bc.actor)
      actor = optax.apply_updates(bc.actor, upd)
      return bc.replace(actor=actor, opt=opt, grad_steps=bc.grad_steps + 1), loss

    def step(carry, _):
      bc, replay, es, key = carry
      key, k_noise, k_upd = jax.random.split(key, 3)
      label = expert(es)
      noise = cfg.bc.action_noise * jax.random.normal(k_noise, label.shape)
      nxt = jax.vmap(env.step)(es, jnp.clip(label + noise, -1.0, 1.0))
      z = jnp.zeros((n,))
      demo = replay_lib.Transition(
        obs=es.obs, action=label, reward=z, discount=z, next_obs=es.obs, mask=1.0 - es.done
      )
      replay = replay_lib.insert(replay, demo)
      bc = bc.replace(normalizer=bc.normalizer.update(es.obs))
      bc, loss = jax.lax.scan(
        lambda b, k: update(b, k, replay), bc, jax.random.split(k_upd, cfg.bc.updates_per_step)
      )
      reward = jnp.mean(nxt.reward * demo.mask)
      return (bc, replay, nxt, key), (jnp.mean(loss), reward)

    (bc, replay, es, _), (loss, reward) = jax.lax.scan(
      step, (ts.bc, ts.replay, env_state, k_loop), None, length=cfg.env.horizon
    )
    metrics = {
      "bc_loss": jnp.mean(loss),
      "reward": jnp.mean(reward),
      "episode_return": jnp.sum(reward),
      "train_success": jnp.mean(es.metrics["success"]),
      "train_lift_m": jnp.mean(es.metrics["lift_m"]),
    }
    ts = TrainerState(
      bc=bc,
      replay=replay,
      key=key,
      env_steps=ts.env_steps + n * cfg.env.horizon,
      epoch=ts.epoch + 1,
    )
    return ts, metrics
