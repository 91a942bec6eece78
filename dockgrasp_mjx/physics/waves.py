"""Sea-surface elevation models for the wave-driven USV.

Three wave models, all linear superpositions of long-crested sinusoids
(Airy waves, deep water, no horizontal Gerstner displacement):

`"mbzirc"`
    The MBZIRC maritime simulator's own `PMS` wavefield
    (`Wavefield.cc` `RecalculatePms` / `ComputeDepthSimply`, see
    `shared/reference/mbzirc_model.md` section 5): three components sampled
    from a Pierson-Moskowitz spectrum at period 5 s, scale 1.1, spread
    +-0.4 rad, with the sea-state gains of `set_sea_state.py` (codes 0, 1, 2
    -> gain 0.0, 0.3, 0.5).  Reproduced exactly, including the simulator's
    `k = omega^2 / 9.8`.
`"regular"`
    One sinusoid of period 5 s.  Its amplitude is the *upper* wave-height
    limit of the WMO code (0 / 0.1 / 0.5 / 1.25 / 2.5 / 4 / 6 m for codes
    0..6).  This follows the paper's text ("amplitude 0.1 m / 0.5 m for sea
    states 1/2") literally: the number is used as the amplitude `A` of
    `A cos(...)`, so the crest-to-trough height is `2 A`, i.e. twice the
    WMO limit.  (The simulator itself never sets these amplitudes; they match
    the WMO limits of codes 1 and 2.)
`"spectral"`
    A random short-crested sea: significant height drawn from the WMO code's
    range, a Pierson-Moskowitz or JONSWAP frequency spectrum with a
    fully-developed-sea peak frequency, `cos^2s` directional spreading and
    random phases.

Everything here is a pure function.  `sample` and `elevation` are
jittable and vmappable; the model name, the sea-state code and all options
are static Python values, only the PRNG key (and, for `elevation`, the
parameters, points and times) are traced; `sample_among` picks the code
from a static list with a traced index (per-episode sea-state randomisation).

Units: metres, seconds, radians; angular frequencies in rad/s, wavenumbers in
rad/m ("1/m").  Directions are propagation directions in the world xy plane,
measured counter-clockwise from +x.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from dockgrasp_mjx.sea_states import (  # the catalogue: re-exported as waves.*
  MBZIRC_ANGLE_RAD,
  MBZIRC_GAINS,
  MBZIRC_NUMBER,
  MBZIRC_PERIOD_S,
  MBZIRC_SCALE,
  REGULAR_AMPLITUDE_M,
  REGULAR_PERIOD_S,
  SEA_STATES,
  SPECTRA,
  SPECTRAL_MIN_COMPONENTS,
  WAVE_MODELS,
  SeaState,
  check_n_spectral,
  format_codes,
  num_components,
  valid_codes,
  validate,
)

__all__ = [
  "G",
  "G_MBZIRC_DISPERSION",
  "SeaState",
  "SEA_STATES",
  "WAVE_MODELS",
  "MBZIRC_GAINS",
  "REGULAR_AMPLITUDE_M",
  "REGULAR_PERIOD_S",
  "SPECTRAL_MIN_COMPONENTS",
  "SPECTRA",
  "WaveParams",
  "validate",
  "valid_codes",
  "num_components",
  "mbzirc_components",
  "pm_peak_omega",
  "sample",
  "sample_among",
  "pad",
  "elevation",
  "significant_height",
]

G = 9.81
"""Gravitational acceleration used everywhere except the MBZIRC dispersion (m/s^2)."""

G_MBZIRC_DISPERSION = 9.8
"""The simulator's `ComputeDepthSimply` deep-water dispersion `k = omega^2 / 9.8` (m/s^2)."""

PM_ALPHA = 0.0081
"""Phillips constant of the Pierson-Moskowitz spectrum (dimensionless)."""

# Spectral model: frequency band relative to the peak, and the Hs floor used
# only for the peak frequency (keeps omega_p finite at Hs -> 0).
SPECTRAL_BAND = (0.5, 3.0)
"""The `spectral` model's frequency band, (lowest, highest) omega / omega_p (dimensionless)."""
_HS_FREQ_FLOOR_M = 1e-3
_JONSWAP_SIGMA = (0.07, 0.09)  # omega <= omega_p, omega > omega_p


