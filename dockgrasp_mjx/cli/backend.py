"""The accelerator jax was asked for, checked before any work: JAX_PLATFORMS naming a backend
that this machine or this jax lacks is one line with the fix, not jax's bare AssertionError."""

from __future__ import annotations

import os


def check() -> None:
  """Raises ValueError (one line) if jax cannot start the backend that JAX_PLATFORMS names
  (imports jax: call after xla_flags are set)."""
  import jax

  try:
    jax.devices()
  except (AssertionError, RuntimeError) as e:
    asked = os.environ.get("JAX_PLATFORMS", "")
    why = (str(e).strip().splitlines() or ["no such backend"])[0]
    gpu = any(p in asked.lower() for p in ("cuda", "gpu", "rocm"))
    fix = (
      "no GPU, or a jax without CUDA (pip install 'dockgrasp_mjx[gpu]' on a machine with an "
      "NVIDIA GPU)"
      if gpu
      else why
    )
    raise ValueError(
      f"JAX_PLATFORMS={asked} but jax cannot start that backend here ({fix}); unset "
      "JAX_PLATFORMS (or set it to cpu) to run on the CPU"
    ) from None
