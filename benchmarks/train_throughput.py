"""Training throughput: env steps/s and gradient updates/s of the jitted SAC epoch.

  python benchmarks/train_throughput.py --preset smoke --envs 8 16 --updates 2 8          # CPU
  python benchmarks/train_throughput.py --preset fast --envs 1024 2048 4096 --updates 16 64 128

For every (num_envs, updates_per_step) pair: builds the preset's Trainer with those two values,
compiles one epoch ahead of time (reset all envs + a lax.scan over the horizon of act, step,
insert and k gradient updates), runs it once to warm up, then times `--epochs` epochs. Prints a
table and appends one JSON line per pair. On the CPU, DOCKGRASP_CPU_DEVICES=1 vs the default (one
XLA device per core) compares one device with all. Time to 93% training success is measured by
`train.py` itself (its summary and metrics.jsonl), not here.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import _common  # noqa: E402


def build_parser() -> argparse.ArgumentParser:
  p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
  p.add_argument("--preset", default="smoke", help="train preset (paper | fast | cpu | smoke)")
  p.add_argument("--envs", type=int, nargs="+", default=[8, 16])
  p.add_argument("--updates", type=int, nargs="+", default=[2, 8], help="updates per env step")
  p.add_argument("--epochs", type=int, default=2, help="timed epochs per pair (after one warm-up)")
  p.add_argument("--json", default="benchmarks/results.jsonl")
  return p


def main(args) -> int:
  from dockgrasp_mjx import presets, xla_flags

  xla_flags.set_cpu_flags()
  import jax

  from dockgrasp_mjx.agents.sac import trainer as trainer_lib

  if args.epochs < 1:
    raise SystemExit("--epochs must be >= 1")
  base = presets.train_preset(args.preset)
  dev = _common.device_info()
  rows = []
  for n in args.envs:
    for k in args.updates:
      cfg = dataclasses.replace(
        base,
        num_envs=n,
        updates_per_step=k,
        warmup_steps=0,
        replay_size=max(base.replay_size, n * base.env.horizon),
      )
      tr = trainer_lib.Trainer(cfg)  # over the devices the sizes split evenly over
      ts = tr.init(jax.random.PRNGKey(0))
      t0 = time.time()
      epoch = tr.epoch.lower(ts).compile()
      compile_s = time.time() - t0
      ts, m = epoch(ts)
      jax.block_until_ready(m)
      g0 = int(ts.sac.grad_steps)
      t0 = time.time()
      for _ in range(args.epochs):
        ts, m = epoch(ts)
      jax.block_until_ready(m)
      run_s = time.time() - t0
      env_steps = args.epochs * cfg.epoch_env_steps
      grads = int(ts.sac.grad_steps) - g0
      row = {
        **_common.row_head("train_throughput", dev),
        "config": {
          "preset": args.preset,
          "num_envs": n,
          "updates_per_step": k,
          "batch_size": cfg.sac.batch_size,
          "horizon": cfg.env.horizon,
          "substeps": cfg.env.n_substeps,
          "scene": cfg.env.sim.scene,
          "devices": len(tr.devices),
          "num_groups": tr.G,
        },
        "epochs": args.epochs,
        "compile_s": round(compile_s, 2),
        "run_s": round(run_s, 3),
        "env_steps_per_s": round(env_steps / run_s, 1),
        "grad_steps_per_s": round(grads / run_s, 1),
        "physics_steps_per_s": round(env_steps * cfg.env.n_substeps / run_s, 1),
      }
      rows.append(row)
      print(
        f"envs {n:6d}, {k:4d} updates/step: compile {compile_s:6.1f} s, "
        f"{row['env_steps_per_s']:12,.0f} env steps/s, {row['grad_steps_per_s']:10,.0f} "
        f"gradient steps/s ({args.epochs} epochs, {run_s:.2f} s)",
        flush=True,
      )
  _common.finish(args.json, rows, dev)
  return 0


if __name__ == "__main__":
  sys.exit(main(build_parser().parse_args()))
