"""Time to a target success per preset: train each seed as a user would, then evaluate it.

  python benchmarks/time_to_target.py --preset cpu --seeds 0 1 2 --target 0.9 --out-dir runs/ttt
  python benchmarks/time_to_target.py --preset fast --seeds 0 1 2 3 4 --target 0.95 \\
      --out-dir runs/ttt_fast -- --max-wall-s 60

For every seed: `dockgrasp train --preset P --seed S --out OUT_DIR/P_seedS [TRAIN ARGS]` in a
fresh process (its wall clock includes start-up and compile), then the deterministic static
evaluation of the exported policy on `--episodes` fresh episodes (`dockgrasp eval policy
--static`, no sea states). One JSON line per seed: the run's env steps, gradient steps, wall,
compile and evaluation seconds, the first in-training evaluation at or above the target (epoch,
env steps, wall), and the final static success with its Wilson interval. A seed whose run folder
already holds a finished run (summary.json) is not trained again: its numbers are read back
(the process wall clock is then the run's own).
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import _common  # noqa: E402


def build_parser() -> argparse.ArgumentParser:
  p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
  p.add_argument("--preset", required=True, help="training preset (e.g. cpu, fast)")
  p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
  p.add_argument(
    "--target", type=float, default=0.95, help="success the in-training eval must reach"
  )
  p.add_argument("--episodes", type=int, default=1000, help="final static evaluation episodes")
  p.add_argument("--out-dir", required=True, help="folder of the runs (one per seed)")
  p.add_argument("--json", default="benchmarks/results.jsonl")
  p.add_argument("train_args", nargs="*", help="after --: more `dockgrasp train` flags")
  return p


def first_at_target(rows: list[dict], target: float) -> dict | None:
  """The first metrics row whose evaluation reached `target` (epoch, env steps, grad steps,
  wall s), None if none did."""
  for r in rows:
    if r.get("eval_success", float("nan")) >= target:
      return {k: r[k] for k in ("epoch", "env_steps", "grad_steps", "wall_s")}
  return None


def static_row(rows: list[dict]) -> dict:
  """The static-scene row of an evaluation's JSON rows."""
  static = [r for r in rows if r.get("scene") == "static"]
  if len(static) != 1:
    raise SystemExit(f"expected one static row in the evaluation, got {len(static)}")
  return static[0]


def _cli(*args: str) -> list[str]:
  return [sys.executable, "-m", "dockgrasp_mjx", *args]


def run_seed(args, seed: int) -> dict:
  from dockgrasp_mjx.run import reporting

  run_dir = pathlib.Path(args.out_dir) / f"{args.preset}_seed{seed}"
  process_s = None
  if not (run_dir / "summary.json").exists():
    if run_dir.exists():
      raise SystemExit(f"{run_dir} holds an unfinished run: resume it or give another --out-dir")
    cmd = _cli("train", "--preset", args.preset, "--seed", str(seed), "--out", str(run_dir))
    cmd += ["--final-eval-episodes", "0", *args.train_args]
    _common.eprint("$", " ".join(cmd[2:]))
    t0 = time.time()
    subprocess.run(cmd, check=True)
    process_s = time.time() - t0
  summary = json.loads((run_dir / "summary.json").read_text())
  stored = json.loads((run_dir / "config.json").read_text())
  rows = reporting.read_metrics(run_dir)
  out_json = run_dir / f"static_eval_{args.episodes}.json"
  if not out_json.exists():
    cmd = _cli("eval", "policy", "--checkpoint", str(run_dir), "--static", "--sea-states")
    cmd += ["--no-baseline", "--episodes", str(args.episodes), "--json", str(out_json)]
    _common.eprint("$", " ".join(cmd[2:]))
    subprocess.run(cmd, check=True)
  ev = static_row(json.loads(out_json.read_text())["rows"])
  return {
    "config": {
      "preset": args.preset,
      "seed": seed,
      "target": args.target,
      "train_command": stored.get("command"),
      "train_git_sha": stored.get("git_sha"),
      "num_envs": stored["config"]["num_envs"],
      "updates_per_step": stored["config"]["updates_per_step"],
      "eval_envs": stored["config"]["eval_envs"],
      "eval_every": stored["config"]["eval_every"],
    },
    "env_steps": summary["env_steps"],
    "grad_steps": summary["grad_steps"],
    "wall_s": summary["wall_s"],
    "process_wall_s": process_s,
    "compile_s": summary["compile_s"],
    "eval_s": summary.get("eval_s"),
    "first_at_target": first_at_target(rows, args.target),
    "static_episodes": ev["episodes"],
    "static_success": ev["success_rate"],
    "static_success_ci95": ev["success_ci95"],
  }


def main(args) -> int:
  from dockgrasp_mjx import xla_flags

  xla_flags.set_cpu_flags()
  dev = _common.device_info()
  rows = []
  for seed in args.seeds:
    rows.append({**_common.row_head("time_to_target", dev), **run_seed(args, seed)})
  print(
    _common.format_table(
      [
        {
          "seed": r["config"]["seed"],
          "wall": r["wall_s"],
          "compile": r["compile_s"],
          "steps": r["env_steps"],
          "hit": None if r["first_at_target"] is None else r["first_at_target"]["wall_s"],
          "static": r["static_success"],
        }
        for r in rows
      ],
      [
        ("seed", "seed", "d"),
        ("wall", "run wall s", ".0f"),
        ("compile", "compile s", ".0f"),
        ("steps", "env steps", ",d"),
        ("hit", f"wall s at eval >= {args.target}", ".0f"),
        ("static", f"static success ({args.episodes} ep)", ".3f"),
      ],
    )
  )
  _common.finish(args.json, rows, dev)
  return 0


if __name__ == "__main__":
  sys.exit(main(build_parser().parse_args()))
