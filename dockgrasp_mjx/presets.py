"""Training presets: a scale (smoke / cpu / fast / paper) composed with conditions (static,
waves_*: the seas, currents and randomisation ranges trained in).

One registry of each lists them (with the help text the CLI prints): `train_preset(scale,
conditions)` builds the TrainConfig. The names removed in 0.10 (the one-word aliases and the scales of before 0.7.0)
are listed at the end, with the current flags that give their configs: the CLI refuses each with
that spelling (cli/removed.py), and `legacy_train_preset` rebuilds the config a stored run recorded
under one of them.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

from dockgrasp_mjx.config import (
  EnvConfig,
  HullConfig,
  RandomizationConfig,
  SACConfig,
  SimConfig,
  TrainConfig,
  WaveConfig,
)


@dataclasses.dataclass(frozen=True)
class Scale:
  """How big a run is: parallel envs, networks, batch, budget.

  Attributes:
    help: one line for --help.
    build: the TrainConfig of this scale in the static conditions.
    curriculum_env_steps: the env steps over which curriculum conditions (waves_spectral) open
      their sea states and currents at this scale (~20 epochs).
  """

  help: str
  build: Callable[[], TrainConfig]
  curriculum_env_steps: int


def _paper() -> TrainConfig:
  return TrainConfig()


def _fast() -> TrainConfig:
  # One GPU: 256 envs with 32 updates per step, batch 1024. On an H200 all three seeds of a
  # sweep reached 0.95 on a 256-episode evaluation at 128k env steps, 95 s for the sweep with
  # compile (docs/training.md, "Fewer envs, more updates"); 2048 envs with 16 updates per step
  # (this scale before 0.7.0, LEGACY_SCALES) needed 5.73M env steps and ~5.4 min on an H100.
  return TrainConfig(
    sac=SACConfig(learning_rate=3e-4, batch_size=1024),
    num_envs=256,
    updates_per_step=32,
    replay_size=1_000_000,
    eval_envs=256,
    target_success=0.95,
  )


def _cpu() -> TrainConfig:
  # 2-core CPU: 256 envs with 32 updates per step (3 x 128 networks, batch 256): every env step
  # brings 256 transitions for 32 gradient steps. The H200 study (docs/training.md) reached 0.95
  # with this recipe in 128k-154k env steps per seed; on 2 cores an epoch takes ~80 s. The run
  # stops once a 64-episode evaluation (every other epoch) reaches 0.98, or after the epoch that
  # passes 780 s (so that it ends within 15 min, compile included).
  return TrainConfig(
    sac=SACConfig(
      learning_rate=3e-4,
      batch_size=256,
      actor_hidden=(128, 128, 128),
      critic_hidden=(128, 128, 128),
    ),
    num_envs=256,
    replay_size=300_000,
    updates_per_step=32,
    eval_envs=64,
    eval_every=2,
    target_success=0.98,
    max_env_steps=1_000_000,
    max_wall_s=780.0,
    checkpoint_every=2,
    final_eval_episodes=64,
  )


def _smoke() -> TrainConfig:
  return TrainConfig(
    env=EnvConfig(horizon=10),
    sac=SACConfig(actor_hidden=(32, 32), critic_hidden=(32, 32), batch_size=32),
    num_envs=8,
    replay_size=2_000,
    updates_per_step=2,
    warmup_steps=2,
    eval_envs=8,
    max_env_steps=240,
    checkpoint_every=1,
    final_eval_episodes=8,
    final_eval_seconds=1.0,
  )


SCALES: dict[str, Scale] = {
  "paper": Scale(
    "the paper's SAC: 4096 envs, 3 x 256 networks, lr 1e-4, batch 256", _paper, 8_192_000
  ),
  "fast": Scale(
    "one GPU: 256 envs, batch 1024, 32 updates per step, lr 3e-4; stops at 0.95 on a 256-episode "
    "evaluation",
    _fast,
    512_000,
  ),
  "cpu": Scale(
    "a 2-core CPU: 256 envs, 32 updates per step, 3 x 128 networks; stops at 0.98 on a "
    "64-episode evaluation or after the epoch past 13 min",
    _cpu,
    512_000,
  ),
  "smoke": Scale("end to end in about a minute: 8 envs, 10-step episodes, 3 epochs", _smoke, 160),
}


def wave_training_env(
  model: str = "spectral",
  sea_states: tuple[int, ...] = (0, 1, 2, 3, 4),
  current_max_m_s: float = 0.5,
  horizon: int = 100,
  mbzirc_fraction: float = 0.0,
) -> EnvConfig:
  """The dock scene with a sea state drawn per episode (uniform over `sea_states` of `model`;
  `mbzirc_fraction` of the episodes mbzirc 0-2 instead) and a current of uniform speed in
  [0, current_max_m_s] m/s, uniform base direction, drifting +-0.5 rad over 120 s."""
  return EnvConfig(
    horizon=horizon,
    sim=SimConfig(
      scene="dock",
      waves=WaveConfig(model=model),
      hull=HullConfig(current_direction_drift_rad=0.5),
      randomize=RandomizationConfig(
        sea_states=sea_states, current_max_m_s=current_max_m_s, mbzirc_fraction=mbzirc_fraction
      ),
    ),
  )


def mbzirc_training_env(horizon: int) -> EnvConfig:
  """wave_training_env in the paper's test seas: mbzirc sea states 0-2 (and the current)."""
  return wave_training_env("mbzirc", (0, 1, 2), horizon=horizon)


