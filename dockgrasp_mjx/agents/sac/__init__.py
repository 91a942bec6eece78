"""Soft Actor-Critic: networks.py (actor, twin critic, observation normaliser), replay.py, losses.py
(losses and the update) and trainer.py (the jitted epoch: envs stepped, transitions stored,
gradient steps taken, all in one program)."""

from dockgrasp_mjx.agents.registry import AgentSpec
from dockgrasp_mjx.agents.sac import trainer

SPEC = AgentSpec(
  name="sac",
  summary="Soft Actor-Critic with a replay buffer, the paper's agent",
  trainer=trainer.Trainer,
  usable_devices=trainer.usable_devices,
)
