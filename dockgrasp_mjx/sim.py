"""The batched MJX stepping core: one scene, its waves and hull forcing, `n` physics substeps.

`Sim` builds the `mjx.Model` once. `reset(key)` and `step(state, ctrl, n_substeps)` are pure and
work for one environment; `jax.vmap` them for a batch. Before every physics substep the hull wrench
(hydro.py, against the wave elevation at `data.time`) is written to the hull's `xfrc_applied`
inside one `lax.scan` over substeps.
"""

from __future__ import annotations

import copy

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from flax import struct
from mujoco import mjx

from dockgrasp_mjx import config, hydro, scene as scene_lib, waves


@struct.dataclass
class SimState:
  """Physics state of one environment.

  Attributes:
    data: MJX data.
    wave: wave parameters sampled at reset (all-zero amplitudes in calm water / static scene).
  """

  data: mjx.Data
  wave: waves.WaveParams


def hull_params(cfg: config.HullConfig) -> hydro.HullParams:
  """HullParams with the simulator's hydrodynamics, the configured roll/pitch damping, station
  keeping and current."""
  c = cfg.current_speed
  drag = hydro.HullParams().drag_linear
  return hydro.HullParams(
      drag_linear=drag.at[3].set(cfg.roll_pitch_damping).at[4].set(cfg.roll_pitch_damping),
      keep_stiffness=jnp.array([cfg.keep_stiffness_xy, cfg.keep_stiffness_xy, cfg.keep_stiffness_yaw]),
      keep_damping=jnp.array([cfg.keep_damping_xy, cfg.keep_damping_xy, cfg.keep_damping_yaw]),
      current_velocity=jnp.array([c * np.cos(cfg.current_direction_rad),
                                  c * np.sin(cfg.current_direction_rad)]),
  )


def sample_waves(cfg: config.WaveConfig, key: jax.Array) -> waves.WaveParams:
  """One environment's wave parameters for the configured model and sea state."""
  return waves.sample(key, cfg.model, cfg.sea_state, n_spectral=cfg.n_spectral,
                      spectrum=cfg.spectrum, random_direction=cfg.random_direction,
                      ramp_tau_s=cfg.ramp_tau_s)


class Sim:
  """Physics of one scene with waves; see module docstring."""

  def __init__(self, cfg: config.SimConfig = config.SimConfig()):
    cfg.validate()
    self.cfg = cfg
    self.scene = scene_lib.load_scene(cfg.scene)
    m = copy.copy(self.scene.m)
    m.opt.timestep = cfg.sim_dt
    self.m = m
    self.mx = mjx.put_model(m, impl="jax")
    self.hull = hull_params(cfg.hull)
    # Arm bodies with gravity compensation: their upward force must not lift the hull (sim.py's
    # compensation wrench below cancels the part MuJoCo maps onto the hull's free joint).
    gc = np.nonzero(m.body_gravcomp > 0)[0]
    self._gc_bodies = gc
    self._gc_force = (-np.asarray(m.opt.gravity)[None, :] * (m.body_mass[gc] * m.body_gravcomp[gc])[:, None])
    d = mujoco.MjData(m)
    d.qpos[:] = self.scene.home_qpos
    d.ctrl[:] = scene_lib.home_ctrl(self.scene)
    mujoco.mj_forward(m, d)
    self._data0 = mjx.put_data(m, d, impl="jax")

  # ---------------------------------------------------------------------------------------------
  def sample_waves(self, key: jax.Array) -> waves.WaveParams:
    return sample_waves(self.cfg.waves, key)

  def reset(self, key: jax.Array, qpos: jax.Array | None = None) -> SimState:
    """Home pose (hull at calm equilibrium) or the given qpos, zero velocity, fresh waves."""
    d = self._data0
    if qpos is not None:
      d = mjx.forward(self.mx, d.replace(qpos=qpos))
    return SimState(data=d, wave=self.sample_waves(key))

  # ---------------------------------------------------------------------------------------------
  def hull_xfrc(self, d: mjx.Data, wave: waves.WaveParams) -> jax.Array:
    """(nbody, 6) xfrc_applied: hydro wrench on the hull, minus the gravcomp side effect."""
    s = self.scene
    qp = d.qpos[s.hull_qpos:s.hull_qpos + 7]
    qv = d.qvel[s.hull_dof:s.hull_dof + 6]
    wrench = hydro.hull_wrench(self.hull, wave, qp, qv, d.time)
    lever = d.xipos[self._gc_bodies] - d.xipos[s.hull_body]
    f = jnp.asarray(self._gc_force)
    cancel = -jnp.concatenate([f.sum(0), jnp.cross(lever, f).sum(0)])
    return jnp.zeros((self.m.nbody, 6)).at[s.hull_body].set(wrench + cancel)

  def substep(self, d: mjx.Data, wave: waves.WaveParams) -> mjx.Data:
    if self.scene.floating:
      d = d.replace(xfrc_applied=self.hull_xfrc(d, wave))
    return mjx.step(self.mx, d)

  def step(self, state: SimState, ctrl: jax.Array, n_substeps: int) -> SimState:
    """Sets `ctrl` and advances `n_substeps` physics steps of `sim_dt`."""
    d = state.data.replace(ctrl=ctrl)

    def body(d, _):
      return self.substep(d, state.wave), None

    d, _ = jax.lax.scan(body, d, None, length=n_substeps)
    return state.replace(data=d)
