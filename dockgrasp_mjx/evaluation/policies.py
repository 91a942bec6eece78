"""Evaluation policies: `policy(params, env, state) -> action (5,)` for one environment.

An environment's scripted baseline (`registry.get(name).baseline("scripted")`, params None); a trained actor
is `actor_policy(nets)` with params (actor params, observation normaliser). Params are a jit
argument, so one compiled rollout serves every actor of one network shape.
"""

from __future__ import annotations

from collections.abc import Callable

import jax

from dockgrasp_mjx.sac import losses

Policy = Callable[[object, object, object], jax.Array]


def actor_policy(nets: losses.Nets) -> Policy:
  """Deterministic actor (the mode of its action distribution) as an evaluation policy; params =
  (actor params, normalizer)."""

  def policy(params, env, state):
    del env
    actor, normalizer = params
    return losses.policy_mode(nets, actor, normalizer, state.obs)

  return policy
