"""The batched MJX stepping core: one scene, its waves and hull forcing, `n` physics substeps.

`Sim` builds the `mjx.Model` once, from the scene with SimConfig.scene_params applied
(scene_params.py: support height, cube edge, mass and friction). `reset(key)` and `step(state, ctrl, n_substeps)` are pure and
work for one environment; `jax.vmap` them for a batch. Before every physics substep the hull wrench
(hydro.py, against the wave elevation at `data.time`) is written to the hull's `xfrc_applied`
inside one `lax.scan` over substeps.

Reset draws the episode's waves from `key` (and, with SimConfig.randomize, first its sea state
from fold_in(key, 2); with randomize.mbzirc_fraction, whether the episode has mbzirc waves instead,
and which, from fold_in(key, 3)) and its current from fold_in(key, 1), so the waves of a fixed sea
state are those of the key alone. A current that varies (HullConfig.current_varies or randomize) is
evaluated at `data.time` before every substep; a fixed one is the constant HullParams field.

With scene ranges (randomize.scene_ranges) reset also draws the episode's scene parameters
(`sample_scene`, from fold_in(key, 4)) into SimState.scene, and every step runs on `model(scene)`:
the base mjx.Model with those parameters' fields replaced (scene_params.model_fields on traced
values, so under vmap each environment has its own support height, cube size, mass and
friction). Without them SimState.scene is None and the base model is used as it is.
"""

from __future__ import annotations

import copy
import types

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from flax import struct

from dockgrasp_mjx import config
from dockgrasp_mjx.physics import (
  cpu_lapack,
  hydro,
  precision,
  randomization,
  scene as scene_lib,
  scene_params,
  waves,
)
from dockgrasp_mjx.physics.mjx_import import mjx

cpu_lapack.install()  # before anything is compiled: jaxlib 0.10's batched LAPACK can deadlock


@struct.dataclass
class SimState:
  """Physics state of one environment.

  Attributes:
    data: MJX data.
    wave: wave parameters sampled at reset (all-zero amplitudes in calm water / static scene).
    sea_state: int32 WMO code the waves were drawn for.
    current: the episode's current (speed, base direction, drift).
    scene: the episode's scene parameters, or None when none is drawn (the run's fixed scene).
  """

  data: mjx.Data
  wave: waves.WaveParams
  sea_state: jax.Array
  current: hydro.CurrentParams
  scene: randomization.SceneDraw | None = None


def hull_params(cfg: config.HullConfig, wave_model: str = "mbzirc") -> hydro.HullParams:
  """HullParams with the simulator's hydrodynamics, the configured roll/pitch damping, station
  keeping and current, and the buoyancy points of `wave_model` where the config leaves them
  (HullConfig.samples)."""
  c = cfg.current_speed
  drag = hydro.HullParams().drag_linear
  return hydro.HullParams(
    drag_linear=drag.at[3].set(cfg.roll_pitch_damping).at[4].set(cfg.roll_pitch_damping),
    keep_stiffness=jnp.array(
      [cfg.keep_stiffness_xy, cfg.keep_stiffness_xy, cfg.keep_stiffness_yaw]
    ),
    keep_damping=jnp.array([cfg.keep_damping_xy, cfg.keep_damping_xy, cfg.keep_damping_yaw]),
    current_velocity=jnp.array(
      [c * np.cos(cfg.current_direction_rad), c * np.sin(cfg.current_direction_rad)]
    ),
    n_samples=cfg.samples(wave_model),
  )


def sample_current(
  cfg: config.SimConfig, key: jax.Array, difficulty: jax.Array | None = None
) -> hydro.CurrentParams:
  """The current that `Sim.reset(key, difficulty=difficulty)` draws (from fold_in(key, 1))."""
  return randomization.sample_current(
    cfg.hull, cfg.randomize, jax.random.fold_in(key, 1), difficulty
  )


def sample_waves(cfg: config.WaveConfig, key: jax.Array) -> waves.WaveParams:
  """One environment's wave parameters for the configured model and sea state."""
  return waves.sample(
    key,
    cfg.model,
    cfg.sea_state,
    n_spectral=cfg.n_spectral,
    spectrum=cfg.spectrum,
    mean_direction_rad=cfg.mean_direction_rad,
    random_direction=cfg.random_direction,
    ramp_tau_s=cfg.ramp_tau_s,
  )


