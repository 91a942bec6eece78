"""Env throughput: DockGraspEnv.step (IK + physics substeps + hydro + obs/reward), batched in MJX.

  python benchmarks/env_throughput.py --envs 1 64 512                # CPU
  python benchmarks/env_throughput.py --envs 1024 4096 8192 16384    # GPU

Compiles jit(vmap(step)) ahead of time (the compile time is the budgeted "one env step compiles"),
then times repeated calls with random actions. Prints a table and appends one JSON line per size.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import _common  # noqa: E402


def build_parser() -> argparse.ArgumentParser:
  p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
  p.add_argument("--envs", type=int, nargs="+", default=[1, 64, 512])
  p.add_argument("--scene", choices=("dock", "static"), default="dock")
  p.add_argument("--wave-model", default="mbzirc")
  p.add_argument("--sea-state", type=int, default=2)
  p.add_argument(
    "--steps", type=int, default=None, help="timed calls per size (default: ~target-s)"
  )
  p.add_argument("--target-s", type=float, default=5.0)
  p.add_argument("--json", default="benchmarks/results.jsonl")
  return p


def main(args) -> int:
  from dockgrasp_mjx import xla_flags

  xla_flags.set_cpu_flags()
  import jax

  from dockgrasp_mjx import config
  from dockgrasp_mjx.envs import registry

  cfg = config.EnvConfig(
    sim=config.SimConfig(
      scene=args.scene,
      waves=config.WaveConfig(
        model=args.wave_model, sea_state=args.sea_state if args.scene == "dock" else 0
      ),
    )
  )
  env = registry.make(cfg)
  dev = _common.device_info()
  rows = []
  for n in args.envs:
    keys = jax.random.split(jax.random.PRNGKey(0), n)
    state = jax.jit(jax.vmap(env.reset))(keys)
    actions = jax.random.uniform(jax.random.PRNGKey(1), (n, env.action_size), minval=-1, maxval=1)
    step = jax.jit(jax.vmap(env.step), donate_argnums=0)
    t0 = time.time()
    compiled = step.lower(state, actions).compile()
    compile_s = time.time() - t0
    state = compiled(state, actions)
    jax.block_until_ready(state)
    t0 = time.time()
    state = compiled(state, actions)
    jax.block_until_ready(state)
    one = max(time.time() - t0, 1e-6)
    steps = args.steps or max(3, int(args.target_s / one))
    t0 = time.time()
    for _ in range(steps):
      state = compiled(state, actions)
    jax.block_until_ready(state)
    run_s = time.time() - t0
    ctrl = n * steps / run_s
    row = {
      **_common.row_head("env_throughput", dev),
      "config": {
        "scene": args.scene,
        "wave_model": args.wave_model,
        "sea_state": args.sea_state,
        "envs": n,
        "ctrl_dt": cfg.ctrl_dt,
        "sim_dt": cfg.sim.sim_dt,
        "substeps": cfg.n_substeps,
        "xla_flags": os.environ.get("XLA_FLAGS", ""),
      },
      "envs": n,
      "steps": steps,
      "compile_s": round(compile_s, 2),
      "run_s": round(run_s, 3),
      "control_steps_per_s": round(ctrl, 1),
      "physics_steps_per_s": round(ctrl * cfg.n_substeps, 1),
    }
    rows.append(row)
    print(
      f"envs {n:6d}: compile {compile_s:6.1f} s, {ctrl:12,.0f} control steps/s, "
      f"{ctrl * cfg.n_substeps:14,.0f} physics steps/s ({steps} calls, {run_s:.2f} s)",
      flush=True,
    )
  _common.finish(args.json, rows, dev)
  return 0


if __name__ == "__main__":
  sys.exit(main(build_parser().parse_args()))
