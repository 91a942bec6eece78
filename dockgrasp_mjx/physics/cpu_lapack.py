"""Batched Cholesky factorisations and triangular solves on XLA:CPU without jaxlib 0.10's deadlock.

MJX's Newton solver and its mass-matrix solves call `jax.lax.linalg.cholesky` and
`triangular_solve` on a batch of nv x nv matrices, one per environment (nv 20 in the dock scene).
On the CPU, jaxlib 0.10 lowers both to LAPACK custom calls that, when the batch's work reaches
200,000 (n^3 / 3 per factorisation, n^2 x columns per solve) and XLA's intra-op pool has 2 or
more threads, split the batch into tasks on that pool and block the calling pool thread until they
are done (`jax::ParallelBatchMap` in jaxlib/cpu/_lapack.so of jaxlib 0.10.2). When as many such
calls run at once as the pool has threads (one per core), every thread waits for tasks that no
thread is left to run: the program hangs for good, using no CPU. A `cpu`-scale sweep on a 2-core
CPU hung this way in its first epoch; `tests/test_cpu_lapack.py` holds a reproduction of four
concurrent factorisations. jaxlib 0.11 runs these kernels inline.

`install()` (run by physics/sim.py, before anything is compiled) replaces the CPU lowerings of the
two primitives under jaxlib 0.10: a batch whose work reaches the split threshold is cut into
equal chunks below it, which LAPACK runs inline, one after another (`lax.map`); a smaller batch
lowers exactly as before, and so does a triangular solve whose two operands' batch dimensions
differ (MJX's do not). Each chunk is LAPACK's own computation, so results are bit for bit those
of the unsplit call.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
from jax._src.interpreters import mlir
from jax._src.lax import linalg as lax_linalg

from dockgrasp_mjx import xla_flags

# jaxlib 0.10's LAPACK kernels split a batch whose work (per-item cost x batch) reaches this.
SPLIT_WORK = 200_000

_installed = False


def needed() -> bool:
  """True for the jaxlib whose CPU LAPACK kernels fan out and can deadlock (0.10)."""
  return xla_flags.jaxlib_0_10()


def chunk_size(batch: int, work_per_item: int) -> int:
  """Items per chunk: the whole batch if its work stays below SPLIT_WORK, else the size of the
  fewest equal chunks that each do (at least 1 item)."""
  if batch * work_per_item < SPLIT_WORK:
    return batch
  most = max(1, (SPLIT_WORK - 1) // max(1, work_per_item))
  return math.ceil(batch / math.ceil(batch / most))


def _chunked(fn, batch: int, size: int, args, pads):
  """fn over `args` (each (batch, ...)) in chunks of `size` items, one after another; the last
  chunk is padded with `pads` (one item per arg) and the padding dropped."""
  k = math.ceil(batch / size)
  extra = k * size - batch
  stacked = []
  for a, pad in zip(args, pads):
    if extra:
      a = jnp.concatenate([a, jnp.broadcast_to(pad, (extra,) + a.shape[1:]).astype(a.dtype)])
    stacked.append(a.reshape((k, size) + a.shape[1:]))
  out = jax.lax.map(lambda xs: fn(*xs), tuple(stacked))
  return out.reshape((k * size,) + out.shape[2:])[:batch]


def _entry(prim):
  return mlir._platform_specific_lowerings["cpu"][prim].rule


def install() -> bool:
  """Replaces the CPU lowerings of cholesky and triangular_solve where `needed()`; returns whether
  they are (now) replaced. Idempotent."""
  global _installed
  if _installed or not needed():
    return _installed
  chol_rule = _entry(lax_linalg.cholesky_p)
  tri_rule = _entry(lax_linalg.triangular_solve_p)

  def cholesky_rule(ctx, x):
    shape = ctx.avals_in[0].shape
    n, batch = shape[-1], math.prod(shape[:-2])
    size = chunk_size(batch, n**3 // 3)
    if size == batch:
      return chol_rule(ctx, x)

    def split(x):
      flat = x.reshape((batch, n, n))
      eye = jnp.eye(n, dtype=x.dtype)
      out = _chunked(lax_linalg.cholesky_p.bind, batch, size, (flat,), (eye,))
      return out.reshape(shape)

    return mlir.lower_fun(split, multiple_results=False)(ctx, x)

  def triangular_solve_rule(ctx, a, b, **params):
    sa, sb = ctx.avals_in[0].shape, ctx.avals_in[1].shape
    n, batch = sa[-1], math.prod(sa[:-2])
    cols = sb[-1] if params["left_side"] else sb[-2]
    size = chunk_size(batch, n * n * cols)
    if size == batch or sa[:-2] != sb[:-2]:
      return tri_rule(ctx, a, b, **params)

    def split(a, b):
      fa, fb = a.reshape((batch,) + sa[-2:]), b.reshape((batch,) + sb[-2:])
      eye = jnp.eye(n, dtype=a.dtype)
      zero = jnp.zeros(sb[-2:], b.dtype)
      solve = lambda x, y: lax_linalg.triangular_solve_p.bind(x, y, **params)  # noqa: E731
      return _chunked(solve, batch, size, (fa, fb), (eye, zero)).reshape(sb)

    return mlir.lower_fun(split, multiple_results=False)(ctx, a, b)

  mlir.register_lowering(lax_linalg.cholesky_p, cholesky_rule, platform="cpu")
  mlir.register_lowering(lax_linalg.triangular_solve_p, triangular_solve_rule, platform="cpu")
  _installed = True
  return True
