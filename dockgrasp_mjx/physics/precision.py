"""Full float32 matmuls for the physics, IK and hull forcing.

On NVIDIA Ampere/Hopper GPUs JAX computes float32 dot products in TensorFloat32 by default (10-bit
mantissa, ~1e-3 relative error). MJX's constraint solver, our IK and the hull's rotations are
matmuls: in TF32 the scripted controller's success at mbzirc sea state 0 fell from 0.995 (CPU) to
0.908 on an H200 and it dropped cubes in the static scene (0.86). `physics` wraps a function so
everything traced inside it uses "highest" (true float32) precision; the networks keep the default.
The context manager acts at trace time, so it must wrap the Python function that jit traces.
"""

from __future__ import annotations

import functools

import jax

PHYSICS_PRECISION = "highest"


def physics(fn):
  """Decorator: trace `fn` with float32 matmul precision (no-op on CPU, which is float32 anyway)."""

  @functools.wraps(fn)
  def wrapped(*args, **kwargs):
    with jax.default_matmul_precision(PHYSICS_PRECISION):
      return fn(*args, **kwargs)

  return wrapped
