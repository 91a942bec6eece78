"""Fault injection: smoke trainings (`dockgrasp train --preset smoke`, subprocesses) killed at
pseudo-random moments, during compile, mid-epoch or while a checkpoint is written, then continued
as the program's last line says; the continued run must end bitwise where an uninterrupted one
ends (the final checkpoint's arrays, every logged loss), with each epoch once in metrics.jsonl.

The slow test kills 20 runs with SIGKILL and 20 with SIGTERM; the default suite runs one of each
kind of moment (tests marked neither slow nor gpu). A shared XLA compile cache keeps a restart to
its start-up and tracing (the programs are the same in every process)."""

from __future__ import annotations

import json
import os
import random
import resource
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from dockgrasp_mjx.run import checkpoints, run_dir as run_dir_lib

# The run: 3 epochs of 80 env steps (the smoke preset), no final evaluation (not under test here).
ARGS = ("--preset", "smoke", "--final-eval-episodes", "0")
TIMING = ("wall_s", "epoch_s", "eval_s", "env_steps_per_s")  # the metrics that are wall time
MOMENTS = ("compile", "epoch", "checkpoint")


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
  return tmp_path_factory.mktemp("xla_cache")


def _env(cache) -> dict:
  return dict(os.environ, JAX_PLATFORMS="cpu", JAX_COMPILATION_CACHE_DIR=str(cache))


def _start(cmd: list[str], cache, preexec=None) -> subprocess.Popen:
  return subprocess.Popen(
    [sys.executable, "-m", "dockgrasp_mjx", "train", *cmd],
    env=_env(cache),
    stdout=subprocess.PIPE,
    stderr=subprocess.PIPE,
    text=True,
    preexec_fn=preexec,
  )


def _train(cmd: list[str], cache, preexec=None, timeout=600) -> subprocess.CompletedProcess:
  p = _start(cmd, cache, preexec)
  out, err = p.communicate(timeout=timeout)
  return subprocess.CompletedProcess(p.args, p.returncode, out, err)


def _final_state(run) -> dict:
  """The newest checkpoint's arrays (path -> numpy array), read without a template."""
  import orbax.checkpoint as ocp

  path = checkpoints.latest_checkpoint(run)
  with ocp.StandardCheckpointer() as ckpt:
    tree = ckpt.restore(path)
  import jax

  leaves = jax.tree_util.tree_flatten_with_path(tree)[0]
  return {jax.tree_util.keystr(k): np.asarray(v) for k, v in leaves}


def _metrics(run) -> list[dict]:
  rows = [json.loads(line) for line in (run / "metrics.jsonl").read_text().splitlines()]
  return [{k: v for k, v in r.items() if k not in TIMING} for r in rows]


@pytest.fixture(scope="module")
def reference(tmp_path_factory, cache):
  """An uninterrupted run: its final arrays, its metrics and its phases' times (s from start to
  the run folder's config, to the end of compile, to the exit)."""
  run = tmp_path_factory.mktemp("ref") / "run"
  t0 = time.monotonic()
  p = _start([*ARGS, "--out", str(run)], cache)
  t_config = None
  while p.poll() is None:
    if t_config is None and (run / "config.json").exists():
      t_config = time.monotonic() - t0
    time.sleep(0.005)
  out, err = p.communicate()
  t_end = time.monotonic() - t0
  assert p.returncode == 0, err[-3000:]
  return {"state": _final_state(run), "metrics": _metrics(run), "t_config": t_config, "t_end": t_end}


def _kill_at(p: subprocess.Popen, run, moment: str, rng: random.Random, sig: int, ref) -> str:
  """Sends `sig` to training p at a pseudo-random instant of `moment`; returns what was hit
  ("compile", "epoch", "checkpoint" or "exited": the run ended first)."""
  while not (run / "config.json").exists():  # the run folder is started: what a resume needs
    if p.poll() is not None:
      return "exited"
    time.sleep(0.001)
  ckpt_dir = run / run_dir_lib.CKPT_DIR
  if moment == "compile":  # before the first epoch ends
    delay = rng.uniform(0.0, 0.8) * max(ref["t_end"] - ref["t_config"], 1.0) * 0.5
  elif moment == "epoch":
    delay = rng.uniform(0.5, 1.0) * max(ref["t_end"] - ref["t_config"], 1.0)
  else:  # the k-th checkpoint's write: orbax's temporary folder seen
    k = rng.randint(1, 3)
    name = f"epoch_{k:06d}"
    while p.poll() is None:
      names = os.listdir(ckpt_dir) if ckpt_dir.is_dir() else []
      if any(n.startswith(name) and ".orbax-checkpoint-tmp" in n for n in names):
        break
      if name in names and f"{name}.json" not in names:  # renamed, its sidecar not yet written
        break
      time.sleep(0.0005)
    delay = 0.0
  deadline = time.monotonic() + delay
  while time.monotonic() < deadline and p.poll() is None:
    time.sleep(0.001)
  if p.poll() is not None:
    return "exited"
  p.send_signal(sig)
  return moment


