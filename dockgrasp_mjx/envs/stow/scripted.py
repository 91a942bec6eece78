"""A privileged, non-learning stow controller emitting the env's 5-D actions.

Stateless like the grasp task's (envs/grasp/scripted.py), it reads its phase from the state and
re-plans every control step against the moving bin:
  grasp    until the cube is gripped (and whenever it is neither gripped nor in the bin): the
           grasp task's controller (align, descend, close);
  lift     gripped, below the carry height: straight up to `carry_m` above the bin's floor
           (the cube's bottom clears the walls), the hand where it is;
  carry    gripped at the carry height: along an arc about the arm base (`arc_step_rad` of
           azimuth per waypoint; a straight line would fold the arm past its shoulder's limit)
           to above the bin's centre; while gripped the
           gripper turns with its azimuth about the arm base (modulo a quarter turn): over the
           bin the reach maps find the carry height only near that yaw (docs/stow.md);
  lower    gripped above the bin's centre (within `over_xy_m`): down until the cube's bottom is
           `release_m` above the floor;
  release  gripped and low over the bin: open;
  retreat  the cube in the bin and not gripped: open where it is until neither pad touches the
           cube, then up to `clear_m` above it.
Actions are proportional to the remaining error, saturated at |a| = 1.
"""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp

from dockgrasp_mjx.envs.grasp import scripted as grasp_scripted
from dockgrasp_mjx.envs.grasp.env import wrap
from dockgrasp_mjx.envs.stow.env import StowEnv


@dataclasses.dataclass(frozen=True)
class ScriptedConfig:
  """Thresholds of the stow controller (and the grasp controller's, `grasp`)."""

  grasp: grasp_scripted.ScriptedConfig = grasp_scripted.ScriptedConfig()
  carry_m: float = 0.20
  """the cube's centre this far above the bin's floor while carried across, m"""
  carry_tolerance_m: float = 0.03
  """the carry starts once the cube's centre is within this of the carry height, m"""
  over_xy_m: float = 0.015
  """the lowering starts once the cube is this close to above the bin's centre, m"""
  release_m: float = 0.01
  """the cube's bottom this far above the bin's floor when the gripper opens, m"""
  clear_m: float = 0.18
  """retreat height of the grasp centre above the cube's centre, m"""
  arc_step_rad: float = 0.25
  """azimuth of the carry's next waypoint beyond the cube's, rad"""


def arc_waypoint(p_xy, goal_xy, step_rad: float):
  """The next waypoint (2,) from `p_xy` toward `goal_xy` along an arc about the task frame's
  origin (the arm base): `step_rad` further in azimuth with the radius blended in proportion;
  the goal itself once it is within `step_rad`."""
  r, th = jnp.linalg.norm(p_xy), jnp.arctan2(p_xy[1], p_xy[0])
  r_g, th_g = jnp.linalg.norm(goal_xy), jnp.arctan2(goal_xy[1], goal_xy[0])
  dth = wrap(th_g - th, 2 * jnp.pi)
  frac = jnp.clip(step_rad / jnp.maximum(jnp.abs(dth), 1e-6), 0.0, 1.0)
  th1, r1 = th + frac * dth, r + frac * (r_g - r)
  return jnp.stack([r1 * jnp.cos(th1), r1 * jnp.sin(th1)])


def action(env: StowEnv, state, cfg: ScriptedConfig = ScriptedConfig()):
  """(5,) action for one environment's brax State."""
  ecfg = env.cfg
  ps = state.pipeline_state
  m = env.measure(ps.data, ps.scene)
  st = env.stage(m)
  squeezed = jnp.max(ps.data.ctrl[env.scene.finger_act]) < cfg.grasp.squeeze_rad
  gripped = st["grasped"] & squeezed
  p_g, p_c, p_b = m["p_gripper"], m["p_cube"], m["p_bin"]
  half = m["cube_half_m"]
  # Where the grasp centre goes, from where the cube should be (the grasp holds it centred).
  offset = p_g - p_c
  z_carry = p_b[2] + cfg.carry_m
  high = p_c[2] > z_carry - cfg.carry_tolerance_m
  over = jnp.linalg.norm(p_c[:2] - p_b[:2]) < cfg.over_xy_m
  z_release = p_b[2] + half + cfg.release_m
  low = p_c[2] < z_release + 0.005
  cube_target = jnp.where(
    over,
    jnp.concatenate([p_b[:2], z_release[None]]),
    jnp.where(
      high,
      jnp.concatenate([arc_waypoint(p_c[:2], p_b[:2], cfg.arc_step_rad), z_carry[None]]),
      p_c.at[2].set(z_carry),
    ),
  )
  carry_pos = cube_target + offset - p_g
  g_carry = jnp.where(over & low, 1.0, -1.0)
  # After the release: open where it is until neither pad touches the cube, then rise above it.
  touching = m["touch_left"] | m["touch_right"]
  retreat_pos = jnp.zeros(3).at[2].set(jnp.where(touching, 0.0, p_c[2] + cfg.clear_m - p_g[2]))
  dpos = jnp.where(gripped, carry_pos, retreat_pos)
  scale = ecfg.beta * ecfg.step_unit_m
  a_pos = jnp.clip(dpos / scale, -1.0, 1.0)
  # The wrist follows the hand's azimuth about the arm base, in the quarter turn nearest to it.
  az = jnp.arctan2(p_g[1], p_g[0])
  quarter = jnp.round((m["psi_gripper"] - az) / (jnp.pi / 2)) * (jnp.pi / 2)
  yaw_err = wrap(az + quarter - m["psi_gripper"], 2 * jnp.pi)
  a_yaw = jnp.where(gripped, jnp.clip(yaw_err / (ecfg.beta * ecfg.step_unit_rad), -1.0, 1.0), 0.0)
  own = jnp.concatenate([a_pos, a_yaw[None], jnp.where(gripped, g_carry, 1.0)[None]])
  grasping = ~gripped & ~st["placed"]
  return jnp.where(grasping, grasp_scripted.action(env, state, cfg.grasp), own)


def policy(cfg: ScriptedConfig = ScriptedConfig()):
  """The controller as an evaluation policy `(params, env, state) -> action` (params unused)."""
  return lambda params, env, state: action(env, state, cfg)
