"""The WMO sea-state codes and the wave models' names and limits: what a config may ask for.

This is the catalogue the configs validate against (config.py imports it; physics/waves.py builds
the waves from it), so it holds no jax code.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np


# WMO sea-state code table -------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class SeaState:
  """One row of WMO-No.306 code table 3700 (sea state).

  Attributes:
      code: WMO sea-state code, 0..9.
      height_min_m: lower limit of the (significant) wave height, m.
      height_max_m: upper limit of the wave height, m (`inf` for code 9).
      description: WMO descriptive term.
  """

  code: int
  height_min_m: float
  height_max_m: float
  description: str


SEA_STATES: dict[int, SeaState] = {
  s.code: s
  for s in (
    SeaState(0, 0.0, 0.0, "Calm (glassy)"),
    SeaState(1, 0.0, 0.1, "Calm (rippled)"),
    SeaState(2, 0.1, 0.5, "Smooth (wavelets)"),
    SeaState(3, 0.5, 1.25, "Slight"),
    SeaState(4, 1.25, 2.5, "Moderate"),
    SeaState(5, 2.5, 4.0, "Rough"),
    SeaState(6, 4.0, 6.0, "Very rough"),
    SeaState(7, 6.0, 9.0, "High"),
    SeaState(8, 9.0, 14.0, "Very high"),
    SeaState(9, 14.0, math.inf, "Phenomenal"),
  )
}
"""WMO sea-state codes 0..9 -> `SeaState` (heights in m)."""

WAVE_MODELS = ("mbzirc", "regular", "spectral")
"""Names of the supported wave models."""

MBZIRC_GAINS: dict[int, float] = {0: 0.0, 1: 0.3, 2: 0.5}
"""`set_sea_state.py`: WMO code -> PMS gain (dimensionless), period always 5 s."""

MBZIRC_PERIOD_S = 5.0
MBZIRC_SCALE = 1.1
MBZIRC_NUMBER = 3
MBZIRC_ANGLE_RAD = 0.4

REGULAR_PERIOD_S = 5.0
"""Period of the `"regular"` model's single sinusoid (s)."""

REGULAR_AMPLITUDE_M: dict[int, float] = {c: SEA_STATES[c].height_max_m for c in range(7)}
"""`"regular"` model: WMO code -> sinusoid amplitude (m) = the code's upper height limit."""

SPECTRAL_MIN_COMPONENTS = 16
"""Smallest allowed number of components of the `"spectral"` model."""

SPECTRA = ("pm", "jonswap")
"""Frequency spectra of the `"spectral"` model."""

_VALID_CODES: dict[str, tuple[int, ...]] = {
  "mbzirc": tuple(sorted(MBZIRC_GAINS)),
  "regular": tuple(range(7)),
  "spectral": tuple(range(7)),
}


def format_codes(codes) -> str:
  return ", ".join(str(c) for c in codes)


# Validation ---------------------------------------------------------------------------------------
def check_model(model) -> str:
  if not isinstance(model, str) or model not in WAVE_MODELS:
    raise ValueError(f"unknown wave model {model!r}; valid: {format_codes(WAVE_MODELS)}")
  return model


def valid_codes(model: str) -> tuple[int, ...]:
  """WMO sea-state codes supported by `model` (raises `ValueError` for an unknown model)."""
  return _VALID_CODES[check_model(model)]


def validate(model: str, sea_state: int) -> None:
  """Check a (wave model, WMO sea-state code) pair.

  Args:
      model: one of `WAVE_MODELS`.
      sea_state: WMO code as a Python `int` (`bool` and floats are
          rejected).  Supported: `"mbzirc"` 0, 1, 2; `"regular"` and
          `"spectral"` 0..6.

  Raises:
      ValueError: with a message naming the valid models or codes.
  """
  codes = valid_codes(model)
  if isinstance(sea_state, bool) or not isinstance(sea_state, (int, np.integer)):
    raise ValueError(
      f"sea state must be an integer WMO code, got {sea_state!r}; "
      f"valid codes for wave model {model!r}: {format_codes(codes)}"
    )
  sea_state = int(sea_state)
  if sea_state not in SEA_STATES:
    raise ValueError(
      f"sea state {sea_state} is not a WMO sea-state code "
      f"(WMO codes: {format_codes(SEA_STATES)}); "
      f"valid codes for wave model {model!r}: {format_codes(codes)}"
    )
  if sea_state not in codes:
    raise ValueError(
      f"sea state {sea_state} is not defined for wave model {model!r}; valid codes: {format_codes(codes)}"
    )


def check_n_spectral(n_spectral) -> int:
  if (
    isinstance(n_spectral, bool)
    or not isinstance(n_spectral, (int, np.integer))
    or n_spectral < SPECTRAL_MIN_COMPONENTS
  ):
    raise ValueError(
      f"n_spectral must be an integer >= {SPECTRAL_MIN_COMPONENTS}, got {n_spectral!r}"
    )
  return int(n_spectral)


def num_components(model: str, n_spectral: int = 32) -> int:
  """Number of wave components of `model`.

  Returns 3 for `"mbzirc"`, 1 for `"regular"` and `n_spectral` for
  `"spectral"` (`n_spectral >= 16` is enforced with `ValueError`).
  """
  check_model(model)
  if model == "mbzirc":
    return MBZIRC_NUMBER
  if model == "regular":
    return 1
  return check_n_spectral(n_spectral)