def trial(tmp_path, cache, ref, seed: int, moment: str, sig: int) -> dict:
  """One run stopped by `sig` at `moment` and continued to its end; returns what happened."""
  rng = random.Random(seed)
  run = tmp_path / f"run_{seed}"
  p = _start([*ARGS, "--out", str(run)], cache)
  hit = _kill_at(p, run, moment, rng, sig, ref)
  out, err = p.communicate(timeout=600)
  if hit != "exited" and "compiled in" not in out:
    hit = "compile"
  elif hit == "compile":  # the compile was over: the signal came in the first epoch
    hit = "epoch"
  lines = [x for x in err.splitlines() if x.strip() and "it/s]" not in x and "env-step" not in x]
  if sig == signal.SIGKILL:
    assert p.returncode in (-signal.SIGKILL, 0), err[-2000:]
  else:
    assert p.returncode in (130, 0), err[-2000:]
    if p.returncode == 130:
      said = (out + err).strip().splitlines()[-1]
      assert "nothing of the run was kept" in said or "--resume" in said, said
  resumes = 0
  for _ in range(3):  # a run continued as the user is told: --resume where a run folder stands
    if _finished(run):
      break
    cmd = ["--resume", str(run)] if run_dir_lib.is_run(run) else [*ARGS, "--out", str(run)]
    r = _train(cmd, cache)
    resumes += cmd[0] == "--resume"
    assert r.returncode == 0, r.stderr[-3000:]
  assert _finished(run)
  got_state, got_metrics = _final_state(run), _metrics(run)
  equal = got_state.keys() == ref["state"].keys() and all(
    np.array_equal(got_state[k], ref["state"][k]) for k in got_state
  )
  leftovers = [
    n
    for n in os.listdir(run / run_dir_lib.CKPT_DIR)
    if ".orbax-checkpoint-tmp" in n or n.endswith(".tmp")
  ]
  return {
    "seed": seed,
    "moment": moment,
    "hit": hit,
    "exit": p.returncode,
    "resumed": resumes > 0,
    "epochs": [r["epoch"] for r in got_metrics],
    "bitwise": equal and got_metrics == ref["metrics"],
    "leftovers": leftovers,
    "stderr_lines": len(lines),
  }


def _finished(run) -> bool:
  """Whether the run in `run` ended (not interrupted)."""
  path = run / "summary.json"
  return path.exists() and json.loads(path.read_text())["status"] != "interrupted"


def _check(results: list[dict]) -> None:
  for r in results:
    assert r["epochs"] == [1, 2, 3], r
    assert r["bitwise"], r
    assert r["leftovers"] == [], r


def test_killed_and_resumed_runs_end_bitwise_as_an_uninterrupted_one(tmp_path, cache, reference):
  """One SIGKILL at each kind of moment and one SIGTERM mid-epoch, each continued to the end."""
  results = [
    trial(tmp_path, cache, reference, seed, moment, signal.SIGKILL)
    for seed, moment in enumerate(MOMENTS)
  ]
  results.append(trial(tmp_path, cache, reference, 10, "epoch", signal.SIGTERM))
  _check(results)
  assert any(r["resumed"] for r in results)


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM], ids=["SIGKILL", "SIGTERM"])
def test_twenty_stops_each_resume_bitwise(tmp_path, cache, reference, sig):
  """20 pseudo-random moments per signal (compile, mid-epoch, checkpoint write in turn); the
  figures are printed as one JSON line (pytest -s shows it)."""
  results = [
    trial(tmp_path, cache, reference, 100 + i, MOMENTS[i % 3], sig) for i in range(20)
  ]
  summary = {
    "signal": signal.Signals(sig).name,
    "trials": len(results),
    "hit": {m: sum(r["hit"] == m for r in results) for m in (*MOMENTS, "exited")},
    "resumed": sum(r["resumed"] for r in results),
    "bitwise_equal": sum(r["bitwise"] for r in results),
    "each_epoch_once": sum(r["epochs"] == [1, 2, 3] for r in results),
  }
  print(json.dumps(summary))
  _check(results)


def test_a_checkpoint_write_that_fails_keeps_the_previous_one(tmp_path, cache, reference):
  """A file size limit (ulimit -f) below a checkpoint's size, from epoch 2 on: the run stops in
  one line naming the intact previous checkpoint; resumed without the limit, it ends bitwise as
  the uninterrupted run."""
  run = tmp_path / "run"
  r1 = _train([*ARGS, "--max-env-steps", "80", "--out", str(run)], cache)
  assert r1.returncode == 0, r1.stderr[-3000:]
  first = checkpoints.latest_checkpoint(run)
  assert first.name == "epoch_000001"
  size = max(f.stat().st_size for f in first.rglob("*") if f.is_file())
  limit = max(size // 2, 4096)  # below the checkpoint's largest file, above metrics and config

  def small_files():
    resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

  r2 = _train(["--resume", str(run), "--max-env-steps", "240"], cache, preexec=small_files)
  assert r2.returncode == 2, r2.stderr[-3000:]
  errors = [x for x in r2.stderr.splitlines() if x.startswith("error:")]
  assert len(errors) == 1, r2.stderr[-3000:]
  assert errors[0].startswith("error: could not write checkpoint epoch_000002 (")
  assert errors[0].endswith(f"the previous one, {first}, is intact"), errors[0]
  assert [p.name for p in checkpoints.list_checkpoints(run)] == ["epoch_000001"]
  assert not [n for n in os.listdir(first.parent) if "tmp" in n]
  r3 = _train(["--resume", str(run), "--max-env-steps", "240"], cache)
  assert r3.returncode == 0, r3.stderr[-3000:]
  assert _metrics(run) == reference["metrics"]
  state = _final_state(run)
  assert all(np.array_equal(state[k], reference["state"][k]) for k in reference["state"])
