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
