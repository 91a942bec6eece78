"""The agents by name: the one door through which the host loop, sweeps, checkpoints and the CLI
reach a learning algorithm.

  spec = registry.get("sac")        # or registry.of(cfg): the spec of cfg.agent
  tr = spec.trainer(cfg, devices=devices, members=None)

A trainer (agents/sac/trainer.py is the reference) is what run/loop.py drives, one compiled
epoch at a time:
  tr.init(key) / tr.init_members(members) / tr.place(state)   the training state, on its devices
  tr.epoch(state) -> (state, metrics)                          jitted, the state donated
  tr.env, tr.devices, tr.members, tr.cfg                       what it trains on and where
  tr.policy                                                    `policy(params, env, state) ->
                                                               action`, the deterministic policy
  tr.export_meta                                               the policy file's network fields
and its state:
  state.policy_params()       the policy's params (an exported policy file holds them)
  state.grad_steps()          gradient steps taken
  state.payload(with_replay)  what a checkpoint stores; state.restored(payload) reads it back
  state.env_steps, state.epoch, state.key
A built-in agent is one line of the table below; plug-ins register as environments do
(plugins.py; entry-point group "dockgrasp_mjx.agents").
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

from dockgrasp_mjx import config, plugins

DEFAULT = "sac"


@dataclasses.dataclass(frozen=True)
class AgentSpec:
  """What the host loop needs to know of an agent.

  Attributes:
    name: the registry key (TrainConfig.agent, `--agent NAME`).
    summary: one line for --help.
    trainer: (TrainConfig, devices=None, members=None) -> the agent's trainer (see above).
    usable_devices: (TrainConfig, members or None) -> the devices a run uses by default.
  """

  name: str
  summary: str
  trainer: Callable[..., Any]
  usable_devices: Callable[[config.TrainConfig, int | None], list]


_AGENTS = plugins.Registry(
  "agent",
  {
    "sac": "dockgrasp_mjx.agents.sac",
    "bc": "dockgrasp_mjx.agents.bc",
  },
  "dockgrasp_mjx.agents",
  "dockgrasp train --help",
)
register, unregister, names, get = _AGENTS.register, _AGENTS.unregister, _AGENTS.names, _AGENTS.get


def of(cfg: config.TrainConfig) -> AgentSpec:
  """The spec of the agent `cfg` trains (cfg.agent)."""
  return get(cfg.agent)