# Parameters pytree --------------------------------------------------------------------------------
@struct.dataclass
class WaveParams:
  """Parameters of a sum of `n` long-crested sinusoidal wave components.

  Elevation: `eta(x, y, t) = ramp(t) * sum_i amplitude_i * cos(
  wavenumber_i * (cos(direction_i) x + sin(direction_i) y) - omega_i t +
  phase_i)` with `ramp(t) = 1 - exp(-t / ramp_tau_s)`.

  A JAX pytree (all fields are leaves), so a batch of environments is a
  `WaveParams` with a leading batch axis on every field (e.g. from
  `jax.vmap(sample)`).

  Attributes:
      amplitude: (n,) component amplitudes, m.
      omega: (n,) angular frequencies, rad/s.
      wavenumber: (n,) wavenumbers, rad/m.
      direction: (n,) propagation directions in the world xy plane,
          counter-clockwise from +x, rad.
      phase: (n,) phase offsets, rad.
      ramp_tau_s: scalar time constant of the start-up ramp, s; the
          elevation is multiplied by `1 - exp(-t / ramp_tau_s)`
          (`t` clipped at 0).  `ramp_tau_s <= 0` means no ramp.
  """

  amplitude: jax.Array
  omega: jax.Array
  wavenumber: jax.Array
  direction: jax.Array
  phase: jax.Array
  ramp_tau_s: jax.Array


# MBZIRC PMS components (exact reproduction of the simulator) --------------------------------------
def mbzirc_components(
  gain: float,
  period_s: float = MBZIRC_PERIOD_S,
  scale: float = MBZIRC_SCALE,
  number: int = MBZIRC_NUMBER,
  angle_rad: float = MBZIRC_ANGLE_RAD,
  mean_direction_rad: float = 0.0,
):
  """The simulator's `PMS` wave components (`Wavefield.cc` `RecalculatePms`).

  For component `i = 0..number-1` with `n = i - 1`:
  `omega_p = 2 pi / period_s`; `omega_i = omega_p * scale**n`;
  `S(w) = 0.0081 * 9.81**2 / w**5 * exp(-1.25 * (omega_p / w)**4)`;
  `dw = [omega_p (1 - 1/s), omega_p (s - 1/s) / 2, omega_p (s - 1)][i]`;
  `a_i = gain * sqrt(2 S(omega_i) dw_i)`; `k_i = omega_i**2 / 9.8`;
  `direction_i = mean_direction_rad + n * angle_rad`.  Phases are 0 in
  the simulator.

  Args:
      gain: PMS gain (dimensionless); 0.3 / 0.5 for WMO codes 1 / 2.
      period_s: peak period `T`, s.
      scale: frequency ratio `s` between neighbouring components (> 1).
      number: number of components, 1..3 (the simulator's spacing vector
          has three entries).
      angle_rad: direction step between neighbouring components, rad.
      mean_direction_rad: direction of the middle component, rad from +x.

  Returns:
      NumPy float64 arrays `(amplitude [m], omega [rad/s],
      wavenumber [rad/m], direction [rad])`, each of shape `(number,)`.
  """
  if not 1 <= int(number) <= 3:
    raise ValueError(f"number must be 1, 2 or 3 (the simulator's limit), got {number!r}")
  if not scale > 1.0:
    raise ValueError(f"scale must be > 1, got {scale!r}")
  if not period_s > 0.0:
    raise ValueError(f"period_s must be > 0, got {period_s!r}")
  s = float(scale)
  omega_p = 2.0 * np.pi / float(period_s)
  n = np.arange(int(number), dtype=np.float64) - 1.0
  omega = omega_p * s**n
  spectrum = PM_ALPHA * G**2 / omega**5 * np.exp(-1.25 * (omega_p / omega) ** 4)
  spacing = np.array(
    [omega_p * (1.0 - 1.0 / s), omega_p * (s - 1.0 / s) / 2.0, omega_p * (s - 1.0)]
  )[: int(number)]
  amplitude = float(gain) * np.sqrt(2.0 * spectrum * spacing)
  wavenumber = omega**2 / G_MBZIRC_DISPERSION
  direction = float(mean_direction_rad) + n * float(angle_rad)
  return amplitude, omega, wavenumber, direction


