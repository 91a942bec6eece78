"""Several processes in one training run (dockgrasp_mjx/distributed.py).

The slow test starts two CPU processes (gloo collectives, one device each) that train the smoke
preset together, and a single process with two host devices training the same config: the global
program is the same, so the exported policies and the logged losses must agree. Measured on the
2-core CPU (loaded): both bitwise equal, ~6 min for the pair of runs.
"""

import json
import os
import pathlib
import socket
import subprocess
import sys

import numpy as np
import pytest

from dockgrasp_mjx import config
from dockgrasp_mjx.run import distributed

REPO = pathlib.Path(__file__).resolve().parents[1]
SMOKE = [
  "--preset",
  "smoke",
  "--num-groups",
  "2",
  "--sac.no-normalize-obs",
  "--final-eval-episodes",
  "0",
]


@pytest.mark.parametrize(
  "kwargs, message",
  [
    ({"num_processes": 0}, "--num-processes must be >= 1"),
    (
      {"num_processes": 2, "process_id": 2, "coordinator_address": "h:1"},
      "--process-id must be in 0..1",
    ),
    (
      {"num_processes": 2, "process_id": -1, "coordinator_address": "h:1"},
      "--process-id must be in",
    ),
    ({"num_processes": 2}, "several processes need --coordinator-address"),
    ({"num_processes": 2, "coordinator_address": "host0"}, "HOST:PORT or auto"),
  ],
)
def test_bad_distributed_args_name_the_fix(kwargs, message):
  with pytest.raises(ValueError, match=message):
    config.DistributedConfig(**kwargs).validate()


def test_single_process_defaults_do_not_initialise():
  args = config.DistributedConfig()
  args.validate()
  assert not args.enabled
  distributed.initialize(args)  # a no-op: jax.distributed is not started
  assert distributed.is_primary()
  assert distributed.any_process(True) and not distributed.any_process(False)
  distributed.barrier("single process")  # returns at once


def test_train_cli_rejects_bad_distributed_flags():
  r = subprocess.run(
    [sys.executable, "train.py", "--preset", "smoke", "--num-processes", "2"],
    cwd=REPO,
    capture_output=True,
    text=True,
    timeout=300,
  )
  assert r.returncode == 2
  assert "--coordinator-address" in r.stderr.strip().splitlines()[-1]


def _free_port() -> int:
  with socket.socket() as s:
    s.bind(("localhost", 0))
    return s.getsockname()[1]


def _policy_leaves(run: pathlib.Path):
  import jax
  from flax import serialization

  return jax.tree.leaves(serialization.msgpack_restore((run / "policy.msgpack").read_bytes()))


@pytest.mark.slow
def test_two_processes_train_like_one_process_with_two_devices(tmp_path):
  env = dict(os.environ, JAX_PLATFORMS="cpu")
  port = _free_port()
  procs = [
    subprocess.Popen(
      [
        sys.executable,
        "train.py",
        *SMOKE,
        "--out",
        str(tmp_path / "two_proc"),
        "--coordinator-address",
        f"localhost:{port}",
        "--num-processes",
        "2",
        "--process-id",
        str(i),
      ],
      cwd=REPO,
      env=env,
      stdout=subprocess.PIPE,
      stderr=subprocess.STDOUT,
      text=True,
    )
    for i in range(2)
  ]
  outs = [p.communicate(timeout=1800)[0] for p in procs]
  for p, out in zip(procs, outs):
    assert p.returncode == 0, out[-3000:]
  env1 = dict(
    env, XLA_FLAGS=(env.get("XLA_FLAGS", "") + " --xla_force_host_platform_device_count=2")
  )
  r = subprocess.run(
    [sys.executable, "train.py", *SMOKE, "--out", str(tmp_path / "one_proc")],
    cwd=REPO,
    env=env1,
    capture_output=True,
    text=True,
    timeout=1800,
  )
  assert r.returncode == 0, r.stderr[-3000:]
  two, one = tmp_path / "two_proc", tmp_path / "one_proc"
  # Process 0 wrote the run folder; both processes took part in the orbax checkpoints.
  assert (two / "policy.msgpack").exists() and (two / "config.json").exists()
  assert sorted(p.name for p in (two / "checkpoints").iterdir() if p.is_dir()) == sorted(
    p.name for p in (one / "checkpoints").iterdir() if p.is_dir()
  )
  summary = json.loads((two / "summary.json").read_text())
  assert summary["processes"] == 2 and summary["devices"] == 2
  for a, b in zip(_policy_leaves(one), _policy_leaves(two)):
    np.testing.assert_allclose(a, b, rtol=1e-6, atol=1e-7)
  rows_one = [json.loads(line) for line in (one / "metrics.jsonl").read_text().splitlines()]
  rows_two = [json.loads(line) for line in (two / "metrics.jsonl").read_text().splitlines()]
  assert [r["env_steps"] for r in rows_one] == [r["env_steps"] for r in rows_two]
  np.testing.assert_allclose(
    [r["critic_loss"] for r in rows_one], [r["critic_loss"] for r in rows_two], rtol=1e-6
  )
