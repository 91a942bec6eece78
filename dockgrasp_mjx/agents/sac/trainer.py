"""The jitted SAC training loop: one epoch = one episode of every env, all inside `lax.scan`.

Epoch (jitted, state donated): reset all envs, then for each of `horizon` control steps:
act (stochastic policy, or uniform random during warm-up) -> batched env step -> insert into the
replay -> `updates_per_step` gradient steps. Episodes have a fixed horizon, so all environments
are in step and reset together at the epoch boundary; a terminal step masks that env's later
transitions (mask = 0) until the next epoch.

Wave-aware training (EnvConfig.sim.randomize): every reset draws a sea state and current per env;
with TrainConfig.curriculum_env_steps the epoch's resets get the difficulty of the env steps taken
before it (randomization.curriculum_difficulty), which caps what is drawn. The periodic
evaluation draws from the full range (difficulty 1). The epoch then also logs the difficulty, the
mean drawn sea state and current, and per sea state the share of episodes and their success.

Parallelism: environments and replay are split into `num_groups` groups (leading axis G), each
sampling its share of every minibatch from its own buffer; the loss is the mean over the whole
(G x b) batch. With D > 1 devices (of every process, see distributed.py; on the CPU, the host's
cores as XLA devices, xla_flags.set_cpu_flags) the epoch is a `shard_map` over them: each device
steps the envs of its G / D groups, inserts into and samples from their buffers, and computes the
gradient of its share of the batch; the shares are summed (psum) into the gradient of the whole
batch, so the networks stay replicated. The random draws (resets, exploration noise, replay
indices) are made for all G groups on every device and sliced, and the observation normaliser
is updated from the gathered batch: a run is defined by G and the seed, not by how many devices
hold it, and one- and D-device runs agree up to floating-point rounding in the summed gradients
(tests/test_devices.py: 9e-8 in the actor after two smoke epochs). On a 2-core CPU the `cpu`
preset's epoch takes 35 s on two devices, 64 s on one (docs/training.md); a `jax.jit` of the
batch with a `NamedSharding` over the same two devices was 20x slower than one device.

A sweep's members (leading axis M, `init_members`) are one vmapped epoch; with D devices that
divide M, a shard_map over the members puts M / D members on each device (no collectives).
"""

from __future__ import annotations

import functools
import types

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct
from jax.sharding import Mesh, NamedSharding, PartitionSpec as P

from dockgrasp_mjx import config
from dockgrasp_mjx.agents import training_state
from dockgrasp_mjx.agents.sac import losses, replay as replay_lib
from dockgrasp_mjx.envs import registry
from dockgrasp_mjx.physics import randomization


@struct.dataclass
class TrainerState(training_state.TrainingState):
  """The full training state (what a checkpoint holds; its interface: training_state.py).

  Attributes:
    sac: networks, optimisers, temperature, hyperparameters, normaliser, gradient-step counter.
    replay: per-group replay buffers, leading axis G.
    key: PRNG key of the run.
    env_steps: environment steps taken (all envs).
    epoch: epochs completed.
  """

  LEARNER = "sac"

  sac: losses.SACState
  replay: replay_lib.Replay
  key: jax.Array
  env_steps: jax.Array
  epoch: jax.Array

  def learned_from(self, got: TrainerState) -> TrainerState:
    """This fresh state with the SAC state (networks, temperature, normaliser, optimiser moments)
    of `got`, a restored source run, keeping this state's hyperparameters and learning rates (a
    sweep member started from another run); env steps, epochs, key and replay stay this one's."""

    def keep_lr(opt, fresh):
      return opt._replace(
        hyperparams={**opt.hyperparams, "learning_rate": fresh.hyperparams["learning_rate"]}
      )

    f, g = self.sac, got.sac
    sac = g.replace(
      hyper=f.hyper,
      actor_opt=keep_lr(g.actor_opt, f.actor_opt),
      critic_opt=keep_lr(g.critic_opt, f.critic_opt),
      alpha_opt=keep_lr(g.alpha_opt, f.alpha_opt),
    )
    return self.replace(sac=sac)