# Sampling -----------------------------------------------------------------------------------------
def pm_peak_omega(hs_m):
  """Peak angular frequency (rad/s) of a fully developed Pierson-Moskowitz sea.

  From `Hs = 0.21 U^2 / g` and `omega_p = 0.877 g / U` (`U`: wind
  speed at 19.5 m, m/s): `omega_p = 0.877 * sqrt(0.21 g / Hs)`, so
  `Tp ~ 5 s` at `Hs = 1 m`.  `Hs` (m) is floored at 1 mm so the
  result stays finite (Hs = 0 gives the 1 mm value).  Works on floats,
  NumPy and JAX arrays.
  """
  xp = jnp if isinstance(hs_m, jax.Array) else np
  hs = xp.maximum(hs_m, _HS_FREQ_FLOOR_M)
  return 0.877 * xp.sqrt(0.21 * G / hs)


def _dtype():
  return jnp.result_type(float)


def _uniform_mean_direction(key, random_direction: bool, mean_direction_rad: float):
  if random_direction:
    return jax.random.uniform(key, (), _dtype(), 0.0, 2.0 * np.pi)
  return jnp.asarray(mean_direction_rad, _dtype())


def _sample_mbzirc(key, sea_state, mean_direction_rad, random_direction, time_offset_max_s):
  k_t0, k_dir = jax.random.split(key)
  amp, omega, wavenumber, offsets = mbzirc_components(MBZIRC_GAINS[sea_state])
  dt = _dtype()
  omega = jnp.asarray(omega, dt)
  t0 = jax.random.uniform(k_t0, (), dt, 0.0, time_offset_max_s)
  # eta(t + t0) with the simulator's zero phases == phase -omega t0.
  phase = jnp.mod(-omega * t0, 2.0 * np.pi)
  mean = _uniform_mean_direction(k_dir, random_direction, mean_direction_rad)
  return (
    jnp.asarray(amp, dt),
    omega,
    jnp.asarray(wavenumber, dt),
    mean + jnp.asarray(offsets, dt),
    phase,
  )


def _sample_regular(key, sea_state, mean_direction_rad, random_direction):
  k_phase, k_dir = jax.random.split(key)
  dt = _dtype()
  omega = 2.0 * np.pi / REGULAR_PERIOD_S
  phase = jax.random.uniform(k_phase, (1,), dt, 0.0, 2.0 * np.pi)
  mean = _uniform_mean_direction(k_dir, random_direction, mean_direction_rad)
  return (
    jnp.full((1,), REGULAR_AMPLITUDE_M[sea_state], dt),
    jnp.full((1,), omega, dt),
    jnp.full((1,), omega**2 / G, dt),
    jnp.reshape(mean, (1,)),
    phase,
  )


_SPREAD_GRID = 4097  # points of the inverse-CDF table of the spreading
_SPREAD_TAIL = 1e-12  # density (relative to the peak) where the table is cut off


def _spreading_table(spreading_s: float):
  """Static inverse-CDF table of `|theta|` for `D(theta) ∝ cos^{2s}(theta / 2)`.

  NumPy float64, computed at trace time from the static `s`: the grid
  spans `[0, theta_max]` where the density has fallen to 1e-12 of its
  peak (`pi` for small `s`), so its spacing (< 1e-3 rad) shrinks with
  the spread.  Returns `(cdf, theta)`, both of shape (4097,).
  """
  s = float(spreading_s)
  if s > 0.0:
    c = math.exp(math.log(_SPREAD_TAIL) / (2.0 * s))  # cos(theta_max / 2)
    theta_max = min(math.pi, 2.0 * math.acos(min(c, 1.0)))
  else:
    theta_max = math.pi
  theta = np.linspace(0.0, theta_max, _SPREAD_GRID)
  pdf = np.cos(theta / 2.0) ** (2.0 * s)
  cdf = np.concatenate([[0.0], np.cumsum(0.5 * (pdf[1:] + pdf[:-1]) * np.diff(theta))])
  return cdf / cdf[-1], theta


