"""Runs the benchmark suites: named lists of benchmark-script calls, sized for the device.

  python benchmarks/run.py --list                                   # the suites
  python benchmarks/run.py physics env --dry-run                    # the commands, not run
  python benchmarks/run.py physics env train eval --out OUT/results.jsonl   # on a GPU machine
  python benchmarks/run.py env --envs 8 --out /tmp/check.jsonl      # CPU, one small size
  python benchmarks/run.py all --scale tiny --out /tmp/check.jsonl  # every suite, plumbing only

Every command is a script of this folder (physics_throughput.py, env_throughput.py, ...) called
with `--json OUT`, so each measurement is one JSON line there (benchmark, git sha, UTC time,
device, versions, config, the numbers; see _common.row_head). The sizes come from `--scale`:
`auto` picks `gpu` when jax's default backend is not the CPU, else `cpu`; `tiny` checks that
every command starts and writes its line (a few minutes per command on a 2-core CPU, mostly
compiling). `--envs` replaces the batch sizes of every command that has them. Each command runs
in its own process group under a time limit (its own, `--timeout`, or what is left of
`--deadline`), so one hang does not eat the rest; a summary at the end lists each command's
status and the lines it wrote. Exits 1 if any command failed, timed out or was skipped.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import pathlib
import shlex
import shutil
import signal
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import _common  # noqa: E402

HERE = pathlib.Path(__file__).resolve().parent
SCALES = ("tiny", "cpu", "gpu")
TMP = "{tmp}"  # in a command's arguments: the run's scratch folder (fresh, removed at the end)


@dataclasses.dataclass(frozen=True)
class Command:
  """One call of a benchmark script.

  Attributes:
    script: file name in benchmarks/.
    args: its arguments, `--json` excepted (the runner adds it).
    timeout_s: wall-clock limit, s.
    envs_flag: the option holding the batch sizes, which `--envs` replaces (None: none).
    envs_many: whether that option takes several values; if not, `--envs A B` repeats the call
      once per value.
    env: extra environment variables of the call.
  """

  script: str
  args: tuple[str, ...]
  timeout_s: float
  envs_flag: str | None = "--envs"
  envs_many: bool = True
  env: tuple[tuple[str, str], ...] = ()

  def with_envs(self, envs: list[int] | None) -> list[Command]:
    """The call with its batch sizes replaced by `envs` (several calls if it takes one)."""
    if not envs or self.envs_flag is None:
      return [self]
    head, tail = list(self.args), []
    if self.envs_flag in head:
      i = head.index(self.envs_flag)
      j = i + 1
      while j < len(head) and not head[j].startswith("--"):
        j += 1
      head, tail = head[:i], head[j:]
    groups = [envs] if self.envs_many else [[n] for n in envs]
    return [
      dataclasses.replace(self, args=(*head, self.envs_flag, *map(str, g), *tail)) for g in groups
    ]

  def argv(self, out: str, tmp: str) -> list[str]:
    args = [a.replace(TMP, tmp) for a in self.args]
    return [sys.executable, str(HERE / self.script), *args, "--json", out]

  def shell(self, out: str, tmp: str) -> str:
    env = " ".join(f"{k}={shlex.quote(v)}" for k, v in self.env)
    cmd = shlex.join(self.argv(out, tmp)).replace(sys.executable, "python", 1)
    cmd = cmd.replace(str(HERE) + "/", "benchmarks/", 1)
    return (env + " " if env else "") + cmd


def _c(script, *args, timeout_s, **kw) -> Command:
  return Command(script, tuple(str(a) for a in args), timeout_s, **kw)


PHYSICS, ENV, TRAIN, EVAL, PROFILE, BRAX, LEARN = (
  "physics_throughput.py",
  "env_throughput.py",
  "train_throughput.py",
  "eval_throughput.py",
  "step_breakdown.py",
  "brax_sac.py",
  "time_to_target.py",
)
# step_breakdown's solver and precision variants: the env step and mjx.forward only.
_VARIANTS = (
  ("--ls-iterations", 8),  # the MJCF's line-search cap before d00e22d
  ("--iterations", 4),
  ("--tolerance", "1e-6"),
  ("--precision", "default"),  # XLA's default matmul precision (TF32 on recent NVIDIA GPUs)
)
_BRAX_CPU = ("--num-envs", 8, "--env-steps", 3200, "--updates-per-step", 2, "--batch-size", 64)
_BRAX_CPU += ("--eval-envs", 8, "--replay-size", 20000)

_EVAL_GPU = ("--episodes", 1000, "--seconds", 30)
_AUTOTUNE = (("XLA_FLAGS", "--xla_gpu_autotune_level=4"),)


def _eval_pair(size: tuple, timeout_s: float) -> list[Command]:
  """eval_throughput twice on one compile cache: empty (a fresh machine), then as it was left."""
  return [
    _c(EVAL, *size, "--compile-cache", f"{TMP}/eval_cache", timeout_s=timeout_s, envs_flag=None)
  ] * 2


SUITES: dict[str, tuple[str, dict[str, list[Command]]]] = {
  "physics": (
    "physics steps/s of the dock scene, batched MJX against C MuJoCo on the host's cores",
    {
      "tiny": [_c(PHYSICS, "--envs", 4, "--target-s", 1, "--check-substeps", 10, timeout_s=300)],
      "cpu": [_c(PHYSICS, "--envs", 1, 64, 512, timeout_s=900)],
      "gpu": [_c(PHYSICS, "--envs", 1024, 4096, 16384, timeout_s=540)],
    },
  ),
  "env": (
    "DockGraspEnv.step (IK, 20 substeps with hull forcing, obs, reward): control steps/s",
    {
      "tiny": [_c(ENV, "--envs", 8, "--target-s", 1, timeout_s=300)],
      "cpu": [_c(ENV, "--envs", 1, 64, 512, timeout_s=600)],
      "gpu": [_c(ENV, "--envs", 1024, 4096, 8192, 16384, timeout_s=420)],
    },
  ),
  "train": (
    "the jitted SAC epoch: env steps/s and gradient steps/s per (num_envs, updates per step)",
    {
      "tiny": [
        _c(TRAIN, "--preset", "smoke", "--envs", 8, "--updates", 2, "--epochs", 1, timeout_s=400)
      ],
      "cpu": [
        _c(TRAIN, "--preset", "cpu", "--envs", 256, "--updates", 32, "--epochs", 1, timeout_s=900),
        _c(TRAIN, "--preset", "cpu", "--envs", 64, "--updates", 16, "--epochs", 1, timeout_s=900),
      ],
      "gpu": [
        _c(TRAIN, "--preset", "fast", "--envs", 256, "--updates", 32, "--epochs", 4, timeout_s=300),
        _c(
          TRAIN, "--preset", "fast", "--envs", 2048, "--updates", 16, "--epochs", 2, timeout_s=300
        ),
        _c(
          TRAIN,
          "--preset",
          "fast",
          "--envs",
          1024,
          4096,
          "--updates",
          16,
          "--epochs",
          2,
          timeout_s=420,
        ),
        _c(
          TRAIN, "--preset", "fast", "--envs", 2048, "--updates", 64, "--epochs", 2, timeout_s=300
        ),
      ],
    },
  ),
  "eval": (
    "the shipped policy's evaluation over 3 sea states: cold call (empty compile cache), then "
    "a fresh process with the cache it left (GPU: then XLA's default autotuning, no cache)",
    {
      "tiny": _eval_pair(("--episodes", 2, "--seconds", 0.5), 300),
      "cpu": _eval_pair(("--episodes", 8, "--seconds", 2), 400),
      "gpu": [
        *_eval_pair(_EVAL_GPU, 240),
        # eval.py turns GPU autotuning off; this is XLA's default level
        _c(EVAL, *_EVAL_GPU, timeout_s=240, envs_flag=None, env=_AUTOTUNE),
      ],
    },
  ),
  "profile": (
    "where the env step's time goes (step_breakdown's parts), then the step under other "
    "solver options and matmul precision",
    {
      "tiny": [
        _c(
          PROFILE,
          "--envs",
          4,
          "--parts",
          "env_step",
          "control",
          "hull_xfrc",
          "--target-s",
          0.5,
          timeout_s=400,
        ),
      ],
      "cpu": [
        _c(PROFILE, "--envs", 64, "--target-s", 2, timeout_s=900),
        _c(
          PROFILE,
          "--envs",
          64,
          "--parts",
          "env_step",
          "forward",
          "--ls-iterations",
          8,
          "--target-s",
          2,
          timeout_s=300,
        ),
      ],
      "gpu": [
        _c(PROFILE, "--envs", 16384, "--target-s", 2, timeout_s=420),
        *(
          _c(
            PROFILE,
            "--envs",
            16384,
            "--parts",
            "env_step",
            "forward",
            flag,
            value,
            "--target-s",
            2,
            timeout_s=200,
          )
          for flag, value in _VARIANTS
        ),
      ],
    },
  ),
  "learn": (
    "time to the target per preset: train each seed as a user would, then 1000 static episodes",
    {
      "tiny": [
        _c(
          LEARN,
          *("--preset", "smoke", "--seeds", 0, "--target", 0.5, "--episodes", 8),
          *("--out-dir", f"{TMP}/ttt"),
          timeout_s=900,
          envs_flag=None,
        )
      ],
      "cpu": [
        _c(
          LEARN,
          *("--preset", "cpu", "--seeds", 0, 1, 2, "--target", 0.95, "--episodes", 1000),
          *("--out-dir", f"{TMP}/ttt"),
          timeout_s=3600,
          envs_flag=None,
        )
      ],
      "gpu": [
        _c(
          LEARN,
          *("--preset", "fast", "--seeds", 0, 1, 2, 3, 4, "--target", 0.95, "--episodes", 1000),
          *("--out-dir", f"{TMP}/ttt"),
          timeout_s=1800,
          envs_flag=None,
        )
      ],
    },
  ),
  "brax": (
    "brax's SAC beside ours on the same task: wall time and env steps to 50 / 80 / 93% success",
    {
      "tiny": [
        _c(
          BRAX,
          "--preset",
          "smoke",
          "--num-envs",
          8,
          "--env-steps",
          160,
          "--eval-envs",
          4,
          timeout_s=900,
          envs_flag="--num-envs",
          envs_many=False,
        ),
      ],
      "cpu": [_c(BRAX, *_BRAX_CPU, timeout_s=1500, envs_flag="--num-envs", envs_many=False)],
      "gpu": [
        _c(
          BRAX,
          "--env-steps",
          3_000_000,
          side,
          timeout_s=570,
          envs_flag="--num-envs",
          envs_many=False,
        )
        for side in ("--no-ours", "--no-brax")
      ],
    },
  ),
}
DEFAULT_SUITES = ("physics", "env", "train", "eval", "profile")


def build_parser() -> argparse.ArgumentParser:
  p = argparse.ArgumentParser(
    description=__doc__.split("\n\n")[0],
    epilog="suites: " + ", ".join(SUITES) + f"; 'all' = {' '.join(DEFAULT_SUITES)} learn brax",
  )
  p.add_argument("suites", nargs="*", help=f"suites to run (default: {' '.join(DEFAULT_SUITES)})")
  p.add_argument("--scale", choices=("auto", *SCALES), default="auto", help="sizes (see above)")
  p.add_argument("--envs", type=int, nargs="+", default=None, help="replace the batch sizes")
  p.add_argument("--out", default="benchmarks/results.jsonl", help="JSON-lines file appended to")
  p.add_argument("--timeout", type=float, default=None, help="per-command limit, s (replaces)")
  p.add_argument(
    "--deadline",
    type=float,
    default=None,
    help="limit of the whole run, s: a command gets at most what is left, none starts with "
    "less than --min-left",
  )
  p.add_argument("--min-left", type=float, default=30.0, help="see --deadline, s")
  p.add_argument("--dry-run", action="store_true", help="print the commands, run nothing")
  p.add_argument("--list", action="store_true", help="list the suites and their commands")
  return p


def detect_scale() -> str:
  """`gpu` when jax's default backend (probed in a child process) is not the CPU, else `cpu`."""
  probe = "import jax; print(jax.default_backend())"
  try:
    res = subprocess.run(
      [sys.executable, "-c", probe], capture_output=True, text=True, timeout=120, check=True
    )
    backend = res.stdout.strip().splitlines()[-1]
  except (OSError, subprocess.SubprocessError, IndexError):
    return "cpu"
  return "cpu" if backend == "cpu" else "gpu"


