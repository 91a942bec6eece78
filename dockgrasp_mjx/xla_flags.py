"""XLA flags that the CLIs and tests set before jax is imported (this module never imports jax).

jaxlib 0.10's XLA:CPU fusion emitters make MJX ~100x slower (docs/design.md §7; measured 12 vs 8,734
physics steps/s at 64 envs); `--xla_cpu_use_fusion_emitters=false` turns them off. jaxlib 0.11
no longer knows the flag and aborts on it, so it is only set for jaxlib 0.10.

The CLIs also keep XLA's compiled programs on disk (`set_compile_cache`): a later process that
builds the same program (same env config, batch and horizon) skips XLA's compile, e.g. a second
`dockgrasp eval policy` (jax still traces). Off with JAX_ENABLE_COMPILATION_CACHE=false, elsewhere with
JAX_COMPILATION_CACHE_DIR=PATH.

XLA:CPU runs one jitted program on one core, so the CLIs and tests also split the host into as
many XLA devices as the process may use (`--xla_force_host_platform_device_count`, from the CPU
affinity; DOCKGRASP_CPU_DEVICES=N overrides it, 1 turns it off); training and evaluation spread
their batch over them with `shard_map` (agents/sac/trainer.py, evaluation/rollouts.py). On a GPU
machine the host devices are unused.

`dockgrasp eval` also turns XLA's GPU autotuning off (`set_eval_flags`): on the H100 the shipped
policy's cold 1000 x 3-sea-state evaluation took 55.6 s without it and 58.8 s with it, and
23.8 vs 23.7 s once compiled (2026-12-15, commit cd36746; docs/benchmarks.md). Training keeps XLA's default.
"""

from __future__ import annotations

import importlib.metadata
import os

CPU_FLAG = "--xla_cpu_use_fusion_emitters=false"


def jaxlib_0_10() -> bool:
  """True for jaxlib 0.10 (without importing it): the version whose XLA:CPU knows CPU_FLAG and
  whose batched LAPACK kernels need physics/cpu_lapack.py."""
  try:
    version = importlib.metadata.version("jaxlib")
  except importlib.metadata.PackageNotFoundError:
    return False
  return version.startswith("0.10.")


def cpu_flag_supported() -> bool:
  return jaxlib_0_10()


DEVICES_ENV = "DOCKGRASP_CPU_DEVICES"


def cpu_device_count() -> int:
  """XLA CPU devices to make: DOCKGRASP_CPU_DEVICES if set, else the cores this process may run
  on (its CPU affinity)."""
  value = os.environ.get(DEVICES_ENV)
  if value is not None:
    if not value.isdigit() or int(value) < 1:
      raise ValueError(f"{DEVICES_ENV} must be a whole number >= 1, got {value!r}; e.g. 2")
    return int(value)
  try:
    return max(1, len(os.sched_getaffinity(0)))
  except AttributeError:  # no sched_getaffinity (macOS)
    return max(1, os.cpu_count() or 1)


def set_cpu_flags() -> None:
  """Appends CPU_FLAG to XLA_FLAGS where this jaxlib has it, and the host device count unless
  XLA_FLAGS sets one (call before importing jax)."""
  flags = os.environ.get("XLA_FLAGS", "")
  if cpu_flag_supported() and "xla_cpu_use_fusion_emitters" not in flags:
    flags = flags + " " + CPU_FLAG
  if "xla_force_host_platform_device_count" not in flags:
    flags = flags + f" --xla_force_host_platform_device_count={cpu_device_count()}"
  os.environ["XLA_FLAGS"] = flags.strip()


GPU_EVAL_FLAG = "--xla_gpu_autotune_level=0"


def set_eval_flags() -> None:
  """Appends GPU_EVAL_FLAG to XLA_FLAGS unless XLA_FLAGS sets autotuning already (call before
  importing jax; the flag is known to, and ignored by, XLA:CPU)."""
  flags = os.environ.get("XLA_FLAGS", "")
  if "xla_gpu_autotune_level" not in flags:
    os.environ["XLA_FLAGS"] = (flags + " " + GPU_EVAL_FLAG).strip()


def default_compile_cache_dir() -> str:
  base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
  return os.path.join(base, "dockgrasp_mjx", "jax_compile")


def set_compile_cache() -> None:
  """JAX_COMPILATION_CACHE_DIR = default_compile_cache_dir() unless set (call before importing
  jax)."""
  os.environ.setdefault("JAX_COMPILATION_CACHE_DIR", default_compile_cache_dir())


def set_headless_gl() -> None:
  """MUJOCO_GL=egl unless set (call before importing mujoco, only when rendering)."""
  os.environ.setdefault("MUJOCO_GL", "egl")
