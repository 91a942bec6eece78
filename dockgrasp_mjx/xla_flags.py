"""XLA flags that the CLIs and tests set before jax is imported (this module never imports jax).

jaxlib 0.10's XLA:CPU fusion emitters make MJX ~100x slower (docs/design.md §7; measured 12 vs 8,734
physics steps/s at 64 envs); `--xla_cpu_use_fusion_emitters=false` turns them off. jaxlib 0.11
no longer knows the flag and aborts on it, so it is only set for jaxlib 0.10.

The CLIs also keep XLA's compiled programs on disk (`set_compile_cache`): a later process that
builds the same program (same env config, batch and horizon) skips XLA's compile, e.g. a second
`eval.py policy` (jax still traces). Off with JAX_ENABLE_COMPILATION_CACHE=false, elsewhere with
JAX_COMPILATION_CACHE_DIR=PATH.

`eval.py` also turns XLA's GPU autotuning off (`set_eval_flags`): on the H100 the shipped
policy's cold 1000 x 3-sea-state evaluation took 55.6 s without it and 58.8 s with it, and
23.8 vs 23.7 s once compiled (2026-12-15, commit cd36746; docs/benchmarks.md). Training keeps XLA's default.
"""

from __future__ import annotations

import importlib.metadata
import os

CPU_FLAG = "--xla_cpu_use_fusion_emitters=false"


def cpu_flag_supported() -> bool:
  try:
    version = importlib.metadata.version("jaxlib")
  except importlib.metadata.PackageNotFoundError:
    return False
  return version.startswith("0.10.")


def set_cpu_flags() -> None:
  """Appends CPU_FLAG to XLA_FLAGS where this jaxlib has it (call before importing jax)."""
  if not cpu_flag_supported():
    return
  flags = os.environ.get("XLA_FLAGS", "")
  if "xla_cpu_use_fusion_emitters" not in flags:
    os.environ["XLA_FLAGS"] = (flags + " " + CPU_FLAG).strip()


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