class Trainer:
  """Builds the jitted epoch and evaluation of a TrainConfig."""

  def __init__(self, cfg: config.TrainConfig, devices=None, members: int | None = None):
    """devices: those that hold the run (default: `usable_devices`). members: None for one
    run; M >= 1 for a sweep, whose state has a leading axis of M members (`init_members`),
    spread over the devices (their number must divide M) with num_groups=1."""
    # All devices of all processes (== local devices unless jax.distributed is initialised).
    devices = list(devices) if devices is not None else usable_devices(cfg, members)
    self.cfg = cfg
    self.devices = devices
    self.members = members
    if members is not None:
      if (cfg.num_groups or 1) != 1 or members % len(devices):
        raise ValueError(
          f"a sweep spreads its {members} members over devices whose number divides it, with "
          f"num_groups=1; got {len(devices)} devices and num_groups={cfg.num_groups}"
        )
      self.G = 1
    else:  # cfg is validated for these devices where the run starts (run/loop.py)
      self.G = cfg.num_groups or len(devices)
    self.n_per = cfg.num_envs // self.G
    self.b_per = cfg.sac.batch_size // self.G
    self.cap_per = cfg.replay_size // self.G
    self.env = registry.make(cfg.env)
    self.obs_size = self.env.observation_size
    self.act_size = self.env.action_size
    self.nets = losses.make_nets(cfg.sac, self.act_size)
    self.mesh = Mesh(np.array(devices), ("g",))
    free = _device_free_bytes(devices[0])
    held = members if members is not None else 1
    self.replay_bytes = replay_lib.check_fits(
      cfg.replay_size * held // len(devices), self.obs_size, self.act_size, free
    )
    self.epoch = jax.jit(self._build_epoch(), donate_argnums=0)
    # The deterministic policy `policy(params, env, state) -> action` of state.policy_params().
    self.policy = losses.actor_policy(self.nets)
    # What an exported policy file records of the networks (checkpoints.export_policy).
    self.export_meta = {
      "actor_hidden": list(cfg.sac.actor_hidden),
      "normalize_obs": cfg.sac.normalize_obs,
    }

  def _build_epoch(self):
    D = len(self.devices)
    if self.members is not None:
      one = jax.vmap(functools.partial(self._epoch, axis=None))
      if D == 1:
        return one
      return jax.shard_map(one, mesh=self.mesh, in_specs=P("g"), out_specs=P("g"), check_vma=False)
    if D == 1:
      return functools.partial(self._epoch, axis=None)

    def sharded(ts):
      specs = self._specs(ts)
      return jax.shard_map(
        functools.partial(self._epoch, axis="g"),
        mesh=self.mesh,
        in_specs=(specs,),
        out_specs=(specs, P()),
        check_vma=False,
      )(ts)

    return sharded

  # ---------------------------------------------------------------------------------------------
  def init(self, key: jax.Array, learning_rate=None) -> TrainerState:
    """A fresh training state placed on the devices (replay sharded over groups)."""
    ts = self.init_state(key, learning_rate)
    # Every leaf its own buffer: the epoch donates the whole state.
    return self.place(jax.tree.map(lambda x: jnp.array(x, copy=True), ts))

  def init_members(self, members: list[tuple[float, float, float, int]]) -> TrainerState:
    """The stacked initial state of a sweep's members, each (learning rate, gamma, tau, seed)
    (config.SweepConfig.members), on the first device."""
    if self.members != len(members):
      raise ValueError(f"this Trainer was built for {self.members} members, got {len(members)}")
    lr = jnp.array([m[0] for m in members], jnp.float32)
    keys = jnp.stack([jax.random.PRNGKey(m[3]) for m in members])
    ts = jax.jit(jax.vmap(self.init_state))(keys, lr)
    hyper = ts.sac.hyper.replace(
      gamma=jnp.array([m[1] for m in members], jnp.float32),
      tau=jnp.array([m[2] for m in members], jnp.float32),
    )
    return self.place(ts.replace(sac=ts.sac.replace(hyper=hyper)))

  def init_state(self, key: jax.Array, learning_rate=None) -> TrainerState:
    """Pure (vmappable) initial state; learning_rate may be a traced scalar."""
    k_sac, k_run = jax.random.split(key)
    s = losses.init(self.nets, self.cfg.sac, k_sac, self.obs_size, self.act_size, learning_rate)
    one = replay_lib.init(self.cap_per, self.obs_size, self.act_size)
    rep = jax.tree.map(lambda x: jnp.broadcast_to(x, (self.G,) + x.shape), one)
    return TrainerState(
      sac=s,
      replay=rep,
      key=k_run,
      env_steps=jnp.zeros((), jnp.int32),
      epoch=jnp.zeros((), jnp.int32),
    )

  def _specs(self, ts: TrainerState):
    """PartitionSpecs: a sweep's leaves split on their member axis; otherwise the replay's on
    their group axis and everything else replicated."""
    if self.members is not None:
      return jax.tree.map(lambda _: P("g"), ts)
    return TrainerState(
      sac=jax.tree.map(lambda _: P(), ts.sac),
      replay=jax.tree.map(lambda _: P("g"), ts.replay),
      key=P(),
      env_steps=P(),
      epoch=P(),
    )

  def shardings(self, ts: TrainerState):
    return jax.tree.map(lambda spec: NamedSharding(self.mesh, spec), self._specs(ts))

  def place(self, ts: TrainerState) -> TrainerState:
    return jax.device_put(ts, self.shardings(ts))

  # ---------------------------------------------------------------------------------------------
  def _epoch(self, ts: TrainerState, axis: str | None):
    """One epoch of the groups in `ts` (all G, or under shard_map over `axis` a device's share,
    whose draws are sliced from those of all G groups)."""
    cfg, env, G, n = self.cfg, self.env, self.G, self.n_per
    g_here = jax.tree.leaves(ts.replay)[0].shape[0]
    if axis is None:
      local, gather, mean = (lambda x: x), (lambda x: x), (lambda x: x)
    else:
      first = jax.lax.axis_index(axis) * g_here

      def local(x):  # this device's groups of an array with a leading axis of all G groups
        return jax.lax.dynamic_slice_in_dim(x, first, g_here)

      gather = functools.partial(jax.lax.all_gather, axis_name=axis, tiled=True)
      mean = functools.partial(jax.lax.pmean, axis_name=axis)
    key, k_reset, k_loop = jax.random.split(ts.key, 3)
    difficulty, reset = None, env.reset
    if cfg.curriculum_env_steps:
      difficulty = randomization.curriculum_difficulty(
        ts.env_steps, cfg.curriculum_env_steps, cfg.curriculum_start
      )
      reset = lambda k: env.reset(k, difficulty)  # noqa: E731
    env_state = jax.vmap(jax.vmap(reset))(local(jax.random.split(k_reset, G * n).reshape(G, n, -1)))
    warmup = cfg.warmup_steps * cfg.num_envs
    n_upd = cfg.updates_per_step
    update = losses.make_update(self.nets, axis)

    def do_updates(s, replay, k):
      def one(s, k):
        ks = jax.random.split(k, G + 1)
        b = jax.vmap(replay_lib.sample, in_axes=(0, 0, None))(replay, local(ks[:G]), self.b_per)
        b = jax.tree.map(lambda x: x.reshape((g_here * self.b_per,) + x.shape[2:]), b)
        return update(s, b, ks[G])

      s, m = jax.lax.scan(one, s, jax.random.split(k, n_upd))
      return s, jax.tree.map(jnp.nanmean, m)  # NaN: the actor's metrics of steps it skipped

    zero_metrics = (
      jax.eval_shape(
        lambda s, r, k: do_updates(s, r, k)[1], ts.sac, ts.replay, jax.random.PRNGKey(0)
      )
      if n_upd
      else {}
    )

    # n-step returns: the last n - 1 transitions ride in the carry (`window`, masked at the start
    # of the epoch); each step stores the n-step transition of the oldest, and the epoch's end
    # stores its last n - 1 starts with the steps left.
    n_step = cfg.sac.n_step
    window = None
    if n_step > 1:
      zeros = lambda *tail: jnp.zeros((n_step - 1, g_here, n) + tail)  # noqa: E731
      o, act = self.obs_size, self.act_size
      window = replay_lib.Transition(zeros(o), zeros(act), zeros(), zeros(), zeros(o), zeros())

    def step(carry, _):
      s, replay, es, key, steps, window = carry
      key, k_act, k_rand, k_upd = jax.random.split(key, 4)
      obs = es.obs
      shape = (G, n, self.act_size)
      eps = local(jax.random.normal(k_act, shape))
      a_pol, _ = losses.policy_sample(self.nets, s, obs, eps=eps)
      a_rand = local(jax.random.uniform(k_rand, shape, minval=-1.0, maxval=1.0))
      a = jnp.where(steps < warmup, a_rand, a_pol)
      nxt = jax.vmap(jax.vmap(env.step))(es, a)
      terminal = nxt.done * (1.0 - nxt.info["truncation"])
      trans = replay_lib.Transition(
        obs=obs,
        action=a,
        reward=nxt.reward,
        discount=1.0 - terminal,
        next_obs=nxt.obs,
        mask=1.0 - es.done,
      )
      if window is None:
        replay = jax.vmap(replay_lib.insert)(replay, trans)
      else:
        full = jax.tree.map(lambda w, x: jnp.concatenate([w, x[None]]), window, trans)
        replay = jax.vmap(replay_lib.insert)(replay, replay_lib.n_step(full, s.hyper.gamma))
        window = jax.tree.map(lambda x: x[1:], full)
      s = s.replace(normalizer=s.normalizer.update(gather(obs)))
      steps = steps + cfg.num_envs
      if n_upd:
        learning = steps > warmup
        s, m = jax.lax.cond(
          learning,
          lambda s: do_updates(s, replay, k_upd),
          lambda s: (s, jax.tree.map(lambda z: jnp.zeros(z.shape, z.dtype), zero_metrics)),
          s,
        )
      else:
        m, learning = {}, steps > warmup
      reward = mean(jnp.mean(nxt.reward * trans.mask))
      m = dict(m, reward=reward, learning=learning.astype(jnp.float32))
      return (s, replay, nxt, key, steps, window), m

    (s, replay, es, _, steps, window), m = jax.lax.scan(
      step,
      (ts.sac, ts.replay, env_state, k_loop, ts.env_steps, window),
      None,
      length=cfg.env.horizon,
    )
    for j in range(n_step - 1):  # the last starts, with fewer steps
      part = jax.tree.map(lambda x: x[j:], window)  # noqa: B023 (used at once)
      replay = jax.vmap(replay_lib.insert)(replay, replay_lib.n_step(part, s.hyper.gamma))
    w = m.pop("learning")
    reward = m.pop("reward")
    metrics = {k: _weighted_nanmean(v, w) for k, v in m.items()}
    metrics["reward"] = jnp.mean(reward)
    metrics["episode_return"] = jnp.sum(reward)
    end = types.SimpleNamespace(**gather({"metrics": es.metrics, "info": es.info}))
    metrics["train_success"] = jnp.mean(end.metrics["success"])
    metrics["train_lift_m"] = jnp.mean(end.metrics["lift_m"])
    r = cfg.env.sim.randomize
    if r.active or r.scene_active:
      metrics.update(randomization_metrics(r, end, difficulty))
    ts = TrainerState(sac=s, replay=replay, key=key, env_steps=steps, epoch=ts.epoch + 1)
    return ts, metrics


