"""Reward terms of the paper (seed §3.3), each a pure function; `total` scales and sums them.

Terms (RewardConfig holds every threshold and weight):
  reach     1 - tanh(1.66 D), D the gripper-cube distance (m)
  orient    1 - tanh|psi_cube - psi_gripper| (rad)
  touch     +0.5 when both fingers touch the cube
  lift      +2 when both touch and the cube is lifted >= 1 cm
  success   +5 when both touch and the cube is lifted >= 20 cm
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from dockgrasp_mjx.config import RewardConfig

TERMS = ("reach", "orient", "touch", "lift", "success")


def reach(cfg: RewardConfig, distance_m: jax.Array) -> jax.Array:
  return cfg.reach_scale * (1.0 - jnp.tanh(cfg.reach_sharpness * distance_m))


def orient(cfg: RewardConfig, psi_cube: jax.Array, psi_gripper: jax.Array) -> jax.Array:
  return cfg.orient_scale * (1.0 - jnp.tanh(jnp.abs(psi_cube - psi_gripper)))


def grasped(touch_left: jax.Array, touch_right: jax.Array) -> jax.Array:
  """Both finger pads touch the cube."""
  return jnp.logical_and(touch_left, touch_right)


def touch(cfg: RewardConfig, both_touch: jax.Array) -> jax.Array:
  return cfg.touch_bonus * both_touch.astype(jnp.float32)


def lift(cfg: RewardConfig, both_touch: jax.Array, lift_m: jax.Array) -> jax.Array:
  return cfg.lift_bonus * jnp.logical_and(both_touch, lift_m >= cfg.lift_min_m).astype(jnp.float32)


def is_success(cfg: RewardConfig, both_touch: jax.Array, lift_m: jax.Array) -> jax.Array:
  """The task's success: grasped and lifted >= success_lift_m."""
  return jnp.logical_and(both_touch, lift_m >= cfg.success_lift_m)


def success(cfg: RewardConfig, both_touch: jax.Array, lift_m: jax.Array) -> jax.Array:
  return cfg.success_bonus * is_success(cfg, both_touch, lift_m).astype(jnp.float32)


def terms(
  cfg: RewardConfig, distance_m, psi_cube, psi_gripper, touch_left, touch_right, lift_m
) -> dict[str, jax.Array]:
  """All named terms (already scaled)."""
  both = grasped(touch_left, touch_right)
  return {
    "reach": reach(cfg, distance_m),
    "orient": orient(cfg, psi_cube, psi_gripper),
    "touch": touch(cfg, both),
    "lift": lift(cfg, both, lift_m),
    "success": success(cfg, both, lift_m),
  }


def total(named: dict[str, jax.Array]) -> jax.Array:
  return sum(named[k] for k in TERMS)
