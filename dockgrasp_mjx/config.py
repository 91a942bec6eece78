"""Frozen configuration dataclasses with validation (one help string per field).

Presets are functions returning configs; derived numbers are computed, never written back.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import typing
from typing import Literal

from dockgrasp_mjx import sea_states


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
  """draw the mean wave direction uniformly per environment (default: mean_direction_rad)"""
  mean_direction_rad: float = 0.0
  """mean wave propagation direction in the world xy plane, rad counter-clockwise from +x (the hull's bow at rest; the dock lies along +y). 0 = along +x, as the simulator; ignored with random_direction"""
  ramp_tau_s: float = 2.0
  """wave ramp-in time constant, s (the simulator's tau)"""

  def validate(self) -> None:
    sea_states.validate(self.model, self.sea_state)
    sea_states.num_components(self.model, self.n_spectral)
    if self.spectrum not in ("pm", "jonswap"):
      raise ValueError(f"unknown spectrum {self.spectrum!r}; valid: pm, jonswap")
    if not math.isfinite(self.mean_direction_rad):
      raise ValueError(
        f"waves.mean_direction_rad must be a finite angle in rad, got {self.mean_direction_rad}; "
        "e.g. 0 (along +x) or 1.5708 (along +y)"
      )


# Buoyancy points per hull where HullConfig.buoyancy_samples is None, by wave model: the
# simulator's 2 for its own seas, 48 for the spectral model's short waves (the smallest number
# within 5% of the strip integral over sea states 1-4: docs/physics_validation.md).
BUOYANCY_SAMPLES = {"mbzirc": 2, "regular": 2, "spectral": 48}


# The fastest current the hull model is meant for, m/s: the strongest tidal streams are ~3 m/s
# (6 kn), and station keeping (keep_stiffness_xy) holds the hull near the dock only below that.
MAX_CURRENT_M_S = 3.0


def check_current_speed(name: str, v: float) -> None:
  if v > MAX_CURRENT_M_S:
    raise ValueError(
      f"{name} must be <= {MAX_CURRENT_M_S} m/s, got {v}: the strongest tidal currents are "
      f"~3 m/s (6 kn) and the hull's station keeping is not meant for more; e.g. 0.5"
    )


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
  roll_pitch_damping: float = 2000.0
  """linear roll and pitch damping, N m s/rad (ours; the simulator's kP = mQ = 100). The simulator has no radiation damping: at 100 the roll mode (~2 Hz) has a damping ratio of ~0.004 and the arm's 10 Hz servo loop pumps it while holding the cube (scripted success at sea state 0 over 30 s falls to ~0.5). 2000 gives a damping ratio of ~0.08, typical of small craft; waves (< 0.3 Hz) are followed quasi-statically either way"""
  current_speed: float = 0.0
  """uniform current speed, m/s"""
  current_direction_rad: float = 0.0
  """current direction in the world xy plane, rad from +x (the base direction when it drifts)"""
  current_random_direction: bool = False
  """draw the base current direction uniformly in [0, 2 pi) per episode"""
  current_direction_drift_rad: float = 0.0
  """amplitude of the slow direction variation, rad: direction(t) = base + drift * sin(2 pi t / period + phase), phase uniform per episode (0 = a fixed direction)"""
  current_direction_period_s: float = 120.0
  """period of the current direction variation, s"""
  buoyancy_samples: int | None = None
  """buoyancy sample points per hull, evenly spaced along its 6 m; None: the wave model's (BUOYANCY_SAMPLES: mbzirc and regular 2, the simulator's num_samples at x = +-1.5 m; spectral 48, within 5% of the strip integral over sea states 1-4, docs/physics_validation.md#buoyancy-convergence). Two points see waves of ~3 m length (spectral sea state 1) at full strength and pump heave and pitch; more points average them over the hull"""

  def samples(self, wave_model: str) -> int:
    """buoyancy_samples, or the wave model's default where None."""
    if self.buoyancy_samples is not None:
      return self.buoyancy_samples
    return BUOYANCY_SAMPLES[wave_model]

  @property
  def current_varies(self) -> bool:
    """True when the current differs between episodes or over time (drawn per episode at reset)."""
    return self.current_random_direction or self.current_direction_drift_rad > 0

  def validate(self) -> None:
    for name in (
      "keep_stiffness_xy",
      "keep_damping_xy",
      "keep_stiffness_yaw",
      "keep_damping_yaw",
      "roll_pitch_damping",
      "current_speed",
      "current_direction_drift_rad",
    ):
      v = getattr(self, name)
      if not (math.isfinite(v) and v >= 0):
        raise ValueError(f"hull.{name} must be a finite number >= 0, got {v}")
    check_current_speed("hull.current_speed", self.current_speed)
    if not math.isfinite(self.current_direction_rad):
      raise ValueError(
        f"hull.current_direction_rad must be finite, got {self.current_direction_rad}"
      )
    n = self.buoyancy_samples
    if n is not None and not (isinstance(n, int) and n >= 1):
      raise ValueError(
        f"hull.buoyancy_samples must be an integer >= 1 (or None: the wave model's), got {n!r}; "
        "the simulator uses 2"
      )
    p = self.current_direction_period_s
    if not (math.isfinite(p) and p > 0):
      raise ValueError(
        f"hull.current_direction_period_s must be a finite number > 0 s, got {p}; e.g. 120"
      )


# SceneParamsConfig field -> the RandomizationConfig field of its per-episode range.
RANGE_FIELDS = {
  "support_offset_m": "support_offset_range_m",
  "cube_edge_m": "cube_edge_range_m",
  "cube_mass_kg": "cube_mass_range_kg",
  "cube_friction": "cube_friction_range",
}


@dataclasses.dataclass(frozen=True)
class RandomizationConfig:
  """Per-episode domain randomisation, drawn at reset inside jit (off by default): the dock
  scene's sea state and current, and in either scene the scene parameters (SceneParamsConfig).

  A scene range is (low, high) with low <= high, drawn uniformly per episode (low == high: that
  value in every episode); None keeps the fixed SimConfig.scene_params value. While a range is
  set it replaces that fixed value, which stays the centre of a curriculum and the scene of the
  evaluations (they turn randomisation off). The drawn values change the episode's physics
  model and the heights that the task measures from (cube rest height, lift, success, a fallen
  cube, the gripper target's z range), not the observation.

  A training curriculum (TrainConfig.curriculum_env_steps) caps what is drawn with a difficulty
  d in [0, 1]: sea states up to min + d * (max - min) of `sea_states`, current speeds up to
  d * current_max_m_s, and each scene range shrunk about its fixed value c to
  [c + d (low - c), c + d (high - c)].
  """

  sea_states: tuple[int, ...] = ()
  """WMO codes of the wave model drawn per episode (empty: the fixed waves.sea_state)"""
  sea_state_weights: tuple[float, ...] = ()
  """relative probability of each of sea_states, all > 0 (empty: uniform)"""
  current_max_m_s: float = 0.0
  """> 0: current speed uniform in [0, current_max_m_s] m/s per episode with a uniform random base direction (drift: hull.current_direction_drift_rad / _period_s); 0: hull.current_speed applies"""
  mbzirc_fraction: float = 0.0
  """in [0, 1], wave model spectral only: this share of episodes has the paper's mbzirc waves instead, at a code drawn uniformly from mbzirc's 0-2 (not capped by a curriculum), padded to the spectral model's components (waves.pad); info["sea_state"] is then the mbzirc code"""

  support_offset_range_m: tuple[float, float] | None = None
  """(low, high) m: the support (dock top) height offset, as scene_params.support_offset_m, uniform per episode (deployment: (-0.15, 0.15)); None: scene_params.support_offset_m"""
  cube_edge_range_m: tuple[float, float] | None = None
  """(low, high) m: the cube edge, as scene_params.cube_edge_m, uniform per episode (deployment: (0.06, 0.12)); None: scene_params.cube_edge_m"""
  cube_mass_range_kg: tuple[float, float] | None = None
  """(low, high) kg: the cube mass, as scene_params.cube_mass_kg, uniform per episode (deployment: (0.3, 2.0)); None: scene_params.cube_mass_kg"""
  cube_friction_range: tuple[float, float] | None = None
  """(low, high): the cube-gripper sliding friction, as scene_params.cube_friction, uniform per episode (deployment: (0.6, 1.2)); None: scene_params.cube_friction"""

  @property
  def active(self) -> bool:
    """True when the sea state or the current is drawn per episode (needs the dock scene)."""
    return bool(self.sea_states) or self.current_max_m_s > 0 or self.mbzirc_fraction > 0

  @property
  def scene_ranges(self) -> dict[str, tuple[float, float]]:
    """SceneParamsConfig field name -> (low, high) of every scene parameter drawn per episode."""
    ranges = {name: getattr(self, field) for name, field in RANGE_FIELDS.items()}
    return {name: r for name, r in ranges.items() if r is not None}

  @property
  def scene_active(self) -> bool:
    """True when a scene parameter is drawn per episode (either scene)."""
    return bool(self.scene_ranges)

  def validate(self, wave_model: str) -> None:
    for field, positive, unit, hint in (
      ("support_offset_range_m", False, " in m", "e.g. (-0.15, 0.15)"),
      ("cube_edge_range_m", True, " in m", "e.g. (0.06, 0.12)"),
      ("cube_mass_range_kg", True, " in kg", "e.g. (0.3, 2.0)"),
      ("cube_friction_range", True, "", "e.g. (0.6, 1.2)"),
    ):
      r = getattr(self, field)
      if r is None:
        continue
      kind = "numbers > 0" if positive else "numbers"
      if not (
        isinstance(r, tuple)
        and len(r) == 2
        and all(isinstance(x, (int, float)) and math.isfinite(x) for x in r)
        and (not positive or min(r) > 0)
      ):
        raise ValueError(
          f"randomize.{field} must be (low, high), two finite {kind}{unit}, or None "
          f"(the fixed scene_params value), got {r!r}; {hint}"
        )
      if not r[0] <= r[1]:
        raise ValueError(
          f"randomize.{field} must be (low, high) with low <= high, got {r}; swap them"
        )
    codes = self.sea_states
    for c in codes:
      try:
        sea_states.validate(wave_model, c)
      except ValueError as e:
        raise ValueError(f"randomize.sea_states: {e}") from None
    if len(set(codes)) != len(codes):
      raise ValueError(
        f"randomize.sea_states has repeated codes {codes}; list each code once and "
        "use sea_state_weights to draw some more often"
      )
    w = self.sea_state_weights
    if w and not codes:
      raise ValueError(
        "randomize.sea_state_weights needs randomize.sea_states (one weight per code)"
      )
    if w and len(w) != len(codes):
      raise ValueError(
        f"randomize.sea_state_weights has {len(w)} weights for {len(codes)} sea "
        f"states {codes}; give one weight per code or none (uniform)"
      )
    if any(not (math.isfinite(x) and x > 0) for x in w):
      raise ValueError(
        f"randomize.sea_state_weights must all be finite and > 0, got {w}; leave a "
        "code out of sea_states instead of giving it weight 0"
      )
    m = self.current_max_m_s
    if not (math.isfinite(m) and m >= 0):
      raise ValueError(f"randomize.current_max_m_s must be a finite speed >= 0 m/s, got {m}")
    check_current_speed("randomize.current_max_m_s", m)
    f = self.mbzirc_fraction
    if not (math.isfinite(f) and 0 <= f <= 1):
      raise ValueError(f"randomize.mbzirc_fraction must be a share in [0, 1], got {f}")
    if f > 0 and wave_model != "spectral":
      raise ValueError(
        f"randomize.mbzirc_fraction mixes mbzirc waves into spectral seas; set "
        f"waves.model='spectral' (got {wave_model!r}) or mbzirc_fraction=0"
      )


@dataclasses.dataclass(frozen=True)
class SolverConfig:
  """Overrides of the MJCF's constraint-solver options (assets/mjcf/common.xml); None keeps it."""

  solver: str | None = None
  """constraint solver: newton (the scenes) or cg (conjugate gradient: no cone Hessian)"""
  warmstart: bool | None = None
  """start the solver from the previous step's accelerations (MuJoCo's default); False (the scenes'): from the unconstrained ones, which keeps MJX's float32 Newton solver from launching held cubes on the elliptic cone (docs/physics_validation.md#the-contact-in-a-moving-grasp-mjx)"""
  iterations: int | None = None
  """solver iterations (the scenes: 8; fewer launched tilted cubes out of the fingers)"""
  ls_iterations: int | None = None
  """line-search steps per Newton iteration (the scenes: 4; 2 dropped grasps)"""
  tolerance: float | None = None
  """solver tolerance (the scenes: 1e-8)"""
  cone: str | None = None
  """friction cone of every contact: elliptic (the scenes: MuJoCo's exact Coulomb cone) or pyramidal (MJX supports both for condim 3)"""
  grip_solimp: tuple[float, float, float] | None = None
  """(dmin, dmax, width m) of the gripper-cube contact pairs (pad_left_cube, pad_right_cube, palm_cube; the scenes: 0.95 0.995 0.0003): impedance toward 1 makes friction creep less (docs/physics_validation.md)"""
  grip_solref: tuple[float, float] | None = None
  """solref (timeconst s, dampratio) of those pairs (the scenes: 0.01 1; MuJoCo raises a timeconst below 2 sim_dt to 2 sim_dt)"""
  grip_solreffriction: tuple[float, float] | None = None
  """solref of the friction rows of those pairs (elliptic cone only; the scenes: -10000 -350): negative (stiffness, damping) given directly; more damping, less creep"""
  impratio: float | None = None
  """friction-to-normal impedance ratio of every elliptic contact (the scenes: 1)"""

  def validate(self) -> None:
    if self.solver is not None and self.solver not in SOLVERS:
      raise ValueError(
        f"solver.solver must be one of {', '.join(SOLVERS)} or None, got {self.solver!r}"
      )
    if self.cone is not None and self.cone not in CONES:
      raise ValueError(f"solver.cone must be one of {', '.join(CONES)} or None, got {self.cone!r}")
    imp = self.grip_solimp
    if imp is not None:
      ok = len(imp) == 3 and all(math.isfinite(x) for x in imp)
      if not (ok and 0.0 < imp[0] < 1.0 and 0.0 < imp[1] < 1.0 and imp[2] > 0.0):
        raise ValueError(
          f"solver.grip_solimp must be (dmin, dmax, width) with 0 < dmin, dmax < 1 and width > 0 "
          f"(m), got {imp!r}; e.g. 0.95 0.99 0.001"
        )
    for name, eg in (("grip_solref", "0.01 1"), ("grip_solreffriction", "-10000 -400")):
      v = getattr(self, name)
      if v is not None and not (len(v) == 2 and all(math.isfinite(x) for x in v)):
        raise ValueError(f"solver.{name} must be two finite numbers, got {v!r}; e.g. {eg}")
    r = self.impratio
    if r is not None and not (math.isfinite(r) and r > 0):
      raise ValueError(f"solver.impratio must be a finite number > 0 or None (1), got {r}")
    for name in ("iterations", "ls_iterations"):
      v = getattr(self, name)
      if v is not None and not (isinstance(v, int) and v >= 1):
        raise ValueError(f"solver.{name} must be an integer >= 1 or None (the MJCF's), got {v!r}")
    t = self.tolerance
    if t is not None and not (math.isfinite(t) and t >= 0):
      raise ValueError(f"solver.tolerance must be a finite number >= 0 or None, got {t}")


CONES = ("pyramidal", "elliptic")  # MuJoCo's friction cones (SolverConfig.cone)
SOLVERS = ("newton", "cg")  # MuJoCo's constraint solvers that MJX has (SolverConfig.solver)


@dataclasses.dataclass(frozen=True)
class SceneParamsConfig:
  """The support height (a tide) and the cube's edge, mass and friction, applied per run to a copy of the scene's model (physics/scene_params.py); every default keeps the MJCF's scene."""

  support_offset_m: float = 0.0
  """height of the support surface (dock top; the static scene's plane) above the MJCF's, m. In the dock scene the dock is fixed to the world and the hull floats at its calm draft, so this is a tide (negative: the dock top lower relative to the arm base); the static scene moves its plane the same. The cube rests on the moved support; the gripper's target z range (workspace_z_top_m) and the lift of rewards and success are measured from it; the arm's home pose stays"""
  cube_edge_m: float | None = None
  """cube edge, m (None: the MJCF's, 0.10 in assets/mjcf/cube.xml). Sets the box geom's size and bounds, the rest height and the inertia (m e^2 / 6, a solid cube of the mass cube_mass_kg)"""
  cube_mass_kg: float | None = None
  """cube mass, kg (None: the MJCF's, 1.0); the inertia becomes a solid cube's m e^2 / 6"""
  cube_friction: float | None = None
  """sliding friction coefficient between the cube and the gripper: both tangential entries of the contact pairs pad_left_cube, pad_right_cube and palm_cube (assets/mjcf/contacts.xml; an explicit pair's friction replaces the geoms' own, so this is the effective cube-pad friction). None: the MJCF's 1.0. The cube-support pair keeps its own (1.0)"""

  @property
  def is_default(self) -> bool:
    """True when every parameter is the MJCF's (the scene is used as loaded)."""
    return self == SceneParamsConfig()

  def validate(self) -> None:
    o = self.support_offset_m
    if not math.isfinite(o):
      raise ValueError(
        f"scene_params.support_offset_m must be a finite height in m, got {o}; 0 = the MJCF's"
      )
    for name, unit, hint in (
      ("cube_edge_m", "m", "e.g. 0.1"),
      ("cube_mass_kg", "kg", "e.g. 1.0"),
      ("cube_friction", "(a friction coefficient)", "e.g. 1.0"),
    ):
      v = getattr(self, name)
      if v is not None and not (math.isfinite(v) and v > 0):
        raise ValueError(
          f"scene_params.{name} must be a finite number > 0 {unit} or None (the MJCF's), "
          f"got {v}; {hint}"
        )


# The scene parameters' names, in SceneParamsConfig's order (randomised ranges, robustness axes).
SCENE_PARAMETERS = tuple(f.name for f in dataclasses.fields(SceneParamsConfig))
assert SCENE_PARAMETERS == tuple(RANGE_FIELDS), "RANGE_FIELDS must name every scene parameter"


@dataclasses.dataclass(frozen=True)
class SimConfig:
  """Physics of one environment: scene, time step, waves, hull forcing."""

  scene: str = "dock"
  """static (arm base fixed, cube on a plane: the paper's training scene), dock (floating USV) or an environment's own scene (physics/scene.py SCENES; checked with the environment)"""
  sim_dt: float = 0.005
  """physics substep, s (<= 0.005)"""
  waves: WaveConfig = WaveConfig()
  """sea state and wave model"""
  hull: HullConfig = HullConfig()
  """station keeping, current and buoyancy of the hull"""
  randomize: RandomizationConfig = RandomizationConfig()
  """per-episode randomisation of sea state, current and scene parameters (training)"""
  solver: SolverConfig = SolverConfig()
  """overrides of the MJCF's constraint-solver options"""
  scene_params: SceneParamsConfig = SceneParamsConfig()
  """support height (tide) and the cube's edge, mass and friction (default: the MJCF's)"""

  def validate(self) -> None:
    self.solver.validate()
    self.scene_params.validate()
    if not self.scene:
      raise ValueError("scene must name a scene, e.g. 'dock' or 'static'")
    if not (0 < self.sim_dt <= 0.005):
      raise ValueError(
        f"sim_dt must be in (0, 0.005] s, got {self.sim_dt}; use e.g. 0.005 or 0.004"
      )
    self.waves.validate()
    self.hull.validate()
    self.randomize.validate(self.waves.model)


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
  """The dock-grasp task (docs/design.md §4); the cube and the support are the MJCF's
  (assets/mjcf/) unless sim.scene_params changes them."""

  name: str = "grasp"
  """the environment (envs/registry.py; `dockgrasp envs` lists them)"""
  sim: SimConfig = SimConfig(scene="static")
  """physics: scene, time step, waves, hull"""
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
  workspace_x: tuple[float, float] = (0.6, 1.05)
  """gripper target x range in the task frame, m (was 0.45-1.05: policies drifting to x = 0.45, y = -0.5 with the cube lifted lost it there; the box keeps the arm in its dexterous region)"""
  workspace_y: tuple[float, float] = (-0.3, 0.3)
  """gripper target y range in the task frame, m (was -0.5-0.5)"""
  workspace_z_top_m: float = 0.45
  """highest gripper target above the support, m (was 0.6; a success needs the cube >= 0.20 m up)"""
  reward: RewardConfig = RewardConfig()
  """reward terms and thresholds"""
  obs_hull_velocity: bool = False
  """append the hull's linear (m/s) and angular (rad/s) velocity, task frame, to each observation frame (6 numbers per frame, 18 stacked; zeros in the static scene): what a vessel's IMU and GNSS give. False = the paper's 30"""
  obs_hull_attitude: bool = False
  """append the hull's up axis in the task frame to each observation frame (3 numbers per frame, 9 stacked; (0, 0, 1) in calm water and in the static scene): the roll and pitch an IMU gives. With obs_hull_velocity: 19 per frame, 57 stacked"""

  @property
  def n_substeps(self) -> int:
    return int(round(self.ctrl_dt / self.sim.sim_dt))

  def validate(self) -> None:
    self.sim.validate()
    self.reward.validate()
    if not (isinstance(self.horizon, int) and self.horizon > 0):
      raise ValueError(
        f"horizon must be a positive number of control steps, got {self.horizon}; "
        "the paper trains with 100"
      )
    if self.ctrl_dt <= 0 or abs(self.n_substeps * self.sim.sim_dt - self.ctrl_dt) > 1e-9:
      raise ValueError(
        f"ctrl_dt ({self.ctrl_dt} s) must be a positive multiple of sim_dt "
        f"({self.sim.sim_dt} s), e.g. 0.1"
      )
    if self.step_unit_m <= 0 or self.step_unit_rad <= 0:
      raise ValueError(
        "step_unit_m and step_unit_rad must be > 0 (metres / radians per action "
        "unit); defaults 0.04 m and 0.1 rad"
      )
    if not (0 < self.beta <= 1):
      raise ValueError(f"beta must be in (0, 1], got {self.beta}; the paper uses 0.5")
    if self.speed_scale <= 0:
      raise ValueError(f"speed_scale must be > 0, got {self.speed_scale}; 1 = the real arm's speed")
    if self.workspace_z_top_m < self.reward.success_lift_m + 0.05:
      raise ValueError(
        f"workspace_z_top_m ({self.workspace_z_top_m} m) must leave room for the "
        f"success lift ({self.reward.success_lift_m} m) + 0.05 m"
      )
    for name in ("cube_region_x", "cube_region_y", "workspace_x", "workspace_y"):
      lo, hi = getattr(self, name)
      if not lo <= hi:
        raise ValueError(f"{name} must be (low, high) with low <= high, got {(lo, hi)}")


@dataclasses.dataclass(frozen=True)
class SACConfig:
  """Soft Actor-Critic hyperparameters (paper preset: gamma 0.98, lr 1e-4, initial alpha 0.5)."""

  actor_hidden: tuple[int, ...] = (256, 256, 256)
  """actor hidden layer sizes (the paper: 3 x 256; its '28 hidden layers' read as a typo)"""
  critic_hidden: tuple[int, ...] = (256, 256, 256)
  """critic hidden layer sizes (twin critics)"""
  gamma: float = 0.98
  """discount factor"""
  learning_rate: float = 1e-4
  """Adam learning rate of actor, critics and temperature"""
  init_alpha: float = 0.5
  """initial entropy temperature (tuned automatically)"""
  target_entropy: float | None = None
  """target policy entropy; None = -|A| = -5"""
  tau: float = 0.005
  """Polyak factor of the target critics"""
  batch_size: int = 256
  """global minibatch size of one gradient step"""
  reward_scale: float = 1.0
  """multiplies rewards in the critic target"""
  normalize_obs: bool = True
  """running mean/std normalisation of observations"""
  critic_layer_norm: bool = False
  """LayerNorm after each hidden layer of the critics"""
  actor_every: int = 1
  """update the actor and temperature on every this-many-th gradient step (1 = every step)"""
  n_step: int = 1
  """n-step returns: each stored transition sums n rewards and bootstraps from gamma^n Q"""
  critic_atoms: int = 0
  """0: scalar critics; >= 2: categorical (distributional) critics over this many atoms evenly spaced on [critic_v_min, critic_v_max], trained by cross-entropy to the projected target distribution (C51; FastTD3 / FastSAC use 101)"""
  critic_v_min: float = 0.0
  """lowest atom of a categorical critic (returns below are clipped to it)"""
  critic_v_max: float = 500.0
  """highest atom of a categorical critic: the task's rewards are >= 0 and at most 9.5 per step, so returns stay below 9.5 / (1 - 0.98) = 475 at reward_scale 1"""

  def validate(self) -> None:
    if self.critic_atoms == 1 or self.critic_atoms < 0:
      raise ValueError(
        f"critic_atoms must be 0 (scalar critics) or >= 2, got {self.critic_atoms}; e.g. 101"
      )
    if self.critic_atoms and not self.critic_v_min < self.critic_v_max:
      raise ValueError(
        f"critic_v_min ({self.critic_v_min}) must be below critic_v_max ({self.critic_v_max})"
      )
    if self.actor_every < 1 or self.n_step < 1:
      raise ValueError(
        f"actor_every and n_step must be >= 1, got {self.actor_every} and {self.n_step}; "
        "1 = plain SAC"
      )
    if not 0 < self.gamma < 1:
      raise ValueError(f"gamma must be in (0, 1), got {self.gamma}; the paper uses 0.98")
    if self.learning_rate <= 0 or self.init_alpha <= 0:
      raise ValueError("learning_rate and init_alpha must be > 0")
    if not 0 < self.tau <= 1:
      raise ValueError(f"tau must be in (0, 1], got {self.tau}")
    if self.batch_size <= 0:
      raise ValueError(f"batch_size must be >= 1, got {self.batch_size}")
    if (
      not self.actor_hidden
      or not self.critic_hidden
      or min(self.actor_hidden + self.critic_hidden) <= 0
    ):
      raise ValueError("actor_hidden and critic_hidden need at least one layer, all sizes >= 1")


@dataclasses.dataclass(frozen=True)
class BCConfig:
  """Behaviour cloning of the environment's scripted baseline (agents/bc/; --agent bc)."""

  action_noise: float = 0.3
  """std of the Gaussian noise on the expert's actions while collecting (its action stays the label)"""
  learning_rate: float = 1e-3
  """Adam learning rate of the actor"""
  batch_size: int = 1024
  """demonstrations per gradient step"""
  updates_per_step: int = 1
  """gradient steps per control step of all envs"""

  def validate(self) -> None:
    if self.action_noise < 0:
      raise ValueError(f"bc.action_noise must be >= 0, got {self.action_noise}")
    if self.learning_rate <= 0 or self.batch_size < 1 or self.updates_per_step < 1:
      raise ValueError(
        "bc.learning_rate must be > 0, bc.batch_size and bc.updates_per_step >= 1; defaults "
        "1e-3, 1024, 1"
      )


@dataclasses.dataclass(frozen=True)
class TrainConfig:
  """A training run: environment, agent, parallelism and budget."""

  env: EnvConfig = EnvConfig()
  """the environment and its task"""
  agent: str = "sac"
  """the learning agent (agents/registry.py)"""
  sac: SACConfig = SACConfig()
  """Soft Actor-Critic hyperparameters (with --agent bc: its actor network)"""
  bc: BCConfig = BCConfig()
  """behaviour cloning's hyperparameters (--agent bc)"""
  num_envs: int = 4096
  """parallel environments (global, over all devices)"""
  num_groups: int | None = None
  """env/replay shards; None = the number of local devices. Results depend on it, not on devices"""
  replay_size: int = 1_000_000
  """replay capacity in transitions (global)"""
  updates_per_step: int = 16
  """gradient steps per batched environment step"""
  warmup_steps: int = 10
  """batched env steps of uniform random actions before learning starts"""
  max_env_steps: int = 20_000_000
  """stop after this many environment steps (all envs)"""
  max_wall_s: float = 0.0
  """stop after the epoch that passes this wall-clock time in s, compile included (0 = no limit; a resumed run counts from its restart)"""
  target_success: float = 0.93
  """stop once the deterministic evaluation success reaches this (> 1 disables)"""
  eval_envs: int = 1024
  """fresh episodes of each periodic evaluation"""
  eval_every: int = 1
  """evaluate every this many epochs (one epoch = one episode of every env)"""
  checkpoint_every: int = 5
  """save the full training state every this many epochs"""
  save_replay: bool = True
  """include the replay buffer in checkpoints (exact resume)"""
  final_eval_episodes: int = 1000
  """episodes per sea state of the evaluation at the end (0 = skip)"""
  final_eval_seconds: float = 30.0
  """simulated seconds of each final-evaluation episode"""
  final_eval_sea_states: tuple[int, ...] = (0, 1, 2)
  """sea states (mbzirc waves) of the final evaluation"""
  curriculum_env_steps: int = 0
  """> 0: the randomisation difficulty rises linearly from curriculum_start to 1 over this many env steps (per epoch, from the steps before it); 0 = no curriculum (full range from the start)"""
  curriculum_start: float = 0.0
  """difficulty of the first epoch with a curriculum, in [0, 1]"""
  seed: int = 0
  """PRNG seed of the run (networks, envs, replay sampling); the same seed on the same device gives the same run"""

  @property
  def epoch_env_steps(self) -> int:
    return self.num_envs * self.env.horizon

  def validate(self, n_devices: int = 1) -> None:
    self.env.validate()
    self.sac.validate()
    self.bc.validate()
    g = self.num_groups or n_devices
    if self.num_envs <= 0 or self.num_envs % g:
      raise ValueError(
        f"num_envs ({self.num_envs}) must be a positive multiple of num_groups ({g})"
      )
    if g % n_devices:
      raise ValueError(f"num_groups ({g}) must be a multiple of the {n_devices} devices")
    if self.sac.batch_size % g:
      raise ValueError(f"batch_size ({self.sac.batch_size}) must be a multiple of num_groups ({g})")
    if self.replay_size % g or self.replay_size < self.num_envs:
      raise ValueError(
        f"replay_size ({self.replay_size}) must be a multiple of num_groups ({g}) "
        f"and hold at least one batched step ({self.num_envs})"
      )
    if self.updates_per_step < 0 or self.warmup_steps < 0:
      raise ValueError("updates_per_step and warmup_steps must be >= 0")
    if not self.target_success > 0:  # above 1: never reached, train to the other limits
      raise ValueError(
        f"target_success must be > 0 (above 1 = no target), got {self.target_success}"
      )
    if self.max_wall_s < 0:
      raise ValueError(f"max_wall_s must be >= 0 (0 = no limit), got {self.max_wall_s}")
    if self.eval_envs <= 0 or self.eval_every <= 0 or self.checkpoint_every <= 0:
      raise ValueError("eval_envs, eval_every and checkpoint_every must be >= 1")
    if not (isinstance(self.curriculum_env_steps, int) and self.curriculum_env_steps >= 0):
      raise ValueError(
        f"curriculum_env_steps must be an integer >= 0, got "
        f"{self.curriculum_env_steps!r}; 0 = no curriculum"
      )
    if not 0 <= self.curriculum_start <= 1:
      raise ValueError(f"curriculum_start must be in [0, 1], got {self.curriculum_start}")
    r = self.env.sim.randomize
    if self.curriculum_env_steps and not (r.active or r.scene_active):
      raise ValueError(
        "curriculum_env_steps needs randomisation to act on: set "
        "env.sim.randomize.sea_states and/or env.sim.randomize.current_max_m_s "
        "(e.g. --conditions waves_spectral) or a scene range (env.sim.randomize.*_range*)"
      )


@dataclasses.dataclass(frozen=True)
class SweepConfig:
  """The members of a sweep: every combination of these, each a full run in one vmapped program."""

  seeds: tuple[int, ...] = (0, 1, 2)
  """seeds of the members"""
  learning_rates: tuple[float, ...] = ()
  """learning rates to sweep (empty: the run's sac.learning_rate)"""
  gammas: tuple[float, ...] = ()
  """discount factors to sweep (empty: the run's sac.gamma)"""
  taus: tuple[float, ...] = ()
  """Polyak factors to sweep (empty: the run's sac.tau)"""

  def members(self, sac: SACConfig) -> list[tuple[float, float, float, int]]:
    """(learning rate, gamma, tau, seed) of every member, seeds varying fastest."""
    return list(
      itertools.product(
        self.learning_rates or (sac.learning_rate,),
        self.gammas or (sac.gamma,),
        self.taus or (sac.tau,),
        self.seeds,
      )
    )

  def validate(self, sac: SACConfig) -> None:
    if not self.seeds:
      raise ValueError("sweep.seeds is empty; give at least one seed, e.g. --sweep.seeds 0 1 2")
    if len(set(self.seeds)) != len(self.seeds):
      raise ValueError(f"sweep.seeds has repeats {self.seeds}; list each seed once")
    for lr, g, t, _ in self.members(sac):
      dataclasses.replace(sac, learning_rate=lr, gamma=g, tau=t).validate()


@dataclasses.dataclass(frozen=True)
class DistributedConfig:
  """Multi-process training (all three empty/1/0: a single process)."""

  coordinator_address: str | None = None
  """host:port of process 0, the same on every process; 'auto' to let jax detect the cluster"""
  num_processes: int = 1
  """number of processes in the run"""
  process_id: int = 0
  """this process's index, 0 .. num_processes - 1 (process 0 writes the run folder)"""

  def validate(self) -> None:
    if self.num_processes < 1:
      raise ValueError(f"--num-processes must be >= 1, got {self.num_processes}")
    if not 0 <= self.process_id < self.num_processes:
      raise ValueError(
        f"--process-id must be in 0..{self.num_processes - 1}, got {self.process_id}"
      )
    if self.num_processes > 1 and not self.coordinator_address:
      raise ValueError(
        "several processes need --coordinator-address HOST:PORT (process 0's "
        "address, the same on every process) or --coordinator-address auto"
      )
    addr = self.coordinator_address
    if addr and addr != "auto" and (":" not in addr or not addr.rsplit(":", 1)[1].isdigit()):
      raise ValueError(f"--coordinator-address must be HOST:PORT or auto, got {addr!r}")

  @property
  def enabled(self) -> bool:
    return self.coordinator_address is not None


# Evaluation ---------------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class EvalConfig:
  """The conditions of an evaluation: the dock at each sea state of one wave model (and the static training scene), the episodes, their length and seed."""

  sea_states: tuple[int, ...] = (0, 1, 2)
  """WMO sea-state codes of the dock conditions"""
  wave_model: str = WaveConfig.model
  """mbzirc | regular | spectral"""
  episodes: int = 1000
  """episodes per condition (sea state, static scene, robustness cell), the same ones for every agent"""
  seconds: float = 30.0
  """simulated seconds per dock episode"""
  seed: int = 0
  """seed of the episodes (cube poses and waves), the same for every agent: static scene fold_in(key, 100), sea state ss fold_in(key, ss)"""
  static: bool = False
  """also evaluate the static training scene (the training horizon: 100 control steps)"""
  batch: int | None = None
  """environments stepped in parallel (None: 16384 on an accelerator, 64 per CPU device; on CPU larger batches gain nothing, and XLA:CPU 0.10 was seen to hang at >= 256)"""

  @property
  def n_conditions(self) -> int:
    return len(self.sea_states) + (1 if self.static else 0)

  def validate(self) -> None:
    """The fields alone (evaluate.EvalSpec.validate adds the environment's checks)."""
    if not self.sea_states and not self.static:
      raise ValueError(
        "--sea-states is empty; give at least one WMO code, e.g. 0 1 2 (or --static: the static "
        "scene alone)"
      )
    if len(set(self.sea_states)) != len(self.sea_states):
      raise ValueError(f"--sea-states has repeats {self.sea_states}; list each code once")
    if not (isinstance(self.episodes, int) and self.episodes >= 1):
      raise ValueError(f"--episodes must be >= 1, got {self.episodes}")
    if not (math.isfinite(self.seconds) and self.seconds > 0):
      raise ValueError(f"--seconds must be a finite number > 0, got {self.seconds}")
    if self.batch is not None and self.batch < 1:
      raise ValueError(f"--batch must be >= 1 (or left out: the default), got {self.batch}")
    for ss in self.sea_states:
      sea_states.validate(self.wave_model, ss)


# The parameters of a robustness grid, in table order: name -> (label, unit).
GRID_PARAMETERS = {
  "support_offset_m": ("support offset", "m"),
  "cube_edge_m": ("cube edge", "m"),
  "cube_mass_kg": ("cube mass", "kg"),
  "cube_friction": ("cube-gripper friction", ""),
  "wave_direction_rad": ("mean wave direction", "rad"),
  "current_direction_rad": ("current direction", "rad"),
}


@dataclasses.dataclass(frozen=True)
class GridConfig:
  """Values of each scene parameter that the robustness table tries, one parameter at a time with the others at the default."""

  parameters: tuple[str, ...] = tuple(GRID_PARAMETERS)
  """the parameters to vary, in table order (support_offset_m cube_edge_m cube_mass_kg cube_friction wave_direction_rad current_direction_rad; '-' may stand for '_')"""
  support_offset_m: tuple[float, ...] = (-0.15, -0.075, 0.0, 0.075, 0.15)
  """support (dock top) heights above the MJCF's, m (scene_params.support_offset_m)"""
  cube_edge_m: tuple[float, ...] = (0.06, 0.08, 0.10, 0.12)
  """cube edges, m (scene_params.cube_edge_m; the MJCF's is 0.10)"""
  cube_mass_kg: tuple[float, ...] = (0.3, 0.6, 1.0, 1.5, 2.0)
  """cube masses, kg (scene_params.cube_mass_kg; the MJCF's is 1)"""
  cube_friction: tuple[float, ...] = (0.6, 0.8, 1.0, 1.2)
  """cube-gripper sliding friction coefficients (scene_params.cube_friction; the MJCF's is 1)"""
  wave_direction_rad: tuple[float, ...] = (0.0, math.pi / 4, math.pi / 2, 3 * math.pi / 4, math.pi)
  """mean wave directions, rad from world +x (waves.mean_direction_rad; the dock lies along +y)"""
  current_direction_rad: tuple[float, ...] = (0.0, math.pi / 2, math.pi, 3 * math.pi / 2)
  """directions of a current of current_speed_m_s, rad from world +x (hull.current_direction_rad)"""
  current_speed_m_s: float = 0.3
  """speed of the current in the current-direction cells, m/s (every other cell keeps the base's current)"""

  @property
  def selected(self) -> tuple[str, ...]:
    """`parameters` with '-' read as '_'."""
    return tuple(p.replace("-", "_") for p in self.parameters)

  def values(self, parameter: str) -> tuple[float, ...]:
    return tuple(float(v) for v in getattr(self, parameter))

  def validate(self) -> None:
    names = self.selected
    valid = ", ".join(GRID_PARAMETERS)
    if not names:
      raise ValueError(f"--grid.parameters is empty; give one or more of: {valid}")
    for p in names:
      if p not in GRID_PARAMETERS:
        raise ValueError(f"--grid.parameters: unknown parameter {p!r}; valid: {valid}")
    if len(set(names)) != len(names):
      raise ValueError(f"--grid.parameters has repeats {names}; list each parameter once")
    for p in names:
      flag = f"--grid.{p.replace('_', '-')}"
      values = self.values(p)
      if not values:
        raise ValueError(
          f"{flag} is empty; give one or more values (or drop {p} from --grid.parameters)"
        )
      if not all(math.isfinite(v) for v in values):
        raise ValueError(f"{flag} must be finite numbers, got {values}")
      if len(set(values)) != len(values):
        raise ValueError(f"{flag} has repeats {values}; list each value once")
      if p in ("cube_edge_m", "cube_mass_kg", "cube_friction") and min(values) <= 0:
        raise ValueError(f"{flag} values must be > 0, got {values}")
    if "current_direction_rad" in names and not (
      math.isfinite(self.current_speed_m_s) and self.current_speed_m_s > 0
    ):
      raise ValueError(
        f"--grid.current-speed-m-s must be > 0 for the current-direction cells, got "
        f"{self.current_speed_m_s}; e.g. 0.3 (or drop current_direction_rad from --grid.parameters)"
      )


# Stored configs ----------------------------------------------------------------------------------
# Fields that older run folders and policies hold but this version no longer has, with why.
_DROPPED = {
  # the cube's size is read from assets/mjcf/cube.xml (physics/scene.py); every stored value was
  # that file's 0.05. A different size is SimConfig.scene_params.cube_edge_m.
  "EnvConfig": ("cube_half_size_m",),
}
# The gripper-target box of policies exported before EnvConfig had workspace_* fields.
LEGACY_WORKSPACE = {
  "workspace_x": (0.45, 1.05),
  "workspace_y": (-0.5, 0.5),
  "workspace_z_top_m": 0.6,
}


def _upgrade(cls: type, d: dict) -> dict:
  """The one shim for configs stored by older versions (run folders, exported policies)."""
  d = {k: v for k, v in d.items() if k not in _DROPPED.get(cls.__name__, ())}
  if cls is EnvConfig and "workspace_x" not in d:  # stored before the box was configurable
    d.update(LEGACY_WORKSPACE)
  return d


def from_dict(cls: type, d: dict):
  """The config dataclass `cls` rebuilt from its `dataclasses.asdict` form (JSON: lists become
  tuples; nested configs rebuilt; fields missing from `d` keep their defaults)."""
  hints = typing.get_type_hints(cls)
  d = _upgrade(cls, d)
  names = {f.name for f in dataclasses.fields(cls)}
  unknown = set(d) - names
  if unknown:
    raise ValueError(
      f"stored {cls.__name__} has unknown fields {sorted(unknown)}; it was written by another "
      "version of dockgrasp_mjx"
    )
  kwargs = {}
  for name, value in d.items():
    t = hints[name]
    if dataclasses.is_dataclass(t) and isinstance(value, dict):
      value = from_dict(t, value)
    elif isinstance(value, list):
      value = tuple(tuple(v) if isinstance(v, list) else v for v in value)
    kwargs[name] = value
  return cls(**kwargs)


# Settings a resumed run may change (`--resume RUN --max-env-steps N`): its limits only;
# everything that shapes the learning stays as saved.
RESUME_LIMITS = ("max_env_steps", "max_wall_s", "target_success")


def load_file(path) -> TrainConfig:
  """The TrainConfig of a JSON file: a run's config.json or a tune folder's best_config.json
  (the config under "config"), or a bare `dataclasses.asdict(TrainConfig)`."""
  import json
  import pathlib

  path = pathlib.Path(path)
  if not path.is_file():
    raise FileNotFoundError(f"--config {path} does not exist; pass a config.json file")
  try:
    body = json.loads(path.read_text())
    body = body.get("config", body) if isinstance(body, dict) else body
    return from_dict(TrainConfig, body)
  except (ValueError, KeyError, TypeError, AttributeError) as e:
    raise ValueError(f"--config {path} is not a dockgrasp_mjx TrainConfig ({e})") from None


def load_run(run_dir) -> tuple[TrainConfig, SweepConfig | None]:
  """The TrainConfig (and the SweepConfig of a sweep) saved in a run folder's config.json."""
  import json
  import pathlib

  path = pathlib.Path(run_dir) / "config.json"
  if not path.is_file():
    raise FileNotFoundError(f"{run_dir} is not a training run (no config.json); check --resume")
  try:
    body = json.loads(path.read_text())
    cfg = from_dict(TrainConfig, body["config"])
  except (ValueError, KeyError, TypeError) as e:
    raise ValueError(f"{path} is damaged or not a dockgrasp_mjx run config ({e})") from None
  sweep = body.get("sweep")
  return cfg, None if sweep is None else from_dict(SweepConfig, sweep)
