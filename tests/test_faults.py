"""Fault injection: smoke trainings (`dockgrasp train --preset smoke`, subprocesses) killed at
pseudo-random moments, during compile, mid-epoch or while a checkpoint is written, then continued
as the program's last line says; the continued run must end bitwise where an uninterrupted one
ends (the final checkpoint's arrays, every logged loss), with each epoch once in metrics.jsonl.

The slow tests kill 20 runs with SIGKILL and 20 with SIGTERM (4 chunks each); the default suite runs one of each
kind of moment (tests marked neither slow nor gpu). A shared XLA compile cache keeps a restart to
its start-up and tracing (the programs are the same in every process)."""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from dockgrasp_mjx.run import checkpoints, run_dir as run_dir_lib

# The run: 3 epochs of 80 env steps (the smoke preset), no final evaluation (not under test here).
ARGS = ("--preset", "smoke", "--final-eval-episodes", "0")
TIMING = ("wall_s", "epoch_s", "eval_s", "env_steps_per_s", "time")  # wall-clock metrics
MOMENTS = ("compile", "epoch", "checkpoint")


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
  return tmp_path_factory.mktemp("xla_cache")


def _env(cache) -> dict:
  return dict(os.environ, JAX_PLATFORMS="cpu", JAX_COMPILATION_CACHE_DIR=str(cache))


