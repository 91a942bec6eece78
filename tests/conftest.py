"""Test setup: XLA flags must be set before jax is imported (docs/design.md §7)."""

import os

from dockgrasp_mjx import xla_flags

# One XLA CPU device per test process (pytest-xdist runs one process per core); the tests of
# several devices start their own processes with --xla_force_host_platform_device_count.
os.environ.setdefault(xla_flags.DEVICES_ENV, "1")
# MJX on the CPU: the fusion emitters of XLA:CPU (jaxlib 0.10) make it ~100x slower.
xla_flags.set_cpu_flags()
# The suite is compile-bound (MJX programs compile for 10-70 s and run for less): LLVM at -O0
# compiles them sooner (tests/test_env.py alone: 114 vs 172 s on 2 cores). The CLIs keep XLA's
# default optimisation; subprocesses of the tests inherit this.
os.environ["XLA_FLAGS"] += " --xla_backend_optimization_level=0"
os.environ.setdefault("JAX_PLATFORMS", "cpu")
os.environ.setdefault("MUJOCO_GL", "egl")
# No persistent compilation cache in tests (the CLIs' default, xla_flags.set_compile_cache): it
# gained nothing over the suite (588 vs 597 s) and would write under ~/.cache.
os.environ.setdefault("JAX_COMPILATION_CACHE_DIR", "")


# -- shared fixtures (imported after the environment set-up above) --------------------------------
import jax  # noqa: E402
import pytest  # noqa: E402

from dockgrasp_mjx import presets  # noqa: E402
from dockgrasp_mjx.agents.sac import trainer as trainer_lib  # noqa: E402


@pytest.fixture(scope="module")
def cfg():
  return presets.train_preset("smoke")


@pytest.fixture(scope="module")
def tr(cfg):
  """One Trainer of the smoke preset per test module, its epoch compiled (~70 s on 2 cores)."""
  t = trainer_lib.Trainer(cfg)
  ts = t.init(jax.random.PRNGKey(0))
  t.epoch.lower(ts).compile()  # warms the jit cache that t.epoch(...) uses
  return t