def apply_contact_options(m: mujoco.MjModel, solver: config.SolverConfig) -> None:
  """SolverConfig's cone, impratio and gripper-cube pair overrides written into the C model m (in
  place: pass a copy)."""
  if solver.cone is not None:
    m.opt.cone = scene_params.CONE_TYPES[solver.cone]
  if solver.solver is not None:
    m.opt.solver = scene_params.SOLVER_TYPES[solver.solver]
  if solver.impratio is not None:
    m.opt.impratio = solver.impratio
  if solver.warmstart is not None:
    bit = int(mujoco.mjtDisableBit.mjDSBL_WARMSTART)
    m.opt.disableflags = (m.opt.disableflags & ~bit) | (0 if solver.warmstart else bit)
  for name in scene_params.CUBE_GRIPPER_PAIRS:
    i = m.pair(name).id
    if solver.grip_solimp is not None:
      m.pair_solimp[i, :3] = solver.grip_solimp
    if solver.grip_solref is not None:
      m.pair_solref[i] = solver.grip_solref
    if solver.grip_solreffriction is not None:
      m.pair_solreffriction[i] = solver.grip_solreffriction


class Sim:
  """Physics of one scene with waves; see module docstring."""

  def __init__(self, cfg: config.SimConfig = config.SimConfig()):
    cfg.validate()
    self.cfg = cfg
    # The scene with SimConfig.scene_params applied (the loaded scene itself at their defaults).
    self.scene = scene_params.load(cfg.scene, cfg.scene_params)
    m = copy.copy(self.scene.m)
    m.opt.timestep = cfg.sim_dt
    for name in ("iterations", "ls_iterations", "tolerance"):  # None keeps the MJCF's option
      value = getattr(cfg.solver, name)
      if value is not None:
        setattr(m.opt, name, value)
    apply_contact_options(m, cfg.solver)
    self.m = m
    # mjx places on jax.devices()[0] by default: a device of process 0 when several processes run.
    dev = jax.local_devices()[0]
    self.mx = mjx.put_model(m, device=dev, impl="jax")
    self.hull = hull_params(cfg.hull, cfg.waves.model)
    self._varying_current = cfg.hull.current_varies or cfg.randomize.current_max_m_s > 0
    # Arm bodies with gravity compensation: their upward force must not lift the hull (sim.py's
    # compensation wrench below cancels the part MuJoCo maps onto the hull's free joint).
    gc = np.nonzero(m.body_gravcomp > 0)[0]
    self.gc_bodies = gc
    self.gc_force = (
      -np.asarray(m.opt.gravity)[None, :] * (m.body_mass[gc] * m.body_gravcomp[gc])[:, None]
    )
    d = mujoco.MjData(m)
    d.qpos[:] = self.scene.home_qpos
    d.ctrl[:] = scene_lib.home_ctrl(self.scene)
    mujoco.mj_forward(m, d)
    self._data0 = mjx.put_data(m, d, device=dev, impl="jax")
    # Per-episode scene parameters: the MJCF's scene (model_fields' reference) and the run's
    # fixed value of each parameter (the fixed one of those not drawn, a curriculum's centre).
    self._scene_ranges = cfg.randomize.scene_ranges
    if self._scene_ranges:
      self._mjcf = scene_lib.load_scene(cfg.scene)
      self.scene_fixed = {
        "support_offset_m": cfg.scene_params.support_offset_m,
        **scene_params.cube_values(self.scene),
      }

  # ---------------------------------------------------------------------------------------------
  def sample_waves(self, key: jax.Array) -> waves.WaveParams:
    return sample_waves(self.cfg.waves, key)

  def sample_sea(
    self, key: jax.Array, difficulty: jax.Array | None = None
  ) -> tuple[jax.Array, waves.WaveParams]:
    """(int32 WMO code, waves) of one episode: the configured sea state, or one drawn from
    randomize.sea_states (capped by `difficulty`)."""
    w, r = self.cfg.waves, self.cfg.randomize
    if not r.sea_states:
      code, wave = jnp.asarray(w.sea_state, jnp.int32), self.sample_waves(key)
    else:
      idx = randomization.sea_state_index(r, jax.random.fold_in(key, 2), difficulty)
      wave = waves.sample_among(
        key,
        w.model,
        r.sea_states,
        idx,
        n_spectral=w.n_spectral,
        spectrum=w.spectrum,
        mean_direction_rad=w.mean_direction_rad,
        random_direction=w.random_direction,
        ramp_tau_s=w.ramp_tau_s,
      )
      code = jnp.asarray(r.sea_states, jnp.int32)[idx]
    if r.mbzirc_fraction <= 0:
      return code, wave
    # The paper's seas for a share of the episodes: mbzirc code and waves from fold_in(key, 3).
    k_use, k_code, k_wave = jax.random.split(jax.random.fold_in(key, 3), 3)
    codes = waves.valid_codes("mbzirc")
    m_idx = jax.random.randint(k_code, (), 0, len(codes))
    m_wave = waves.pad(
      waves.sample_among(
        k_wave,
        "mbzirc",
        codes,
        m_idx,
        mean_direction_rad=w.mean_direction_rad,
        random_direction=w.random_direction,
        ramp_tau_s=w.ramp_tau_s,
      ),
      w.n_spectral,
    )
    use = jax.random.bernoulli(k_use, r.mbzirc_fraction)
    wave = jax.tree.map(lambda a, b: jnp.where(use, a, b), m_wave, wave)
    return jnp.where(use, jnp.asarray(codes, jnp.int32)[m_idx], code), wave

  def sample_scene(
    self, key: jax.Array, difficulty: jax.Array | None = None
  ) -> randomization.SceneDraw | None:
    """The scene parameters that `reset(key, difficulty=difficulty)` draws (None without scene
    ranges)."""
    if not self._scene_ranges:
      return None
    return randomization.sample_scene(
      self.cfg.randomize, self.scene_fixed, jax.random.fold_in(key, 4), difficulty
    )

  def model(self, scene: randomization.SceneDraw | None = None):
    """The mjx.Model of an episode with the drawn `scene` (None: the base model, self.mx)."""
    if scene is None:
      return self.mx
    fixed = self.cfg.scene_params
    p = {
      name: getattr(scene, name) if name in self._scene_ranges else getattr(fixed, name)
      for name in randomization.SCENE_FIELDS
    }
    fields = scene_params.model_fields(self.mx, self._mjcf, types.SimpleNamespace(**p))
    return scene_params.set_mjx_fields(self.mx, fields)

  @precision.physics
  def reset(
    self,
    key: jax.Array,
    qpos: jax.Array | None = None,
    difficulty: jax.Array | None = None,
    scene: randomization.SceneDraw | None = None,
  ) -> SimState:
    """Home pose (hull at calm equilibrium) or the given qpos, zero velocity, fresh waves and
    current; `difficulty` in [0, 1] caps the randomised sea state, current and scene parameters
    (None: no cap). `scene`: the episode's scene parameters if already drawn (sample_scene(key,
    difficulty)); drawn here when None and the config has scene ranges."""
    if scene is None:
      scene = self.sample_scene(key, difficulty)
    d = self._data0
    if qpos is not None:
      # Kinematics only (positions, frames), not mjx.forward: the first step's forward recomputes
      # everything else from qpos / qvel / ctrl / qacc_warmstart, so episodes are the same to
      # float32 rounding (tests/test_env.py), and a rollout's program loses a whole forward
      # (collision + solver). The contact fields stay those of the home pose, where no pad
      # touches the cube, as at every reset pose.
      d = mjx.kinematics(self.model(scene), d.replace(qpos=qpos))
    code, wave = self.sample_sea(key, difficulty)
    current = sample_current(self.cfg, key, difficulty)
    return SimState(data=d, wave=wave, sea_state=code, current=current, scene=scene)

  # ---------------------------------------------------------------------------------------------
  def hull_xfrc(
    self, d: mjx.Data, wave: waves.WaveParams, current: hydro.CurrentParams | None = None
  ) -> jax.Array:
    """(nbody, 6) xfrc_applied: hydro wrench on the hull, minus the gravcomp side effect.

    `current` is used when the configured current varies (else, or when None, the fixed one)."""
    s = self.scene
    qp = d.qpos[s.hull_qpos : s.hull_qpos + 7]
    qv = d.qvel[s.hull_dof : s.hull_dof + 6]
    hull = self.hull
    if current is not None and self._varying_current:
      hull = hull.replace(current_velocity=hydro.current_velocity(current, d.time))
    wrench = hydro.hull_wrench(hull, wave, qp, qv, d.time)
    lever = d.xipos[self.gc_bodies] - d.xipos[s.hull_body]
    f = jnp.asarray(self.gc_force)
    cancel = -jnp.concatenate([f.sum(0), jnp.cross(lever, f).sum(0)])
    return jnp.zeros((self.m.nbody, 6)).at[s.hull_body].set(wrench + cancel)

  def substep(
    self,
    d: mjx.Data,
    wave: waves.WaveParams,
    current: hydro.CurrentParams | None = None,
    mx=None,
  ) -> mjx.Data:
    """One physics step on `mx` (default: the base model)."""
    if self.scene.floating:
      d = d.replace(xfrc_applied=self.hull_xfrc(d, wave, current))
    return mjx.step(self.mx if mx is None else mx, d)

  @precision.physics
  def step(self, state: SimState, ctrl: jax.Array, n_substeps: int) -> SimState:
    """Sets `ctrl` and advances `n_substeps` physics steps of `sim_dt`."""
    d = state.data.replace(ctrl=ctrl)
    mx = self.model(state.scene)

    def body(d, _):
      return self.substep(d, state.wave, state.current, mx), None

    d, _ = jax.lax.scan(body, d, None, length=n_substeps)
    return state.replace(data=d)
