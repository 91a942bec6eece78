"""What every agent's training state shares (agents/registry.py: the state's interface that
run/loop.py drives), for a flax struct dataclass with the fields

  <learner>: the agent's learner (its `actor`, `normalizer` and `grad_steps` fields at least),
  replay, key, env_steps, epoch,

whose class names its learner field in LEARNER ("sac", "bc": also the checkpoint payload's key).
The agent adds `learned_from` (what `--init-from` keeps of a source run), which differs by agent.
"""

from __future__ import annotations


class TrainingState:
  """The checkpoint payload and policy parameters of an agent's training state."""

  LEARNER = ""  # the learner's field name; set by each agent's state class

  @property
  def learner(self):
    return getattr(self, self.LEARNER)

  def payload(self, with_replay: bool) -> dict:
    """What a checkpoint stores (run/checkpoints.py), the replay only `with_replay`."""
    out = {
      self.LEARNER: self.learner,
      "key": self.key,
      "env_steps": self.env_steps,
      "epoch": self.epoch,
    }
    if with_replay:
      out["replay"] = self.replay
    return out

  def restored(self, got: dict):
    """This state with what a checkpoint's payload holds (payload or networks_payload: the
    parts `got` lacks stay this state's)."""
    ts = self.replace(**{self.LEARNER: got[self.LEARNER]})
    if "epoch" in got:
      ts = ts.replace(key=got["key"], env_steps=got["env_steps"], epoch=got["epoch"])
    return ts.replace(replay=got["replay"]) if "replay" in got else ts

  def networks_payload(self) -> dict:
    """The part of the payload another run starts from (--init-from): the learner."""
    return {self.LEARNER: self.learner}

  def with_policy_params(self, params):
    """This state with `params` = (actor, normaliser) of an exported policy (another agent's)."""
    actor, normalizer = params
    return self.replace(**{self.LEARNER: self.learner.replace(actor=actor, normalizer=normalizer)})

  def grad_steps(self):
    """Gradient steps taken (one per member of a sweep)."""
    return self.learner.grad_steps

  def policy_params(self):
    """The deterministic policy's params: (actor params, observation normaliser)."""
    return (self.learner.actor, self.learner.normalizer)
