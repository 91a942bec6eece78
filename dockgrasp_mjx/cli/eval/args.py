"""The arguments that several `dockgrasp eval` subcommands share: the overrides of the
environment's config, as the env's own config dataclasses (`--waves.*`, `--hull.*`, `--solver.*`,
`--scene-params.*`, `--speed-scale`), and the evaluation's conditions (config.EvalConfig, flags
without a prefix), built into the EvalSpec that the evaluation runs.
"""

from __future__ import annotations

import dataclasses
from typing import Annotated

import tyro

from dockgrasp_mjx import config


@dataclasses.dataclass(frozen=True)
class Sea(config.WaveConfig):
  """Waves of the dock conditions (config.WaveConfig; the wave model and sea states are --wave-model and --sea-states)."""

  model: tyro.conf.Suppress[str] = config.WaveConfig.model
  sea_state: tyro.conf.Suppress[int] = config.WaveConfig.sea_state

  @classmethod
  def of(cls, waves: config.WaveConfig) -> Sea:
    return cls(**dataclasses.asdict(waves))

  def wave_config(self) -> config.WaveConfig:
    """The config.WaveConfig these fields make."""
    return config.WaveConfig(
      **{f.name: getattr(self, f.name) for f in dataclasses.fields(config.WaveConfig)}
    )


@dataclasses.dataclass(frozen=True)
class SeaOverrides:
  """The dock's waves, hull forcing and contact solver that an evaluation may change."""

  waves: Sea = Sea()
  hull: config.HullConfig = config.HullConfig()
  solver: config.SolverConfig = config.SolverConfig()

  def sim_config(self, base: config.SimConfig) -> config.SimConfig:
    """`base` with these waves, hull and solver."""
    return dataclasses.replace(
      base, waves=self.waves.wave_config(), hull=self.hull, solver=self.solver
    )


@dataclasses.dataclass(frozen=True)
class EnvOverrides(SeaOverrides):
  """Fields of config.EnvConfig that an evaluation may change: the sea's, the arm's speed and the scene parameters."""

  speed_scale: float = config.EnvConfig.speed_scale
  """joint velocity limits x this (1 = the real Oberon7)"""
  scene_params: config.SceneParamsConfig = config.SceneParamsConfig()

  @classmethod
  def of(cls, base: config.EnvConfig) -> EnvOverrides:
    """The overrides at the values of the training config `base`, except the buoyancy points:
    those of the evaluated wave model (config.BUOYANCY_SAMPLES) unless --hull.buoyancy-samples is
    given, since they are the physics of the sea evaluated, not of the policy (configs stored
    before the wave models had their own default hold the then-default 2), and the wave
    direction: fixed at the training config's mean direction unless --waves.random-direction is
    given (a run trained with a random direction per episode is evaluated in the stated
    condition, as the robustness table's wave-direction cells need)."""
    return cls(
      waves=dataclasses.replace(Sea.of(base.sim.waves), random_direction=False),
      hull=dataclasses.replace(base.sim.hull, buoyancy_samples=None),
      solver=base.sim.solver,
      speed_scale=base.speed_scale,
      scene_params=base.sim.scene_params,
    )

  def apply(self, base: config.EnvConfig) -> config.EnvConfig:
    """`base` with these overrides."""
    sim = dataclasses.replace(self.sim_config(base.sim), scene_params=self.scene_params)
    return dataclasses.replace(base, speed_scale=self.speed_scale, sim=sim)


SeaArg = Annotated[SeaOverrides, tyro.conf.arg(name="")]
EnvArg = Annotated[EnvOverrides, tyro.conf.arg(name="")]
EvalArg = Annotated[config.EvalConfig, tyro.conf.arg(name="")]


def eval_spec(env: config.EnvConfig, evaluation: config.EvalConfig, **changes):
  """The evaluate.EvalSpec of `evaluation`'s conditions (with `changes`) on `env`, not validated
  (EvalSpec.validate, once, where the command has all of it)."""
  from dockgrasp_mjx.evaluation import evaluate as ev

  return ev.EvalSpec.of(env, evaluation, **changes)