def _weighted_nanmean(v: jax.Array, w: jax.Array) -> jax.Array:
  """Mean of v with weights w, NaN entries left out (all out: 0)."""
  w = w * ~jnp.isnan(v)
  return jnp.sum(jnp.where(jnp.isnan(v), 0.0, v) * w) / jnp.maximum(jnp.sum(w), 1.0)


def randomization_metrics(rcfg: config.RandomizationConfig, es, difficulty) -> dict:
  """Epoch metrics of randomised training from the final env states `es` (any batch shape): the
  difficulty; with sea-state / current randomisation the mean drawn sea state and current and
  per sea state the share of episodes and their success; with scene ranges the mean of each
  drawn scene parameter (train_scene_mean/<field>)."""
  out = {"difficulty": jnp.float32(1.0) if difficulty is None else difficulty}
  for name in rcfg.scene_ranges:
    out[f"train_scene_mean/{name}"] = jnp.mean(es.info[name])
  if not rcfg.active:
    return out
  ss = es.info["sea_state"]
  succ = es.metrics["success"]
  out.update(
    train_sea_state_mean=jnp.mean(ss.astype(jnp.float32)),
    train_current_mean_m_s=jnp.mean(es.info["current_speed"]),
  )
  for c in rcfg.sea_states:
    hit = (ss == c).astype(jnp.float32)
    out[f"train_share/sea_state_{c}"] = jnp.mean(hit)
    out[f"train_success/sea_state_{c}"] = jnp.sum(succ * hit) / jnp.maximum(jnp.sum(hit), 1.0)
  return out


def _device_free_bytes(device) -> int | None:
  try:
    stats = device.memory_stats()
  except Exception:  # CPU devices have no memory stats
    return None
  if not stats or "bytes_limit" not in stats:
    return None
  return int(stats["bytes_limit"] - stats.get("bytes_in_use", 0))


def usable_devices(cfg: config.TrainConfig, members: int | None = None) -> list:
  """The devices a run uses by default: all of them (of every process) where the run splits
  evenly over them, else the most that do (at least one): their number divides num_groups if
  set, else num_envs, batch_size and replay_size; for a sweep (on this process's devices), its
  member count. A run over several processes uses all their devices."""
  devices = jax.devices() if members is None else jax.local_devices()
  if jax.process_count() > 1 and members is None:
    return devices
  if members is not None:
    sizes = (members,)
  elif cfg.num_groups is not None:
    sizes = (cfg.num_groups,)
  else:
    sizes = (cfg.num_envs, cfg.sac.batch_size, cfg.replay_size)
  d = len(devices)
  while d > 1 and any(x % d for x in sizes):
    d -= 1
  return devices[:d]