def _spreading_offsets(key, n, spreading_s):
  """`n` direction offsets (rad, in [-pi, pi]) with density `∝ cos^{2s}(theta / 2)`.

  Rejection-free: `|theta|` by inverting a static CDF table
  (`_spreading_table`) at a uniform draw, with a random sign.
  (`s = 0` gives a uniform direction.)
  """
  k_u, k_sign = jax.random.split(key)
  dt = _dtype()
  cdf, theta = _spreading_table(spreading_s)
  u = jax.random.uniform(k_u, (n,), dt)
  mag = jnp.interp(u, jnp.asarray(cdf, dt), jnp.asarray(theta, dt))
  sign = jnp.where(jax.random.bernoulli(k_sign, 0.5, (n,)), 1.0, -1.0).astype(dt)
  return sign * mag


def _sample_spectral(
  key, sea_state, n, spectrum, jonswap_gamma, spreading_s, mean_direction_rad, random_direction
):
  k_hs, k_freq, k_spread, k_phase, k_dir = jax.random.split(key, 5)
  dt = _dtype()
  state = SEA_STATES[sea_state]
  hs = jax.random.uniform(k_hs, (), dt, state.height_min_m, state.height_max_m)
  omega_p = pm_peak_omega(hs)

  # Equal bins in x = omega / omega_p over the band, one frequency per bin
  # drawn uniformly inside it (breaks the record's periodicity).
  lo, hi = SPECTRAL_BAND
  dx = (hi - lo) / n
  x = lo + (jnp.arange(n, dtype=dt) + jax.random.uniform(k_freq, (n,), dt)) * dx
  # Spectrum shape in x: S(omega) d omega ∝ x^-5 exp(-1.25 x^-4) dx (PM),
  # times gamma^r for JONSWAP.  The absolute level (alpha g^2 / omega_p^4)
  # cancels in the rescaling to Hs, so it is left out (no under/overflow).
  shape = x**-5 * jnp.exp(-1.25 * x**-4)
  if spectrum == "jonswap":
    sigma = jnp.where(x <= 1.0, _JONSWAP_SIGMA[0], _JONSWAP_SIGMA[1])
    r = jnp.exp(-((x - 1.0) ** 2) / (2.0 * sigma**2))
    shape = shape * jnp.asarray(jonswap_gamma, dt) ** r
  raw = jnp.sqrt(2.0 * shape * dx)
  # Rescale so that 4 sqrt(m0) = 4 sqrt(sum a^2 / 2) == Hs exactly.
  amplitude = raw * (hs / (4.0 * jnp.sqrt(jnp.sum(raw**2) / 2.0)))

  omega = x * omega_p
  mean = _uniform_mean_direction(k_dir, random_direction, mean_direction_rad)
  direction = mean + _spreading_offsets(k_spread, n, spreading_s)
  phase = jax.random.uniform(k_phase, (n,), dt, 0.0, 2.0 * np.pi)
  return amplitude, omega, omega**2 / G, direction, phase