# The deployment's scene ranges: dock top +-0.15 m, cube edge 6-12 cm, mass 0.3-2 kg,
# cube-gripper friction 0.6-1.2, each uniform per episode.
DEPLOYMENT_SCENE_RANGES = dict(
  support_offset_range_m=(-0.15, 0.15),
  cube_edge_range_m=(0.06, 0.12),
  cube_mass_range_kg=(0.3, 2.0),
  cube_friction_range=(0.6, 1.2),
)


def scene_randomized_env(env: EnvConfig) -> EnvConfig:
  """`env` with the deployment's scene ranges drawn per episode (DEPLOYMENT_SCENE_RANGES) and, in
  the dock scene, a uniform mean wave direction per episode (the current's base direction is
  uniform already wherever its speed is randomised)."""
  sim = env.sim
  r = dataclasses.replace(sim.randomize, **DEPLOYMENT_SCENE_RANGES)
  waves = sim.waves
  if sim.scene == "dock":
    waves = dataclasses.replace(waves, random_direction=True)
  return dataclasses.replace(env, sim=dataclasses.replace(sim, randomize=r, waves=waves))


@dataclasses.dataclass(frozen=True)
class Conditions:
  """What a policy is trained in: the scene, its seas and currents, the randomisation ranges, the
  episode length.

  Attributes:
    help: one line for --help.
    env: the EnvConfig, given the scale's training horizon (control steps).
    curriculum: whether the scale's curriculum_env_steps apply.
  """

  help: str
  env: Callable[[int], EnvConfig] | None
  curriculum: bool = False


