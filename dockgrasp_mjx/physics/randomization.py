"""Per-episode domain randomisation of the dock scene (config.RandomizationConfig), and the
curriculum's difficulty schedule.

Pure, jittable functions of a PRNG key and an optional traced difficulty d in [0, 1]:
  - the sea state: an index into `sea_states`, drawn with the relative `sea_state_weights` among
    the codes <= min + d * (max - min) of the set (the smallest code is always allowed);
  - the current: speed uniform in [0, d * current_max_m_s] m/s, base direction uniform in
    [0, 2 pi), or the fixed HullConfig current when current randomisation is off; the direction
    drifts as HullConfig.current_direction_drift_rad / _period_s say, phase uniform per episode;
  - the scene parameters (SceneDraw): each with a range (low, high) uniform in
    [c + d (low - c), c + d (high - c)], c its fixed value; the others at their fixed values.
d = None is the full range (no curriculum).
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from dockgrasp_mjx import config
from dockgrasp_mjx.physics import hydro


def _dtype():
  return jnp.result_type(float)


def sea_state_index(
  cfg: config.RandomizationConfig, key: jax.Array, difficulty: jax.Array | None = None
) -> jax.Array:
  """int32 index into cfg.sea_states of one episode's sea state (cfg.sea_states non-empty)."""
  codes = np.asarray(cfg.sea_states, np.float64)
  w = np.asarray(cfg.sea_state_weights or np.ones(codes.size), np.float64)
  logits = jnp.asarray(np.log(w / w.sum()), _dtype())
  if difficulty is not None:
    cap = codes.min() + jnp.clip(difficulty, 0.0, 1.0) * (codes.max() - codes.min())
    logits = jnp.where(jnp.asarray(codes, _dtype()) <= cap + 1e-6, logits, -jnp.inf)
  return jax.random.categorical(key, logits).astype(jnp.int32)


def sample_current(
  hull: config.HullConfig,
  cfg: config.RandomizationConfig,
  key: jax.Array,
  difficulty: jax.Array | None = None,
) -> hydro.CurrentParams:
  """One episode's current (see the module docstring)."""
  dt = _dtype()
  k_speed, k_dir, k_phase = jax.random.split(key, 3)
  if cfg.current_max_m_s > 0:
    vmax = cfg.current_max_m_s
    if difficulty is not None:
      vmax = vmax * jnp.clip(difficulty, 0.0, 1.0)
    speed = jax.random.uniform(k_speed, (), dt) * vmax
    direction = jax.random.uniform(k_dir, (), dt, 0.0, 2 * np.pi)
  else:
    speed = jnp.asarray(hull.current_speed, dt)
    direction = (
      jax.random.uniform(k_dir, (), dt, 0.0, 2 * np.pi)
      if hull.current_random_direction
      else jnp.asarray(hull.current_direction_rad, dt)
    )
  drift = hull.current_direction_drift_rad
  phase = jax.random.uniform(k_phase, (), dt, 0.0, 2 * np.pi) if drift > 0 else jnp.zeros((), dt)
  return hydro.CurrentParams(
    speed_m_s=jnp.asarray(speed, dt),
    direction_rad=direction,
    drift_rad=jnp.asarray(drift, dt),
    omega=jnp.asarray(2 * math.pi / hull.current_direction_period_s, dt),
    phase_rad=phase,
  )


def curriculum_difficulty(
  env_steps: jax.Array, ramp_env_steps: int, start: float = 0.0
) -> jax.Array:
  """Difficulty in [0, 1]: start + (1 - start) * env_steps / ramp_env_steps, capped at 1.

  ramp_env_steps = 0 means no curriculum: always 1.
  """
  if ramp_env_steps <= 0:
    return jnp.ones((), jnp.float32)
  frac = jnp.minimum(jnp.asarray(env_steps, jnp.float32) / float(ramp_env_steps), 1.0)
  return jnp.float32(start) + (1.0 - jnp.float32(start)) * frac


@struct.dataclass
class SceneDraw:
  """One episode's scene parameters (float32 scalars; the fixed value where not drawn).

  Attributes:
    support_offset_m: support (dock top) height above the MJCF's, m.
    cube_edge_m: cube edge, m.
    cube_mass_kg: cube mass, kg.
    cube_friction: cube-gripper sliding friction coefficient.
  """

  support_offset_m: jax.Array
  cube_edge_m: jax.Array
  cube_mass_kg: jax.Array
  cube_friction: jax.Array


SCENE_FIELDS = config.SCENE_PARAMETERS


def sample_scene(
  cfg: config.RandomizationConfig,
  fixed: dict[str, float],
  key: jax.Array,
  difficulty: jax.Array | None = None,
) -> SceneDraw:
  """One episode's SceneDraw: each parameter of cfg.scene_ranges uniform in its range (shrunk
  about its fixed value by `difficulty`, see the module docstring), the others at `fixed`
  (SCENE_FIELDS -> the run's value: its scene_params, else the MJCF's)."""
  dt = _dtype()
  ranges = cfg.scene_ranges
  keys = jax.random.split(key, len(SCENE_FIELDS))
  out = {}
  for name, k in zip(SCENE_FIELDS, keys):
    c = jnp.asarray(fixed[name], dt)
    if name not in ranges:
      out[name] = c
      continue
    lo, hi = (jnp.asarray(x, dt) for x in ranges[name])
    if difficulty is not None:
      d = jnp.clip(difficulty, 0.0, 1.0).astype(dt)
      lo, hi = c + d * (lo - c), c + d * (hi - c)
    out[name] = jax.random.uniform(k, (), dt, lo, hi)
  return SceneDraw(**out)