def sample(
  key: jax.Array,
  model: str,
  sea_state: int,
  *,
  n_spectral: int = 32,
  spectrum: str = "pm",
  jonswap_gamma: float = 3.3,
  spreading_s: float = 10.0,
  mean_direction_rad: float = 0.0,
  random_direction: bool = False,
  ramp_tau_s: float = 2.0,
  time_offset_max_s: float = 60.0,
) -> WaveParams:
  """Draw one environment's wave parameters.

  Only `key` is traced; every other argument is a static Python value, so
  `jax.jit(jax.vmap(lambda k: sample(k, "spectral", 3)))(keys)` works.

  Models:
      `"mbzirc"`: the simulator's 3 PMS components for the code's gain
      (`MBZIRC_GAINS`, `mbzirc_components`).  The only per-env
      randomness is a time offset `t0 ~ U[0, time_offset_max_s)` s,
      applied as `phase_i = -omega_i t0` (wrapped to [0, 2 pi)), which
      keeps the simulator's wave groups; and, if `random_direction`,
      the mean direction.

      `"regular"`: one component, period 5 s, amplitude
      `REGULAR_AMPLITUDE_M` (the WMO code's upper height limit),
      `k = omega^2 / 9.81`, uniform random phase.

      `"spectral"`: `Hs ~ U[height_min, height_max]` of the WMO code (m;
      0 for code 0); peak frequency `pm_peak_omega`; `n_spectral`
      frequencies, one drawn uniformly in each of the equal bins of
      `[0.5 omega_p, 3 omega_p]`; amplitudes `sqrt(2 S(w) dw)` of the
      Pierson-Moskowitz or JONSWAP (sigma 0.07 / 0.09) spectrum, rescaled
      so `4 sqrt(sum a^2 / 2) == Hs`; `k = omega^2 / 9.81`; directions
      = mean direction + a draw from `D(theta) ∝ cos^{2s}(theta / 2)`
      (Longuet-Higgins spreading, `s = spreading_s`); phases
      `U[0, 2 pi)`.

  Args:
      key: JAX PRNG key.
      model: one of `WAVE_MODELS`.
      sea_state: WMO code (see `validate`).
      n_spectral: number of components of `"spectral"` (>= 16).
      spectrum: `"pm"` or `"jonswap"` (`"spectral"` only).
      jonswap_gamma: JONSWAP peak enhancement factor (>= 1).
      spreading_s: exponent `s` of the `cos^{2s}` spreading (>= 0;
          0 = uniform directions).
      mean_direction_rad: mean propagation direction, rad from +x (ignored
          if `random_direction`).
      random_direction: draw the mean direction uniformly in [0, 2 pi).
      ramp_tau_s: start-up ramp time constant, s (<= 0: no ramp).
      time_offset_max_s: upper limit of the `"mbzirc"` time offset, s.

  Returns:
      `WaveParams` with `num_components(model, n_spectral)`
      components.

  Raises:
      ValueError: for an unknown model, an unsupported code or a bad option.
  """
  validate(model, sea_state)
  sea_state = int(sea_state)
  if spectrum not in SPECTRA:
    raise ValueError(f"unknown spectrum {spectrum!r}; valid: {format_codes(SPECTRA)}")
  if not float(jonswap_gamma) >= 1.0:
    raise ValueError(f"jonswap_gamma must be >= 1, got {jonswap_gamma!r}")
  if not float(spreading_s) >= 0.0:
    raise ValueError(f"spreading_s must be >= 0, got {spreading_s!r}")
  if not (float(time_offset_max_s) >= 0.0 and math.isfinite(float(time_offset_max_s))):
    raise ValueError(f"time_offset_max_s must be finite and >= 0, got {time_offset_max_s!r}")
  if not math.isfinite(float(ramp_tau_s)):
    raise ValueError(f"ramp_tau_s must be finite, got {ramp_tau_s!r}")

  if model == "mbzirc":
    fields = _sample_mbzirc(
      key,
      sea_state,
      float(mean_direction_rad),
      bool(random_direction),
      float(time_offset_max_s),
    )
  elif model == "regular":
    fields = _sample_regular(key, sea_state, float(mean_direction_rad), bool(random_direction))
  else:
    fields = _sample_spectral(
      key,
      sea_state,
      check_n_spectral(n_spectral),
      spectrum,
      float(jonswap_gamma),
      float(spreading_s),
      float(mean_direction_rad),
      bool(random_direction),
    )
  amplitude, omega, wavenumber, direction, phase = fields
  return WaveParams(
    amplitude=amplitude,
    omega=omega,
    wavenumber=wavenumber,
    direction=direction,
    phase=phase,
    ramp_tau_s=jnp.asarray(ramp_tau_s, _dtype()),
  )


