"""Sea-motion report: how much the waves move the hull and the arm base, arm held at home.

One jitted `lax.scan` records the whole episode of a batch of environments per sea state (no
per-step host transfers); statistics are computed afterwards in numpy over t >= skip_s, after the
waves' ramp-in, and averaged over the environments.
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np

from dockgrasp_mjx import config
from dockgrasp_mjx.physics import scene as scene_lib, sim as sim_lib, waves

# JSON keys of one sea state's row, with units (documented in README.md).
KEYS = (
  "sea_state",
  "wave_model",
  "seconds",
  "envs",
  "buoyancy_samples",
  "wave_p2p_m",
  "wave_4std_m",
  "heave_std_m",
  "heave_p2p_m",
  "roll_std_deg",
  "roll_p2p_deg",
  "pitch_std_deg",
  "pitch_p2p_deg",
  "arm_base_p2p_m",
  "arm_base_p2p_xyz_m",
)


@dataclasses.dataclass(frozen=True)
class Record:
  """Time series of a batch, sampled every control period.

  Attributes:
    t: (T,) time, s.
    eta: (B, T) wave elevation at the hull origin's xy, m.
    hull_qpos: (B, T, 7) hull free-joint position.
    arm_base: (B, T, 3) arm-base world position, m.
  """

  t: np.ndarray
  eta: np.ndarray
  hull_qpos: np.ndarray
  arm_base: np.ndarray


def record(
  cfg: config.SimConfig, seconds: float, envs: int, key: jax.Array, sample_dt: float = 0.1
) -> Record:
  """Simulates `envs` dock environments for `seconds` with the arm held at its home pose."""
  sim = sim_lib.Sim(cfg)
  s = sim.scene
  n_sub = max(1, int(round(sample_dt / cfg.sim_dt)))
  n_steps = int(round(seconds / (n_sub * cfg.sim_dt)))
  ctrl = jnp.asarray(scene_lib.home_ctrl(s))

  def episode(k):
    state = sim.reset(k)

    def body(state, _):
      state = sim.step(state, ctrl, n_sub)
      d = state.data
      hq = d.qpos[s.hull_qpos : s.hull_qpos + 7]
      eta = waves.elevation(state.wave, hq[:2], d.time)
      return state, (d.time, eta, hq, d.xpos[s.arm_base_body])

    _, out = jax.lax.scan(body, state, None, length=n_steps)
    return out

  t, eta, hq, base = jax.jit(jax.vmap(episode))(jax.random.split(key, envs))
  return Record(np.asarray(t[0]), np.asarray(eta), np.asarray(hq), np.asarray(base))


def roll_pitch(quat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
  """Roll and pitch (rad) of (..., 4) quaternions (w, x, y, z), R = Rz Ry Rx."""
  w, x, y, z = np.moveaxis(quat, -1, 0)
  roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
  pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1, 1))
  return roll, pitch


def summarize(rec: Record, skip_s: float) -> dict:
  """Motion statistics over t >= skip_s, averaged over environments."""
  sel = rec.t >= skip_s - 1e-9
  if sel.sum() < 2:
    raise ValueError(f"record too short: {rec.t[-1]:.1f} s leaves no samples after skip_s={skip_s}")
  eta = rec.eta[:, sel]
  z = rec.hull_qpos[:, sel, 2]
  roll, pitch = roll_pitch(rec.hull_qpos[:, sel, 3:7])
  base = rec.arm_base[:, sel]
  base_ptp = np.ptp(base, axis=1)  # (B, 3)
  mean = lambda a: float(np.mean(a))
  return {
    "wave_p2p_m": mean(np.ptp(eta, axis=1)),
    "wave_4std_m": mean(4 * np.std(eta, axis=1)),
    "heave_std_m": mean(np.std(z, axis=1)),
    "heave_p2p_m": mean(np.ptp(z, axis=1)),
    "roll_std_deg": mean(np.degrees(np.std(roll, axis=1))),
    "roll_p2p_deg": mean(np.degrees(np.ptp(roll, axis=1))),
    "pitch_std_deg": mean(np.degrees(np.std(pitch, axis=1))),
    "pitch_p2p_deg": mean(np.degrees(np.ptp(pitch, axis=1))),
    "arm_base_p2p_m": mean(np.linalg.norm(base_ptp, axis=-1)),
    "arm_base_p2p_xyz_m": [float(v) for v in base_ptp.mean(0)],
  }


def check_args(sea_states, wave_model: str, seconds: float, envs: int, skip_s: float = 10.0):
  """ValueError (one line naming the flag) for arguments `report` cannot run with."""
  if envs <= 0:
    raise ValueError(f"--envs must be >= 1, got {envs}")
  if not (math.isfinite(seconds) and seconds > skip_s):
    raise ValueError(
      f"--seconds {seconds} must exceed the ramp-in skip ({skip_s} s); use e.g. --seconds 60"
    )
  for ss in sea_states:
    waves.validate(wave_model, ss)


def report(
  sea_states,
  wave_model: str,
  seconds: float,
  envs: int,
  seed: int = 0,
  skip_s: float = 10.0,
  sim_dt: float = 0.005,
  progress=None,
  base: config.SimConfig = config.SimConfig(scene="dock"),
) -> list[dict]:
  """One row (dict with KEYS) per sea state: `base` (its waves, hull and solver; the dock scene,
  no randomisation) at each sea state of `wave_model`, physics substep `sim_dt`."""
  check_args(sea_states, wave_model, seconds, envs, skip_s)
  rows = []
  key = jax.random.PRNGKey(seed)
  for ss in sea_states:
    cfg = dataclasses.replace(
      base,
      scene="dock",
      sim_dt=sim_dt,
      waves=dataclasses.replace(base.waves, model=wave_model, sea_state=ss),
      randomize=config.RandomizationConfig(),
    )
    cfg.validate()
    key, sub = jax.random.split(key)
    rec = record(cfg, seconds, envs, sub)
    row = {
      "sea_state": ss,
      "wave_model": wave_model,
      "seconds": seconds,
      "envs": envs,
      "buoyancy_samples": cfg.hull.samples(cfg.waves.model),
    }
    row.update(summarize(rec, skip_s))
    rows.append(row)
    if progress is not None:
      progress(row)
  return rows
