"""A privileged, non-learning top-grasp controller emitting the env's 5-D actions.

Stateless: the phase is read from the current state (task frame, true cube pose), so it re-plans
every control step and follows a moving base:
  align    hover `hover_m` above the cube, turn the gripper to the cube's yaw (mod pi/2), open to
           `open_rad` (wider for a cube too large for it: `opening_rad`);
  descend  once aligned, go down to the cube's centre height;
  close    once low and still aligned, close (g = -1);
  lift     once both pads touch and the finger targets have closed below `squeeze_rad`, go up.
Actions are proportional to the remaining error, saturated at |a| = 1.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from dockgrasp_mjx.envs.grasp.env import DockGraspEnv, wrap
from dockgrasp_mjx.physics import kinematics, scene_params


@dataclasses.dataclass(frozen=True)
class ScriptedConfig:
  """Thresholds of the scripted controller."""

  hover_m: float = 0.10
  """hover height of the grasp centre above the cube centre while aligning, m"""
  align_xy_m: float = 0.008
  """horizontal alignment needed before descending, m"""
  align_yaw_rad: float = 0.06
  """yaw alignment needed before descending, rad"""
  low_m: float = 0.012
  """the gripper is low enough to close when within this of the cube centre height, m"""
  keep_xy_m: float = 0.025
  """alignment kept while closing (looser: the closing pads may nudge the cube), m"""
  open_rad: float = 0.5
  """finger opening while approaching, rad (pads 0.13 m apart, free width, for the 0.10 m cube)"""
  open_clearance_m: float = 0.025
  """least free width between the approaching pads beyond the cube's edge, m: a larger cube (SimConfig.scene_params.cube_edge_m) opens the fingers wider than open_rad"""
  squeeze_rad: float = 0.12
  """a touched cube counts as gripped once the finger servo targets are below this, rad"""
  lift_m: float = 0.38
  """lift target above the cube's rest height, m (margin over 0.20 m for the hull's heave)"""


def opening_rad(env: DockGraspEnv, cfg: ScriptedConfig = ScriptedConfig()) -> float:
  """The approach's finger angle, rad: cfg.open_rad, or the smallest angle whose pads leave
  cfg.open_clearance_m around the env's cube where open_rad's do not (from the model). With a
  cube edge drawn per episode, around the largest edge the env can draw (env.cube_edge_max_m);
  `action` opens around each episode's own edge (episode_opening_rad)."""
  s = env.scene
  need = env.cube_edge_max_m + cfg.open_clearance_m
  if scene_params.finger_gap_m(s, cfg.open_rad) >= need:
    return cfg.open_rad
  return scene_params.opening_for(s, need)


# Finger angles of the table that episode_opening_rad interpolates (the pad gap is monotone in it).
_TABLE_ANGLES = np.linspace(0.0, kinematics.FINGER_OPEN_RAD, 129)


def episode_opening_rad(env: DockGraspEnv, edge_m: jax.Array, cfg: ScriptedConfig) -> jax.Array:
  """opening_rad for an episode's cube edge `edge_m` (traced): the pad gap interpolated over a
  table of finger angles (within 1/128 of the open angle of opening_for's bisection)."""
  gaps = np.array([scene_params.finger_gap_m(env.scene, q) for q in _TABLE_ANGLES])
  need = edge_m + cfg.open_clearance_m
  return jnp.maximum(cfg.open_rad, jnp.interp(need, gaps, _TABLE_ANGLES))


def action(
  env: DockGraspEnv, state, cfg: ScriptedConfig = ScriptedConfig(), wait=None
) -> jax.Array:
  """(5,) action for one environment's brax State. `wait` (a traced bool, optional): while true
  and the cube is not yet gripped, hold the approach (aligned and open at `hover_m` above the
  cube) instead of descending or closing (the oracle's timing)."""
  ecfg = env.cfg
  scene = state.pipeline_state.scene  # the episode's drawn scene parameters (or None)
  m = env.measure(state.pipeline_state.data, scene)
  p_g, p_c = m["p_gripper"], m["p_cube"]
  err = p_c - p_g
  horiz = jnp.linalg.norm(err[:2])
  yaw_err = wrap(m["psi_cube"] - m["psi_gripper"], jnp.pi / 2)
  both = jnp.logical_and(m["touch_left"], m["touch_right"])
  d = state.pipeline_state.data
  squeezed = jnp.max(d.ctrl[env.scene.finger_act]) < cfg.squeeze_rad
  gripped = both & squeezed
  aligned = (horiz < cfg.align_xy_m) & (jnp.abs(yaw_err) < cfg.align_yaw_rad)
  low = p_g[2] < p_c[2] + cfg.low_m
  closing = low & (horiz < cfg.keep_xy_m) & (m["g_state"] < 0.9)
  if wait is not None:
    aligned, closing = aligned & ~wait, closing & ~wait

  q_open = (
    opening_rad(env, cfg) if scene is None else episode_opening_rad(env, scene.cube_edge_m, cfg)
  )
  g_open = 2.0 * q_open / kinematics.FINGER_OPEN_RAD - 1.0
  rest_z = env.rest_z(scene)
  z_target = jnp.where(
    gripped, rest_z + cfg.lift_m, jnp.where(aligned | closing, p_c[2], p_c[2] + cfg.hover_m)
  )
  xy_target = p_c[:2]
  g = jnp.where(gripped | closing, -1.0, g_open)
  dpos = jnp.concatenate([xy_target - p_g[:2], (z_target - p_g[2])[None]])
  # While the gripper is below hover height and not aligned, rise before moving sideways.
  too_low = (~aligned) & (~closing) & (~gripped) & (p_g[2] < p_c[2] + 0.5 * cfg.hover_m)
  dpos = jnp.where(too_low, jnp.array([0.0, 0.0, 1.0]) * (p_c[2] + cfg.hover_m - p_g[2]), dpos)
  a_pos = jnp.clip(dpos / (ecfg.beta * ecfg.step_unit_m), -1.0, 1.0)
  a_yaw = jnp.clip(yaw_err / (ecfg.beta * ecfg.step_unit_rad), -1.0, 1.0)
  a_yaw = jnp.where(gripped | closing, 0.0, a_yaw)
  return jnp.concatenate([a_pos, a_yaw[None], g[None]])


def policy(cfg: ScriptedConfig = ScriptedConfig()):
  """The controller as an evaluation policy `(params, env, state) -> action` (params unused)."""
  return lambda params, env, state: action(env, state, cfg)