def sample_among(key: jax.Array, model: str, sea_states, index: jax.Array, **options) -> WaveParams:
  """Draw one environment's waves for the sea state `sea_states[index]`, `index` traced.

  One `sample` branch per code in a `lax.switch` (all codes of a
  model give the same shapes), so the result equals
  `sample(key, model, sea_states[index], **options)` for the same key.
  Under `vmap` every branch is computed and one is selected per
  environment (cheap: sampling runs at reset only).

  Args:
      key: JAX PRNG key.
      model: one of `WAVE_MODELS`.
      sea_states: static sequence of WMO codes of `model` (non-empty).
      index: traced integer scalar, an index into `sea_states` (clamped
          to its range by `lax.switch`).
      **options: keyword options of `sample`.

  Returns:
      `WaveParams` with `num_components(model, n_spectral)` components.
  """
  codes = tuple(int(c) for c in sea_states)
  if not codes:
    raise ValueError("sea_states must hold at least one WMO code")
  for c in codes:
    validate(model, c)
  branches = [(lambda k, c=c: sample(k, model, c, **options)) for c in codes]
  return jax.lax.switch(jnp.asarray(index, jnp.int32), branches, key)


def pad(params: WaveParams, n: int) -> WaveParams:
  """`params` with zero-amplitude components appended up to `n` components.

  The elevation is unchanged (the added terms are `0 * cos(...)`), so waves of
  two models can share one shape, e.g. the 3 `"mbzirc"` components beside
  `"spectral"`'s 32 in one batch (config.RandomizationConfig.mbzirc_fraction).

  Raises:
      ValueError: if `params` already has more than `n` components.
  """
  have = params.amplitude.shape[-1]
  if have > n:
    raise ValueError(f"cannot pad {have} wave components to {n}; n must be >= {have}")
  extra = n - have

  def grow(x, fill):
    return jnp.concatenate([x, jnp.full(x.shape[:-1] + (extra,), fill, x.dtype)], axis=-1)

  return params.replace(
    amplitude=grow(params.amplitude, 0.0),
    omega=grow(params.omega, 1.0),
    wavenumber=grow(params.wavenumber, 0.0),
    direction=grow(params.direction, 0.0),
    phase=grow(params.phase, 0.0),
  )


# Evaluation ---------------------------------------------------------------------------------------
def _ramp(tau, t):
  positive = tau > 0.0
  safe_tau = jnp.where(positive, tau, 1.0)
  return jnp.where(positive, 1.0 - jnp.exp(-jnp.maximum(t, 0.0) / safe_tau), 1.0)


def elevation(params: WaveParams, xy, t):
  """Sea-surface elevation `eta` (m) at horizontal points and times.

  `eta(x, y, t) = ramp(t) * sum_i a_i cos(k_i (cos d_i x + sin d_i y)
  - omega_i t + phase_i)`, `ramp(t) = 1 - exp(-max(t, 0) / tau)`
  (1 if `tau <= 0`).

  Args:
      params: one environment's `WaveParams` (fields of shape (n,);
          vmap over a batch).
      xy: (..., 2) world x, y, m.
      t: time, s; a scalar or an array broadcastable with `xy[..., 0]`.

  Returns:
      `eta` of shape `broadcast(xy.shape[:-1], t.shape)`, i.e.
      `xy.shape[:-1]` for a scalar `t`.  Pure `jnp`, jittable.
  """
  xy = jnp.asarray(xy)
  t = jnp.asarray(t)
  x = xy[..., 0, None]
  y = xy[..., 1, None]
  d = params.direction
  arg = (
    params.wavenumber * (jnp.cos(d) * x + jnp.sin(d) * y)
    - params.omega * t[..., None]
    + params.phase
  )
  eta = jnp.sum(params.amplitude * jnp.cos(arg), axis=-1)
  return _ramp(params.ramp_tau_s, t) * eta


def significant_height(eta_record, axis=None):
  """Significant wave height `Hs = 4 * std(eta)` (m) of an elevation record (m).

  `eta_record`: NumPy or JAX array; `axis`: axis (or axes) of the record,
  default all.  Returns the same array kind as the input.
  """
  xp = jnp if isinstance(eta_record, jax.Array) else np
  return 4.0 * xp.std(xp.asarray(eta_record), axis=axis)
