"""xla_flags: the CLIs' environment set-up before jax is imported."""

import os

from dockgrasp_mjx import xla_flags


def test_compile_cache_defaults_under_the_user_cache_and_keeps_a_set_path(monkeypatch, tmp_path):
  monkeypatch.delenv("JAX_COMPILATION_CACHE_DIR", raising=False)
  monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
  xla_flags.set_compile_cache()
  assert os.environ["JAX_COMPILATION_CACHE_DIR"] == str(tmp_path / "dockgrasp_mjx" / "jax_compile")
  monkeypatch.setenv("JAX_COMPILATION_CACHE_DIR", "/elsewhere")
  xla_flags.set_compile_cache()
  assert os.environ["JAX_COMPILATION_CACHE_DIR"] == "/elsewhere"
  monkeypatch.setenv("JAX_COMPILATION_CACHE_DIR", "")  # conftest's: off
  xla_flags.set_compile_cache()
  assert os.environ["JAX_COMPILATION_CACHE_DIR"] == ""


def test_cpu_flag_only_for_jaxlib_0_10(monkeypatch):
  monkeypatch.setattr(xla_flags.importlib.metadata, "version", lambda name: "0.11.2")
  monkeypatch.setenv("XLA_FLAGS", "--a")
  xla_flags.set_cpu_flags()
  assert os.environ["XLA_FLAGS"] == "--a"
  monkeypatch.setattr(xla_flags.importlib.metadata, "version", lambda name: "0.10.2")
  xla_flags.set_cpu_flags()
  assert os.environ["XLA_FLAGS"] == "--a " + xla_flags.CPU_FLAG
  xla_flags.set_cpu_flags()  # once only
  assert os.environ["XLA_FLAGS"] == "--a " + xla_flags.CPU_FLAG


def test_eval_flags_turn_gpu_autotuning_off_once_and_keep_a_set_level(monkeypatch):
  monkeypatch.setenv("XLA_FLAGS", "--a")
  xla_flags.set_eval_flags()
  assert os.environ["XLA_FLAGS"] == "--a --xla_gpu_autotune_level=0"
  xla_flags.set_eval_flags()  # once only
  assert os.environ["XLA_FLAGS"] == "--a --xla_gpu_autotune_level=0"
  monkeypatch.setenv("XLA_FLAGS", "--xla_gpu_autotune_level=4")
  xla_flags.set_eval_flags()
  assert os.environ["XLA_FLAGS"] == "--xla_gpu_autotune_level=4"
