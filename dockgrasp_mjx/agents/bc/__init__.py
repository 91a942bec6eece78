"""Behaviour cloning of an environment's scripted baseline (trainer.py): a policy in a few epochs,
in SAC's actor network, so that SAC can start from it (`--init-from`)."""

from dockgrasp_mjx.agents.bc import trainer
from dockgrasp_mjx.agents.registry import AgentSpec

SPEC = AgentSpec(
  name="bc",
  summary="behaviour cloning of the environment's scripted baseline (noise-injected demos)",
  trainer=trainer.Trainer,
  usable_devices=trainer.usable_devices,
)
