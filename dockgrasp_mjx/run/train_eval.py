"""The evaluation during training: an agent's deterministic policy (trainer.policy with
state.policy_params()) on `eval_envs` fresh training episodes, success at the last step.

  ev = TrainingEval(tr)
  rate = ev.success(ts, ev.key(epoch))     # a float; a sweep: one rate per member

Every epoch's evaluation key is a function of the config's seed and the epoch (resume-exact); a
sweep's members share it, so they are compared on the same episodes. It runs on this process's
devices (each process evaluates the same episodes); a sweep's on one of them per member group
(the members are spread over the devices).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, PartitionSpec as P

from dockgrasp_mjx.evaluation import rollouts


class TrainingEval:
  """The in-training evaluation of a trainer (agents/registry.py)."""

  def __init__(self, tr):
    self.tr = tr
    local = [d for d in tr.devices if d.process_index == jax.process_index()]
    self._rollout = rollouts.make_rollout(
      tr.env,
      tr.policy,
      tr.cfg.env.horizon,
      devices=local[:1] if tr.members is not None else local,
    )
    self._members = None

  def success(self, ts, key: jax.Array):
    """Deterministic-policy success rate on `eval_envs` fresh training episodes: a float, or
    for a sweep a numpy array of one rate per member (all on the same episodes)."""
    tr = self.tr
    keys = jax.random.split(key, tr.cfg.eval_envs)
    params = ts.policy_params()
    if jax.process_count() > 1:  # this process's copy: the rollout runs on its own devices
      params = jax.tree.map(lambda x: np.asarray(x.addressable_data(0)), params)
    if tr.members is None:
      succ, *_ = self._rollout(params, keys, None)
      return float(jnp.mean(succ[:, -1]))
    return np.asarray(self._members_fn()(params, keys))

  def _members_fn(self):
    if self._members is None:
      f = jax.vmap(self.rate, in_axes=(0, None))
      if len(self.tr.devices) > 1:
        mesh = Mesh(np.array(self.tr.devices), ("g",))
        f = jax.shard_map(f, mesh=mesh, in_specs=(P("g"), P()), out_specs=P("g"), check_vma=False)
      self._members = jax.jit(f)
    return self._members

  def compile_members(self, ts) -> None:
    """Compiles a sweep's evaluation ahead (what its first `success` would spend compiling)."""
    keys = jax.random.split(self.key(0), self.tr.cfg.eval_envs)
    self._members = self._members_fn().lower(ts.policy_params(), keys).compile()

  def rate(self, params, keys: jax.Array) -> jax.Array:
    """Success rate of the deterministic policy with `params` on keys (B, 2), on one device (a
    sweep spreads its members instead)."""
    succ, *_ = self._rollout(params, keys, None)
    return jnp.mean(succ[:, -1])

  def key(self, epoch: int) -> jax.Array:
    """Evaluation key of an epoch."""
    return jax.random.fold_in(jax.random.PRNGKey(self.tr.cfg.seed + 1_000_003), int(epoch))
