"""Test setup: XLA flags must be set before jax is imported (DESIGN §7)."""
import os

from dockgrasp_mjx import xla_flags

# MJX on the CPU: the fusion emitters of XLA:CPU (jaxlib 0.10) make it ~100x slower.
xla_flags.set_cpu_flags()
os.environ.setdefault("JAX_PLATFORMS", "cpu")
os.environ.setdefault("MUJOCO_GL", "egl")