CONDITIONS: dict[str, Conditions] = {
  "static": Conditions("the paper's training scene: arm base fixed, cube on a plane", None),
  "waves_spectral": Conditions(
    "dock, spectral sea states 0-4 and a 0-0.5 m/s drifting current per episode, opened by a "
    "curriculum from calm",
    lambda h: wave_training_env(horizon=h),
    curriculum=True,
  ),
  "waves_mbzirc": Conditions(
    "dock, the paper's test seas (mbzirc 0-2) and a 0-0.5 m/s drifting current per episode",
    mbzirc_training_env,
  ),
  "waves_mbzirc_30s": Conditions(
    "waves_mbzirc with 30 s episodes (the evaluation's length); meant for --init-from",
    lambda h: mbzirc_training_env(300),
  ),
  "waves_spectral_30s": Conditions(
    "spectral sea states 0-4 and the current, 30 s episodes, no curriculum; meant for --init-from",
    lambda h: wave_training_env("spectral", (0, 1, 2, 3, 4), horizon=300),
  ),
  "waves_mixed_30s": Conditions(
    "waves_spectral_30s with half the episodes the paper's mbzirc seas 0-2 instead",
    lambda h: wave_training_env("spectral", (0, 1, 2, 3, 4), horizon=300, mbzirc_fraction=0.5),
  ),
  "waves_imu_30s": Conditions(
    "the rough-sea recipe: waves_mixed_30s with the hull's velocity and up axis in each "
    "observation frame (a vessel's IMU; --init-from a paper-observation run widens it), the "
    "sea states opened by a curriculum from calm",
    lambda h: dataclasses.replace(
      wave_training_env("spectral", (0, 1, 2, 3, 4), horizon=300, mbzirc_fraction=0.5),
      obs_hull_velocity=True,
      obs_hull_attitude=True,
    ),
    curriculum=True,
  ),
  "static_randomized": Conditions(
    "static with the deployment's scene drawn per episode: support height -0.15..+0.15 m, cube "
    "edge 0.06-0.12 m, mass 0.3-2 kg, cube-gripper friction 0.6-1.2",
    lambda h: scene_randomized_env(EnvConfig(horizon=h)),
  ),
  "waves_mbzirc_randomized": Conditions(
    "waves_mbzirc with static_randomized's scene ranges and a uniform wave direction per episode "
    "(the current's direction is uniform already)",
    lambda h: scene_randomized_env(mbzirc_training_env(h)),
  ),
  "waves_mbzirc_randomized_30s": Conditions(
    "waves_mbzirc_randomized with 30 s episodes (the robustness table's length: long enough "
    "for a held cube to slide down the pads); meant for --init-from",
    lambda h: scene_randomized_env(mbzirc_training_env(300)),
  ),
}


def resolve(preset: str, conditions: str | None = None) -> tuple[str, str]:
  """(scale, conditions) of a --preset (a scale) and an optional --conditions (default static)."""
  if preset not in SCALES:
    raise ValueError(f"unknown preset {preset!r}; scales: {', '.join(SCALES)}")
  conditions = "static" if conditions is None else conditions
  if conditions not in CONDITIONS:
    raise ValueError(f"unknown conditions {conditions!r}; valid: {', '.join(CONDITIONS)}")
  return preset, conditions


def train_preset(
  preset: str = "paper", conditions: str | None = None, env: str | None = None
) -> TrainConfig:
  """The TrainConfig of a scale in the given conditions (default static) for environment `env`
  (EnvConfig.name; None: the default one)."""
  scale_name, conditions_name = resolve(preset, conditions)
  scale, c = SCALES[scale_name], CONDITIONS[conditions_name]
  cfg = scale.build()
  if c.env is not None:
    cfg = dataclasses.replace(cfg, env=c.env(cfg.env.horizon))
  if c.curriculum:
    cfg = dataclasses.replace(cfg, curriculum_env_steps=scale.curriculum_env_steps)
  if env is not None:
    cfg = dataclasses.replace(cfg, env=dataclasses.replace(cfg.env, name=env))
  return cfg


def help_text() -> str:
  """The registry as --help lines."""
  scales = "; ".join(f"{k}: {v.help}" for k, v in SCALES.items())
  conditions = "; ".join(f"{k}: {v.help}" for k, v in CONDITIONS.items())
  return f"Scales (--preset): {scales}.\n\nConditions (--conditions): {conditions}."


