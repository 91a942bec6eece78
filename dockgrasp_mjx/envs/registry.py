"""The environments by name: the one door through which training, evaluation, checkpoints and the
CLI reach an environment.

  spec = registry.get("grasp")      # or registry.of(cfg): the spec of cfg.name
  env = spec.make(cfg)              # a brax Env (reset / step / observation_size / action_size)
  registry.names()                  # every registered name (`dockgrasp envs` lists them)

A built-in environment is one line of the table below (its name and the module that defines
`SPEC`, imported on first use); another package adds its own with `register(spec)`, or through
the entry-point group "dockgrasp_mjx.envs" (an entry whose object is an EnvSpec or a module with
`SPEC`), so that `--env NAME` finds it once that package is installed (plugins.py).

Every environment's config is a config.EnvConfig (its `name` picks the spec) and its states'
metrics carry, per step, what the evaluation records (evaluation/rollouts.py): "success" (the
task's success holds now), "grasped" (the object is held), "lift_m" (its height above its rest)
and "distance" (gripper to object, m).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from typing import Any

from dockgrasp_mjx import config, plugins

DEFAULT = "grasp"


@dataclasses.dataclass(frozen=True)
class EnvSpec:
  """What the package needs to know of an environment.

  Attributes:
    name: the registry key (EnvConfig.name, `--env NAME`).
    summary: one line for `dockgrasp envs` and --help.
    make: EnvConfig -> the environment (brax Env API).
    scenes: the scene of each kind of condition: "static" (calm-water training scene) and
      "dock" (the deployment scene at sea), as physics/scene.py SCENES names (an environment
      with scenes of its own registers them there where its module is imported).
    action_size: length of an action.
    observation_size: EnvConfig -> length of an observation.
    check: the model-dependent checks of a config (ValueError with one line naming the fix);
      run once, by `validate`, before an environment is built for training or evaluation.
    reset_keys: rng -> (object key, sea key) the env's reset splits its key into (the evaluation
      draws each episode's waves from the sea key outside the rollout).
    baselines: name -> a function returning a policy `policy(params, env, state) -> action`
      that needs no training (e.g. "scripted"); evaluated beside trained agents.
    observation_index: (source cfg, target cfg) -> where each entry of source's observation sits
      in target's (starting a run with more observation fields from one with fewer); None: the
      observation has no variants.
    timed: policy -> that policy started when a privileged oracle would start (None: no oracle).
    legend: what "success at the end" means, for the tables' legend (a format string;
      {lift:g}: the success lift, cm).
    paper: its evaluation rows are the paper's task (the paper's rates go beside them).
    horizon: the least episode length the task needs, control steps (its scripted baseline's
      measured time with a margin); `config_for` raises a config's horizon to it (0: none).
  """

  name: str
  summary: str
  make: Callable[[config.EnvConfig], Any]
  scenes: Mapping[str, str]
  action_size: int
  observation_size: Callable[[config.EnvConfig], int]
  check: Callable[[config.EnvConfig], None]
  reset_keys: Callable[[Any], tuple[Any, Any]]
  baselines: Mapping[str, Callable[[], Callable]] = dataclasses.field(default_factory=dict)
  observation_index: Callable[[config.EnvConfig, config.EnvConfig], Any] | None = None
  timed: Callable[[Callable], Callable] | None = None
  legend: str = "success at the last step"
  paper: bool = False
  horizon: int = 0

  def validate(self, cfg: config.EnvConfig) -> None:
    """The checks of `cfg` against this environment, once, before one is built: its scene is
    one of this environment's, randomised seas only where that scene floats (scene.check), and
    the environment's own `check`. ValueError with one line naming the fix."""
    from dockgrasp_mjx.physics import scene

    if cfg.sim.scene not in self.scenes.values():
      have = ", ".join(dict.fromkeys(self.scenes.values()))
      raise ValueError(
        f"environment {self.name!r} has no scene {cfg.sim.scene!r}; set sim.scene to one of: {have}"
      )
    scene.check(cfg.sim)
    self.check(cfg)

  def baseline(self, name: str) -> Callable:
    """The policy of baseline `name`; ValueError naming this env's baselines."""
    if name not in self.baselines:
      have = ", ".join(self.baselines) or "none"
      raise ValueError(f"environment {self.name!r} has no {name!r} baseline (it has: {have})")
    return self.baselines[name]()


_ENVS = plugins.Registry(
  "environment",
  {
    "grasp": "dockgrasp_mjx.envs.grasp",
    "stow": "dockgrasp_mjx.envs.stow",
  },
  "dockgrasp_mjx.envs",
  "dockgrasp envs",
)
register, unregister, names, get = _ENVS.register, _ENVS.unregister, _ENVS.names, _ENVS.get


def config_for(name: str, cfg: config.EnvConfig = config.EnvConfig()) -> config.EnvConfig:
  """`cfg` as environment `name`'s, as a preset or `eval scripted --env NAME` builds it: its
  name set, a scene of the default environment's (the presets' "static" / "dock") replaced by
  this environment's scene of the same kind, and its horizon raised to the environment's least
  (EnvSpec.horizon)."""
  spec = get(name)
  kind = {v: k for k, v in get(DEFAULT).scenes.items()}.get(cfg.sim.scene)
  if kind in spec.scenes:
    cfg = dataclasses.replace(cfg, sim=dataclasses.replace(cfg.sim, scene=spec.scenes[kind]))
  return dataclasses.replace(cfg, name=name, horizon=max(cfg.horizon, spec.horizon))


def of(cfg: config.EnvConfig) -> EnvSpec:
  """The spec of the environment `cfg` configures (cfg.name)."""
  return get(cfg.name)


def make(cfg: config.EnvConfig):
  """The environment `cfg` configures: of(cfg).make(cfg)."""
  return of(cfg).make(cfg)
