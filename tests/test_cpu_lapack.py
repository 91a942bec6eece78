"""jaxlib 0.10's batched LAPACK kernels on XLA:CPU: split below their task threshold, so that
concurrent factorisations cannot deadlock the intra-op pool (physics/cpu_lapack.py)."""

import os
import subprocess
import sys
import textwrap

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from dockgrasp_mjx.physics import cpu_lapack, sim  # noqa: F401  (sim installs the lowerings)

needs_010 = pytest.mark.skipif(not cpu_lapack.needed(), reason="jaxlib 0.10 only")


def _spd(rng, batch, n):
  a = rng.normal(size=(batch, n, n)).astype(np.float32)
  return a @ a.transpose(0, 2, 1) + n * np.eye(n, dtype=np.float32)


def test_chunk_sizes_stay_below_the_split_threshold():
  # n = 20: a factorisation costs 20^3 // 3 = 2666, so 75 matrices (199,950) are the most below
  # 200,000; 76 make 2 chunks of 38.
  assert cpu_lapack.chunk_size(75, 2666) == 75
  assert cpu_lapack.chunk_size(76, 2666) == 38
  assert cpu_lapack.chunk_size(128, 2666) == 64
  assert cpu_lapack.chunk_size(256, 2666) == 64
  assert cpu_lapack.chunk_size(1000, 2666) == 72  # 14 chunks of <= 75
  for batch in (75, 128, 256, 1000, 4096):
    size = cpu_lapack.chunk_size(batch, 2666)
    assert size * 2666 < cpu_lapack.SPLIT_WORK
  assert cpu_lapack.chunk_size(10, 10**6) == 1  # one item over the threshold: one at a time


@needs_010
def test_the_lowerings_are_installed_and_split_a_large_batch():
  assert cpu_lapack.install()  # idempotent: physics/sim.py installed them at import
  x = jnp.asarray(_spd(np.random.default_rng(0), 256, 20))
  hlo = jax.jit(jax.lax.linalg.cholesky).lower(x).as_text()
  assert "lapack_spotrf" in hlo and "while" in hlo  # LAPACK, chunk after chunk
  assert "tensor<64x20x20xf32>" in hlo  # 4 chunks of 64


@needs_010
def test_split_factorisation_and_solve_equal_lapack_chunk_by_chunk():
  rng = np.random.default_rng(1)
  a = _spd(rng, 300, 20)
  b = rng.normal(size=(300, 20, 3)).astype(np.float32)

  def solve(a, b):
    c = jax.scipy.linalg.cho_factor(a, lower=True)
    return c[0], jax.scipy.linalg.cho_solve(c, b)

  l_all, x_all = jax.jit(solve)(a, b)
  # 50 matrices at a time stay below the threshold: the unsplit LAPACK calls.
  parts = [jax.jit(solve)(a[i : i + 50], b[i : i + 50]) for i in range(0, 300, 50)]
  l_ref = np.concatenate([np.asarray(p[0]) for p in parts])
  x_ref = np.concatenate([np.asarray(p[1]) for p in parts])
  np.testing.assert_array_equal(np.tril(np.asarray(l_all)), np.tril(l_ref))
  np.testing.assert_array_equal(np.asarray(x_all), x_ref)
  exact = np.linalg.solve(a.astype(np.float64), b.astype(np.float64))
  np.testing.assert_allclose(np.asarray(x_all), exact, rtol=0, atol=1e-5)


@needs_010
def test_concurrent_batched_factorisations_finish():
  """Four independent factorisations of 256 matrices of 20 x 20 in one program, 50 times. With
  jaxlib 0.10's own lowering (this script without install()) they hang a 2-thread pool: stopped by
  a 40 s timeout in 2 of 2 runs on the 2-core CPU. Split, they finish in seconds."""
  script = textwrap.dedent(
    """
    import numpy as np, jax, jax.numpy as jnp
    from dockgrasp_mjx.physics import cpu_lapack
    assert cpu_lapack.install()
    rng = np.random.default_rng(0)
    xs = []
    for _ in range(4):
      a = rng.normal(size=(256, 20, 20)).astype(np.float32)
      xs.append(a @ a.transpose(0, 2, 1) + 20 * np.eye(20, dtype=np.float32))
    f = jax.jit(lambda xs: sum(jnp.sum(jax.lax.linalg.cholesky(x)) for x in xs))
    for _ in range(50):
      f(xs).block_until_ready()
    print("done")
    """
  )
  env = {**os.environ, "PJRT_NPROC": "2"}  # a pool of 2 threads, as on the 2-core CI runner
  out = subprocess.run(
    [sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=300
  )
  assert out.returncode == 0, out.stderr[-2000:]
  assert out.stdout.strip().endswith("done")
