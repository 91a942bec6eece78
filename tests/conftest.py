"""Test setup: XLA flags must be set before jax is imported (DESIGN §7)."""
import os

# MJX on the CPU: the fusion emitters of XLA:CPU (jax >= 0.10) make it ~100x slower.
os.environ.setdefault("XLA_FLAGS", "--xla_cpu_use_fusion_emitters=false")
os.environ.setdefault("JAX_PLATFORMS", "cpu")
os.environ.setdefault("MUJOCO_GL", "egl")