def plan(suites: list[str], scale: str, envs: list[int] | None) -> list[tuple[str, Command]]:
  out = []
  for name in suites:
    for cmd in SUITES[name][1][scale]:
      out += [(name, c) for c in cmd.with_envs(envs)]
  return out


def count_lines(path: pathlib.Path) -> int:
  try:
    with open(path, "rb") as f:
      return sum(1 for _ in f)
  except OSError:
    return 0


def run_one(cmd: Command, out: str, tmp: str, limit: float) -> tuple[str, float]:
  """Runs one command in its own process group; returns (status, seconds)."""
  env = {**os.environ, "PYTHONUNBUFFERED": "1", **dict(cmd.env)}
  t0 = time.monotonic()
  proc = subprocess.Popen(cmd.argv(out, tmp), cwd=_common.REPO, env=env, start_new_session=True)
  try:
    rc = proc.wait(timeout=limit)
  except subprocess.TimeoutExpired:
    for sig, grace in ((signal.SIGTERM, 15), (signal.SIGKILL, 15)):
      try:
        os.killpg(proc.pid, sig)
      except ProcessLookupError:
        break
      try:
        proc.wait(timeout=grace)
        break
      except subprocess.TimeoutExpired:
        continue
    return f"timeout ({limit:.0f} s)", time.monotonic() - t0
  except KeyboardInterrupt:
    os.killpg(proc.pid, signal.SIGTERM)
    proc.wait()
    raise
  return ("ok" if rc == 0 else f"exit {rc}"), time.monotonic() - t0


