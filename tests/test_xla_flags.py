"""xla_flags: the CLIs' environment set-up before jax is imported."""

import os

import pytest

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
  monkeypatch.setenv("XLA_FLAGS", "--a --xla_force_host_platform_device_count=3")
  xla_flags.set_cpu_flags()
  assert os.environ["XLA_FLAGS"] == "--a --xla_force_host_platform_device_count=3"
  monkeypatch.setattr(xla_flags.importlib.metadata, "version", lambda name: "0.10.2")
  xla_flags.set_cpu_flags()
  want = "--a --xla_force_host_platform_device_count=3 " + xla_flags.CPU_FLAG
  assert os.environ["XLA_FLAGS"] == want
  xla_flags.set_cpu_flags()  # once only
  assert os.environ["XLA_FLAGS"] == want


def test_host_devices_from_the_cpu_affinity_or_the_override(monkeypatch):
  monkeypatch.setattr(xla_flags.importlib.metadata, "version", lambda name: "0.11.2")
  monkeypatch.setattr(xla_flags.os, "sched_getaffinity", lambda pid: {0, 3, 5}, raising=False)
  monkeypatch.delenv(xla_flags.DEVICES_ENV, raising=False)
  monkeypatch.setenv("XLA_FLAGS", "--a")
  xla_flags.set_cpu_flags()
  assert os.environ["XLA_FLAGS"] == "--a --xla_force_host_platform_device_count=3"
  monkeypatch.setenv(xla_flags.DEVICES_ENV, "1")
  monkeypatch.setenv("XLA_FLAGS", "")
  xla_flags.set_cpu_flags()
  assert os.environ["XLA_FLAGS"] == "--xla_force_host_platform_device_count=1"
  for bad in ("0", "two", "-1"):
    monkeypatch.setenv(xla_flags.DEVICES_ENV, bad)
    monkeypatch.setenv("XLA_FLAGS", "")
    with pytest.raises(ValueError, match="DOCKGRASP_CPU_DEVICES must be a whole number >= 1"):
      xla_flags.set_cpu_flags()


def test_eval_flags_turn_gpu_autotuning_off_once_and_keep_a_set_level(monkeypatch):
  monkeypatch.setenv("XLA_FLAGS", "--a")
  xla_flags.set_eval_flags()
  assert os.environ["XLA_FLAGS"] == "--a --xla_gpu_autotune_level=0"
  xla_flags.set_eval_flags()  # once only
  assert os.environ["XLA_FLAGS"] == "--a --xla_gpu_autotune_level=0"
  monkeypatch.setenv("XLA_FLAGS", "--xla_gpu_autotune_level=4")
  xla_flags.set_eval_flags()
  assert os.environ["XLA_FLAGS"] == "--xla_gpu_autotune_level=4"
