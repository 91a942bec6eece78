"""The stow task's staged reward and success, each a pure function of measured quantities.

Stages, each term paid in full once a later stage is reached (so that no stage pays to undo the
one before: releasing the cube in the bin keeps the reach, grasp, lift and carry terms):
  reach    1 - tanh(reach_sharpness * D), D the gripper-cube distance (m)
  grasp    touch_bonus when both pads touch the cube
  lift     lift_bonus when grasped and lifted >= lift_min_m above its rest on the dock
  carry    carry_scale * (1 - tanh(carry_sharpness * H)) while grasped and lifted, H the cube's
           horizontal distance to the bin's centre (m)
  place    place_bonus while the cube is in the bin (inside its walls, resting height)
  release  release_bonus when it is there and the gripper is open and clear of it
  success  success_bonus when, in addition, the cube is at rest in the bin
The grasp stages' thresholds and weights are the grasp task's (config.RewardConfig: reach
sharpness, touch and lift bonuses, the 1 cm lift, the pads' touch margin); the stow stages' are
StowReward's.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp

from dockgrasp_mjx.config import RewardConfig

TERMS = ("reach", "grasp", "lift", "carry", "place", "release", "success")


@dataclasses.dataclass(frozen=True)
class StowReward:
  """The stow stages' weights and thresholds."""

  carry_scale: float = 2.0
  """weight of 1 - tanh(carry_sharpness * H) while the cube is carried"""
  carry_sharpness: float = 3.0
  """1/m inside the carry term's tanh"""
  place_bonus: float = 3.0
  """the cube in the bin"""
  release_bonus: float = 2.0
  """the cube in the bin and the gripper open and clear of it"""
  success_bonus: float = 5.0
  """released, and the cube at rest"""
  inside_margin_m: float = 0.01
  """the cube's centre at least half its edge plus this inside the walls' inner faces, m"""
  resting_m: float = 0.02
  """the cube's centre at most half its edge plus this above the bin's floor, m"""
  open_g: float = 0.0
  """the gripper counts as open at g_state >= this (-1 closed, +1 open)"""
  clear_m: float = 0.10
  """the gripper is clear when no pad touches the cube and the grasp centre is this far from its centre, m"""
  rest_speed_m_s: float = 0.05
  """the cube is at rest when its speed relative to the bin is below this, m/s"""


def in_bin(cfg: StowReward, p_in_bin, half_m, inner_half_m) -> jax.Array:
  """The cube's centre `p_in_bin` (bin frame: origin the floor's centre, m) inside the walls
  and at resting height; `half_m` half the cube's edge, `inner_half_m` the walls' inner half
  width."""
  inside = jnp.all(jnp.abs(p_in_bin[:2]) <= inner_half_m - half_m - cfg.inside_margin_m)
  low = (p_in_bin[2] >= 0.0) & (p_in_bin[2] <= half_m + cfg.resting_m)
  return inside & low


def released(cfg: StowReward, placed, touching, g_state, distance_m) -> jax.Array:
  """Placed, no pad touching the cube, the gripper open and its centre clear of the cube."""
  return placed & ~touching & (g_state >= cfg.open_g) & (distance_m >= cfg.clear_m)


def is_success(cfg: StowReward, placed, touching, g_state, distance_m, speed_m_s) -> jax.Array:
  """The stow task's success: released, and the cube at rest in the bin."""
  return released(cfg, placed, touching, g_state, distance_m) & (speed_m_s < cfg.rest_speed_m_s)


def terms(
  grasp: RewardConfig,
  cfg: StowReward,
  distance_m,
  both_touch,
  lift_m,
  bin_distance_m,
  placed,
  release,
  success,
) -> dict[str, jax.Array]:
  """All named terms (scaled). `both_touch`: both pads touch the cube; `lift_m`: its lift above
  its rest on the dock; `bin_distance_m`: its horizontal distance to the bin's centre;
  `placed`, `release`, `success`: in_bin, released and is_success."""
  f = lambda b: jnp.asarray(b, jnp.float32)
  carried = both_touch & (lift_m >= grasp.lift_min_m)
  reach = grasp.reach_scale * (1.0 - jnp.tanh(grasp.reach_sharpness * distance_m))
  carry = cfg.carry_scale * (1.0 - jnp.tanh(cfg.carry_sharpness * bin_distance_m))
  return {
    "reach": jnp.where(placed, grasp.reach_scale, reach),
    "grasp": grasp.touch_bonus * f(both_touch | placed),
    "lift": grasp.lift_bonus * f(carried | placed),
    "carry": jnp.where(placed, cfg.carry_scale, jnp.where(carried, carry, 0.0)),
    "place": cfg.place_bonus * f(placed),
    "release": cfg.release_bonus * f(release),
    "success": cfg.success_bonus * f(success),
  }


def total(named: dict[str, jax.Array]) -> jax.Array:
  return sum(named[k] for k in TERMS)