class Training:
  """A `dockgrasp train` subprocess whose output is read as it comes (threads), so that the
  moment its stdout says "compiled in" is known."""

  def __init__(self, cmd: list[str], cache, fsize: int | None = None):
    argv = [sys.executable, "-m", "dockgrasp_mjx", "train", *cmd]
    if fsize is not None:  # RLIMIT_FSIZE set in the child, by a Python that then execs the run
      limit = f"import os, resource, sys; resource.setrlimit(resource.RLIMIT_FSIZE, ({fsize}, {fsize})); os.execv(sys.executable, sys.argv[1:])"
      argv = [sys.executable, "-c", limit, *argv]
    self.p = subprocess.Popen(
      argv, env=_env(cache), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    self.out: list[str] = []
    self.err: list[str] = []
    self.compiled = threading.Event()
    self.readers = [
      threading.Thread(target=self._read, args=(self.p.stdout, self.out, True), daemon=True),
      threading.Thread(target=self._read, args=(self.p.stderr, self.err, False), daemon=True),
    ]
    for t in self.readers:
      t.start()

  def _read(self, stream, lines: list[str], watch: bool) -> None:
    for line in stream:
      lines.append(line)
      if watch and line.startswith("compiled in"):
        self.compiled.set()

  def wait(self, timeout=600) -> subprocess.CompletedProcess:
    self.p.wait(timeout=timeout)
    for t in self.readers:
      t.join()
    return subprocess.CompletedProcess(
      self.p.args, self.p.returncode, "".join(self.out), "".join(self.err)
    )


def _train(cmd: list[str], cache, fsize=None, timeout=600) -> subprocess.CompletedProcess:
  return Training(cmd, cache, fsize).wait(timeout)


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
  """An uninterrupted run: its final arrays, its metrics, and its phases' lengths in s (from the
  run folder's config.json to the end of compile; one epoch)."""
  run = tmp_path_factory.mktemp("ref") / "run"
  t = Training([*ARGS, "--out", str(run)], cache)
  t_config = None
  while t.p.poll() is None and not t.compiled.is_set():
    if t_config is None and (run / "config.json").exists():
      t_config = time.monotonic()
    time.sleep(0.005)
  t_compiled = time.monotonic()
  r = t.wait()
  assert r.returncode == 0, r.stderr[-3000:]
  metrics = _metrics(run)
  epoch_s = [json.loads(x)["epoch_s"] for x in (run / "metrics.jsonl").read_text().splitlines()]
  return {
    "state": _final_state(run),
    "metrics": metrics,
    "compile_s": t_compiled - (t_config or t_compiled),
    "epoch_s": min(epoch_s),
  }


def _sidecars(ckpt_dir) -> int:
  """How many checkpoints are complete (their sidecar written)."""
  names = os.listdir(ckpt_dir) if ckpt_dir.is_dir() else []
  return sum(n.startswith("epoch_") and n.endswith(".json") for n in names)


def _kill_at(t: Training, run, moment: str, rng: random.Random, sig: int, ref) -> str:
  """Sends `sig` to training t at a pseudo-random instant of `moment`; returns what was hit
  ("compile", "epoch", "checkpoint" or "exited": the run ended first)."""
  p = t.p
  while not (run / "config.json").exists():  # the run folder is started: what a resume needs
    if p.poll() is not None:
      return "exited"
    time.sleep(0.001)
  ckpt_dir = run / run_dir_lib.CKPT_DIR
  if moment == "compile":  # somewhere in set-up and compile
    deadline = time.monotonic() + rng.uniform(0.0, 0.9) * ref["compile_s"]
    while time.monotonic() < deadline and p.poll() is None and not t.compiled.is_set():
      time.sleep(0.001)
  elif moment == "epoch":  # in epoch k+1: after compile and k checkpoints, within one epoch
    k = rng.randint(0, 2)
    while p.poll() is None and not (t.compiled.is_set() and _sidecars(ckpt_dir) >= k):
      time.sleep(0.001)
    deadline = time.monotonic() + rng.uniform(0.0, 0.9) * ref["epoch_s"]
    while time.monotonic() < deadline and p.poll() is None:
      time.sleep(0.001)
  else:  # the k-th checkpoint's write: orbax's temporary folder seen
    name = f"epoch_{rng.randint(1, 3):06d}"
    while p.poll() is None:
      names = os.listdir(ckpt_dir) if ckpt_dir.is_dir() else []
      if any(n.startswith(name) and ".orbax-checkpoint-tmp" in n for n in names):
        break
      if name in names and f"{name}.json" not in names:  # renamed, its sidecar not yet written
        break
      time.sleep(0.0005)
  if p.poll() is not None:
    return "exited"
  p.send_signal(sig)
  return moment


def trial(tmp_path, cache, ref, seed: int, moment: str, sig: int) -> dict:
  """One run stopped by `sig` at `moment` and continued to its end; returns what happened."""
  rng = random.Random(seed)
  run = tmp_path / f"run_{seed}"
  t = Training([*ARGS, "--out", str(run)], cache)
  hit = _kill_at(t, run, moment, rng, sig, ref)
  p = t.wait()
  out, err = p.stdout, p.stderr
  if hit != "exited" and "compiled in" not in out:
    hit = "compile"
  elif hit == "compile":  # the compile was over: the signal came in the first epoch
    hit = "epoch"
  lines = [x for x in err.splitlines() if x.strip() and "it/s]" not in x and "env-step" not in x]
  if sig == signal.SIGKILL:
    assert p.returncode in (-signal.SIGKILL, 0), err[-2000:]
  else:
    assert p.returncode in (130, 0), err[-2000:]
    if p.returncode == 130:  # one line says what became of the run
      said = [x for x in (out + err).splitlines() if "nothing of the run was kept" in x]
      said += [x for x in out.splitlines() if x.startswith("stopped by") and "--resume" in x]
      assert len(said) == 1, (out, err)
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
  """SIGKILL during compile and during a checkpoint write, SIGTERM mid-epoch; each continued to
  the end."""
  results = [
    trial(tmp_path, cache, reference, 0, "compile", signal.SIGKILL),
    trial(tmp_path, cache, reference, 2, "checkpoint", signal.SIGKILL),
    trial(tmp_path, cache, reference, 10, "epoch", signal.SIGTERM),
  ]
  _check(results)
  assert any(r["resumed"] for r in results)


@pytest.mark.slow
@pytest.mark.parametrize("chunk", range(4))
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM], ids=["SIGKILL", "SIGTERM"])
def test_twenty_stops_each_resume_bitwise(tmp_path, cache, reference, sig, chunk):
  """20 pseudo-random moments per signal (compile, mid-epoch, checkpoint write in turn), in 4
  chunks of 5 (so that `pytest -n` spreads them); each chunk's figures are printed as one JSON
  line (pytest -s shows it)."""
  trials = range(5 * chunk, 5 * chunk + 5)
  results = [trial(tmp_path, cache, reference, 100 + i, MOMENTS[i % 3], sig) for i in trials]
  summary = {
    "signal": signal.Signals(sig).name,
    "trials": [100 + i for i in trials],
    "hit": {m: sum(r["hit"] == m for r in results) for m in (*MOMENTS, "exited")},
    "resumed": sum(r["resumed"] for r in results),
    "bitwise_equal": sum(r["bitwise"] for r in results),
    "each_epoch_once": sum(r["epochs"] == [1, 2, 3] for r in results),
    "leftovers": sum(bool(r["leftovers"]) for r in results),
  }
  print("FAULTS " + json.dumps(summary), flush=True)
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
  r2 = _train(["--resume", str(run), "--max-env-steps", "240"], cache, fsize=limit)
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