def list_suites(scale: str | None) -> None:
  for name, (what, by_scale) in SUITES.items():
    print(f"{name:8s} {what}")
    for s in (scale,) if scale else SCALES:
      for cmd in by_scale[s]:
        print(f"  [{s}] {cmd.shell('OUT', '<tmp>')}")


def main(argv: list[str] | None = None) -> int:
  args = build_parser().parse_args(argv)
  if args.list:
    list_suites(None if args.scale == "auto" else args.scale)
    return 0
  suites = args.suites or list(DEFAULT_SUITES)
  if "all" in suites:
    suites = [*DEFAULT_SUITES, "learn", "brax"]
  unknown = [s for s in suites if s not in SUITES]
  if unknown:
    print(f"error: unknown suite(s) {unknown}; known: {', '.join(SUITES)}", file=sys.stderr)
    return 2
  if args.envs and min(args.envs) < 1:
    print("error: --envs must be >= 1", file=sys.stderr)
    return 2
  scale = detect_scale() if args.scale == "auto" else args.scale
  out = str(pathlib.Path(args.out).resolve())
  todo = plan(suites, scale, args.envs)
  if args.dry_run:
    print(f"# scale {scale}: {len(todo)} commands")
    for name, cmd in todo:
      limit = args.timeout or cmd.timeout_s
      print(f"[{name}, {limit:.0f} s] {cmd.shell(out, '<tmp>')}")
    return 0

  print(
    f"benchmarks/run.py: {' '.join(suites)} at scale {scale}, git {_common.git_sha()}, -> {out}"
  )
  tmp = tempfile.mkdtemp(prefix="dockgrasp-bench-")
  end = None if args.deadline is None else time.monotonic() + args.deadline
  summary = []
  try:
    for i, (name, cmd) in enumerate(todo, 1):
      limit = args.timeout or cmd.timeout_s
      if end is not None:
        left = end - time.monotonic()
        if left < args.min_left:
          summary.append((name, cmd, f"skipped ({left:.0f} s left)", 0.0, 0))
          continue
        limit = min(limit, left)
      print(f"\n== [{i}/{len(todo)} {name}, limit {limit:.0f} s] {cmd.shell(out, tmp)}", flush=True)
      before = count_lines(pathlib.Path(out))
      status, secs = run_one(cmd, out, tmp, limit)
      summary.append((name, cmd, status, secs, count_lines(pathlib.Path(out)) - before))
  finally:
    shutil.rmtree(tmp, ignore_errors=True)
  print(f"\n{'suite':8s} {'status':18s} {'wall s':>7s}  lines  command")
  for name, cmd, status, secs, lines in summary:
    print(f"{name:8s} {status:18s} {secs:7.0f}  {lines:5d}  {cmd.shell(out, '<tmp>')}")
  print(f"results: {out}")
  return 0 if all(s == "ok" for _, _, s, _, _ in summary) else 1


if __name__ == "__main__":
  sys.exit(main())