# Names removed in 0.10. The scales of before 0.7.0: (the current scale, the TrainConfig fields
# that differ from it, the curriculum_env_steps of curriculum conditions).
LEGACY_SCALES: dict[str, tuple[str, dict[str, int | float], int]] = {
  # 64 envs, 16 updates per step: the recipe of the shipped CPU policies (0.19 static success at
  # 14 min; policies/static_sac_cpu was trained on to 371k env steps).
  "cpu64": (
    "cpu",
    dict(
      num_envs=64,
      replay_size=200_000,
      updates_per_step=16,
      target_success=0.93,
      max_wall_s=840.0,
      checkpoint_every=10,
    ),
    128_000,
  ),
  # 2048 envs, 16 updates per step: 93% training success at 5.7M env steps on the H100.
  "fast2048": (
    "fast",
    dict(
      num_envs=2048, replay_size=2_000_000, updates_per_step=16, eval_envs=1024, target_success=0.93
    ),
    4_000_000,
  ),
}
# The one-word preset names: (scale, conditions), the scale a current or a legacy one.
LEGACY_ALIASES: dict[str, tuple[str, str]] = {
  "fast_waves": ("fast2048", "waves_spectral"),
  "fast_waves_mbzirc": ("fast2048", "waves_mbzirc"),
  "cpu_waves_mbzirc": ("cpu64", "waves_mbzirc"),
  "cpu_waves_mbzirc_30s": ("cpu64", "waves_mbzirc_30s"),
  "cpu_waves_spectral_30s": ("cpu64", "waves_spectral_30s"),
  "cpu_waves_mixed_30s": ("cpu64", "waves_mixed_30s"),
  "smoke_waves": ("smoke", "waves_spectral"),
}


def _legacy(name: str, conditions: str | None) -> tuple[str, str, dict[str, int | float]]:
  """(current scale, conditions, TrainConfig fields that differ from that scale's) of removed
  preset `name` (a LEGACY_SCALES or LEGACY_ALIASES name) in `conditions` (an alias names its
  own)."""
  if name in LEGACY_ALIASES:
    name, conditions = LEGACY_ALIASES[name]
  if name not in LEGACY_SCALES:  # an alias of a current scale
    return (*resolve(name, conditions), {})
  scale, fields, curriculum_env_steps = LEGACY_SCALES[name]
  scale, conditions = resolve(scale, conditions)
  if CONDITIONS[conditions].curriculum:
    fields = {**fields, "curriculum_env_steps": curriculum_env_steps}
  return scale, conditions, fields


def replacement_flags(name: str, conditions: str | None = None) -> list[str]:
  """The current command-line flags that give the TrainConfig of removed preset `name` (a
  LEGACY_SCALES or LEGACY_ALIASES name; `conditions`: those given with a legacy scale, default
  static): `--preset SCALE [--conditions CONDITIONS]` and each field that differs."""
  scale, conditions, fields = _legacy(name, conditions)
  out = ["--preset", scale] + ([] if conditions == "static" else ["--conditions", conditions])
  for k, v in fields.items():
    out += ["--" + k.replace("_", "-"), str(v)]
  return out


def legacy_train_preset(name: str, conditions: str | None = None) -> TrainConfig:
  """The loader shim for stored runs that record a removed preset name (their command, configs
  of version 0.1 such as tests/data/presets_0.1.json): the TrainConfig that `--preset name
  [--task conditions]` gave before 0.10, i.e. that of replacement_flags(name, conditions)."""
  if name in LEGACY_ALIASES and conditions is not None and conditions != LEGACY_ALIASES[name][1]:
    raise ValueError(f"{name} names its conditions ({LEGACY_ALIASES[name][1]}), not {conditions}")
  scale, conditions, fields = _legacy(name, conditions)
  return dataclasses.replace(train_preset(scale, conditions), **fields)


def env_preset(name: str) -> EnvConfig:
  """Named environment configurations: train_static (the paper's training), eval_static (300 control
  steps in the static scene), eval_dock (30 s on the USV)."""
  presets = {
    "train_static": lambda: EnvConfig(),
    "eval_static": lambda: EnvConfig(horizon=300),
    "eval_dock": lambda: EnvConfig(sim=SimConfig(scene="dock"), horizon=300),
  }
  if name not in presets:
    raise ValueError(f"unknown env preset {name!r}; valid: {', '.join(presets)}")
  return presets[name]()
