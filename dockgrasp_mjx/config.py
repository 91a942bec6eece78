"""Frozen configuration dataclasses with validation (one help string per field).

Presets are functions returning configs; derived numbers are computed, never written back.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Literal

from dockgrasp_mjx import waves

SCENES = ("static", "dock")


@dataclasses.dataclass(frozen=True)
class WaveConfig:
  """Sea state and wave model of the dock scene."""

  model: str = "mbzirc"
  """wave model: mbzirc (the simulator's 3-component PM), regular (one sinusoid), spectral (PM/JONSWAP)"""
  sea_state: int = 0
  """WMO sea-state code (mbzirc: 0-2, regular/spectral: 0-6)"""
  n_spectral: int = 32
  """number of components of the spectral model (>= 16)"""
  spectrum: Literal["pm", "jonswap"] = "pm"
  """spectrum of the spectral model"""
  random_direction: bool = False
  """draw the mean wave direction uniformly per environment (default: along +x, as the simulator)"""
  ramp_tau_s: float = 2.0
  """wave ramp-in time constant, s (the simulator's tau)"""

  def validate(self) -> None:
    waves.validate(self.model, self.sea_state)
    waves.num_components(self.model, self.n_spectral)
    if self.spectrum not in ("pm", "jonswap"):
      raise ValueError(f"unknown spectrum {self.spectrum!r}; valid: pm, jonswap")


@dataclasses.dataclass(frozen=True)
class HullConfig:
  """Station keeping and current (the hydrodynamic constants are the simulator's, in hydro.py)."""

  keep_stiffness_xy: float = 2000.0
  """station-keeping stiffness in x and y, N/m (hull surge/sway period ~4 s)"""
  keep_damping_xy: float = 1800.0
  """station-keeping damping in x and y, N s/m (damping ratio ~0.7)"""
  keep_stiffness_yaw: float = 4000.0
  """station-keeping yaw stiffness, N m/rad"""
  keep_damping_yaw: float = 4000.0
  """station-keeping yaw damping, N m s/rad"""
  current_speed: float = 0.0
  """uniform current speed, m/s"""
  current_direction_rad: float = 0.0
  """current direction in the world xy plane, rad from +x"""

  def validate(self) -> None:
    for name in ("keep_stiffness_xy", "keep_damping_xy", "keep_stiffness_yaw", "keep_damping_yaw",
                 "current_speed"):
      v = getattr(self, name)
      if not (math.isfinite(v) and v >= 0):
        raise ValueError(f"hull.{name} must be a finite number >= 0, got {v}")


@dataclasses.dataclass(frozen=True)
class SimConfig:
  """Physics of one environment: scene, time step, waves, hull forcing."""

  scene: str = "dock"
  """static (arm base fixed, cube on a plane: the paper's training scene) or dock (floating USV)"""
  sim_dt: float = 0.005
  """physics substep, s (<= 0.005)"""
  waves: WaveConfig = WaveConfig()
  hull: HullConfig = HullConfig()

  def validate(self) -> None:
    if self.scene not in SCENES:
      raise ValueError(f"unknown scene {self.scene!r}; valid: {', '.join(SCENES)}")
    if not (0 < self.sim_dt <= 0.005):
      raise ValueError(f"sim_dt must be in (0, 0.005] s, got {self.sim_dt}; use e.g. 0.005 or 0.004")
    self.waves.validate()
    self.hull.validate()


@dataclasses.dataclass(frozen=True)
class RewardConfig:
  """Reward terms of the paper (seed §3.3) with their thresholds and scales."""

  reach_scale: float = 1.0
  """weight of 1 - tanh(reach_sharpness * D)"""
  reach_sharpness: float = 1.66
  """1/m inside the reach term's tanh"""
  orient_scale: float = 1.0
  """weight of 1 - tanh|psi_cube - psi_gripper|"""
  touch_bonus: float = 0.5
  """both fingers touch the cube"""
  lift_bonus: float = 2.0
  """touching and lifted >= lift_min_m"""
  lift_min_m: float = 0.01
  """lift threshold of the lift bonus, m"""
  success_bonus: float = 5.0
  """grasped and lifted >= success_lift_m"""
  success_lift_m: float = 0.20
  """lift of a success, m (cube bottom above its support)"""
  touch_margin_m: float = 0.002
  """a pad touches the cube when their contact distance is below this, m"""

  def validate(self) -> None:
    if self.success_lift_m <= 0 or self.lift_min_m <= 0:
      raise ValueError("reward lift thresholds must be > 0 m")
    if self.reach_sharpness <= 0:
      raise ValueError("reward.reach_sharpness must be > 0 (1/m); the paper uses 1.66")


@dataclasses.dataclass(frozen=True)
class EnvConfig:
  """The dock-grasp task (DESIGN §4)."""

  sim: SimConfig = SimConfig(scene="static")
  ctrl_dt: float = 0.1
  """control period, s (a whole number of sim_dt)"""
  horizon: int = 100
  """control steps per episode (training: 100; evaluation: 30 s / ctrl_dt = 300)"""
  beta: float = 0.5
  """action scale of the paper: target = current pose + beta * a * step_unit"""
  step_unit_m: float = 0.04
  """metres per unit of (beta-scaled) position action: 2 cm per control step at |a| = 1"""
  step_unit_rad: float = 0.1
  """radians per unit of (beta-scaled) yaw action: 0.05 rad per control step at |a| = 1"""
  speed_scale: float = 2.0
  """multiplies the Oberon7 joint velocity limits (0.15-0.30 rad/s); 1 = the real arm"""
  cube_region_x: tuple[float, float] = (0.72, 0.98)
  """cube centre x range in the task frame (outboard from the arm base), m"""
  cube_region_y: tuple[float, float] = (-0.2, 0.2)
  """cube centre y range in the task frame, m"""
  cube_half_size_m: float = 0.05
  """half the cube edge (must match assets/mjcf/cube.xml)"""
  reward: RewardConfig = RewardConfig()

  @property
  def n_substeps(self) -> int:
    return int(round(self.ctrl_dt / self.sim.sim_dt))

  def validate(self) -> None:
    self.sim.validate()
    self.reward.validate()
    if not (isinstance(self.horizon, int) and self.horizon > 0):
      raise ValueError(f"horizon must be a positive number of control steps, got {self.horizon}; "
                       "the paper trains with 100")
    if self.ctrl_dt <= 0 or abs(self.n_substeps * self.sim.sim_dt - self.ctrl_dt) > 1e-9:
      raise ValueError(f"ctrl_dt ({self.ctrl_dt} s) must be a positive multiple of sim_dt "
                       f"({self.sim.sim_dt} s), e.g. 0.1")
    if self.step_unit_m <= 0 or self.step_unit_rad <= 0:
      raise ValueError("step_unit_m and step_unit_rad must be > 0 (metres / radians per action "
                       "unit); defaults 0.04 m and 0.1 rad")
    if not (0 < self.beta <= 1):
      raise ValueError(f"beta must be in (0, 1], got {self.beta}; the paper uses 0.5")
    if self.speed_scale <= 0:
      raise ValueError(f"speed_scale must be > 0, got {self.speed_scale}; 1 = the real arm's speed")
    for name in ("cube_region_x", "cube_region_y"):
      lo, hi = getattr(self, name)
      if not lo <= hi:
        raise ValueError(f"{name} must be (low, high) with low <= high, got {(lo, hi)}")


def env_preset(name: str) -> EnvConfig:
  """Named task configurations: train_static (the paper's training), eval_dock (30 s on the USV)."""
  presets = {
      "train_static": lambda: EnvConfig(),
      "eval_static": lambda: EnvConfig(horizon=300),
      "eval_dock": lambda: EnvConfig(sim=SimConfig(scene="dock"), horizon=300),
  }
  if name not in presets:
    raise ValueError(f"unknown env preset {name!r}; valid: {', '.join(presets)}")
  return presets[name]()
