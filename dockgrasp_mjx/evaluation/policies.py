"""Evaluation policies: `policy(params, env, state) -> action (5,)` for one environment.

An environment's scripted baseline (`registry.get(name).baseline("scripted")`, params None); a trained actor
is `actor_policy(nets)` (the exported policy's network, agents/sac/losses.py) with params (actor
params, observation normaliser). Params are a jit argument, so one compiled rollout serves every
actor of one network shape.
"""

from __future__ import annotations

from collections.abc import Callable

import jax

from dockgrasp_mjx.agents.sac.losses import actor_policy

Policy = Callable[[object, object, object], jax.Array]
__all__ = ["Policy", "actor_policy"]
