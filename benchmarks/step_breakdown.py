"""Where a control step's time goes: the env step split into its parts, batched in MJX.

  python benchmarks/step_breakdown.py --envs 64                          # CPU
  python benchmarks/step_breakdown.py --envs 16384                       # GPU
  python benchmarks/step_breakdown.py --envs 16384 --iterations 4 --ls-iterations 8 --precision default
      # the solver and products before 8 iterations (df21450) and float32 products (ec935fa)
  python benchmarks/step_breakdown.py --envs 16384 --parts env_step --ls-iterations 8
      # the line search before d00e22d cut it to 4

Each part is its own jit(vmap(...)) on the same batch of states (reset, then a few random-action
steps, so arms are away from home), timed after its compile:
  env_step     DockGraspEnv.step: IK + 20 physics substeps with hull forcing + observation/reward
  sim_step     Sim.step: the 20 substeps with hull forcing (what env_step adds to it is IK + obs)
  mjx_steps    20 x mjx.step without hull forcing
  forward      20 x mjx.forward (collision, constraints and solver, no integration)
  smooth       20 x mjx.forward's stages before the constraint solver (so solver = forward - smooth)
  position     20 x mjx.fwd_position (kinematics, inertia, collision, constraint rows)
  collision    20 x mjx.collision after kinematics (contact detection alone)
  control      DockGraspEnv.control: top-grasp IK + rate limits
  hull_xfrc    20 x Sim.hull_xfrc (buoyancy, drag, station keeping) on a fixed state
`--iterations` / `--ls-iterations` rebuild the model with another solver cap, `--precision` sets
the physics matmul precision (default: the project's "highest"), so that one run separates the
cost of each: float32 products against XLA's default (TF32 on recent NVIDIA GPUs), the solver's
iteration caps and tolerance. Appends one JSON line per (envs, part).
"""

from __future__ import annotations

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import _common  # noqa: E402

PARTS = (
  "env_step",
  "sim_step",
  "mjx_steps",
  "forward",
  "smooth",
  "position",
  "collision",
  "control",
  "hull_xfrc",
)


def build_parser() -> argparse.ArgumentParser:
  p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
  p.add_argument("--envs", type=int, nargs="+", default=[64])
  p.add_argument("--parts", nargs="+", choices=PARTS, default=list(PARTS))
  p.add_argument("--wave-model", default="mbzirc")
  p.add_argument("--sea-state", type=int, default=2)
  p.add_argument("--iterations", type=int, default=None, help="solver iterations (default: MJCF's)")
  p.add_argument("--ls-iterations", type=int, default=None, help="line-search iterations")
  p.add_argument(
    "--tolerance", type=float, default=None, help="solver tolerance (MJCF: MuJoCo's 1e-8)"
  )
  p.add_argument(
    "--precision",
    default=None,
    choices=("highest", "high", "default"),
    help="physics matmul precision (default: precision.PHYSICS_PRECISION)",
  )
  p.add_argument("--target-s", type=float, default=3.0, help="timed wall per part")
  p.add_argument("--json", default="benchmarks/results.jsonl")
  return p


def main(args) -> int:
  if min(args.envs) < 1:
    print("error: --envs must be >= 1", file=sys.stderr)
    return 2
  from dockgrasp_mjx import xla_flags

  xla_flags.set_cpu_flags()
  import jax
  import jax.numpy as jnp

  from dockgrasp_mjx import config
  from dockgrasp_mjx.envs import registry
  from dockgrasp_mjx.physics import precision
  from dockgrasp_mjx.physics.mjx_import import mjx

  if args.precision is not None:
    precision.PHYSICS_PRECISION = args.precision  # read at trace time by precision.physics
  cfg = config.EnvConfig(
    sim=config.SimConfig(
      scene="dock", waves=config.WaveConfig(model=args.wave_model, sea_state=args.sea_state)
    )
  )
  env = registry.make(cfg)
  sim = env.sim
  opts = {
    "iterations": args.iterations,
    "ls_iterations": args.ls_iterations,
    "tolerance": args.tolerance,
  }
  opts = {name: value for name, value in opts.items() if value is not None}
  for name, value in opts.items():
    setattr(sim.m.opt, name, value)
  if opts:
    sim.mx = mjx.put_model(sim.m, device=jax.local_devices()[0], impl="jax")
  n_sub = cfg.n_substeps
  phys = precision.physics

  def repeat(fn):
    def run(d):
      return jax.lax.scan(lambda d, _: (fn(d), None), d, None, length=n_sub)[0]

    return run

  def smooth(d):
    for stage in (mjx.fwd_position, mjx.fwd_velocity, mjx.fwd_actuation, mjx.fwd_acceleration):
      d = stage(sim.mx, d)
    return d

  def hull_only(d, wave, current):
    def body(acc, _):
      return acc + sim.hull_xfrc(d, wave, current), None

    return jax.lax.scan(body, jnp.zeros((sim.m.nbody, 6)), None, length=n_sub)[0]

  fns = {
    "env_step": lambda s, a: env.step(s, a),
    "sim_step": lambda s, a: sim.step(
      s.pipeline_state, env.control(s.pipeline_state.data, a), n_sub
    ),
    "mjx_steps": lambda s, a: repeat(lambda d: mjx.step(sim.mx, d))(s.pipeline_state.data),
    "forward": lambda s, a: repeat(lambda d: mjx.forward(sim.mx, d))(s.pipeline_state.data),
    "smooth": lambda s, a: repeat(smooth)(s.pipeline_state.data),
    "position": lambda s, a: repeat(lambda d: mjx.fwd_position(sim.mx, d))(s.pipeline_state.data),
    "collision": lambda s, a: repeat(lambda d: mjx.collision(sim.mx, mjx.kinematics(sim.mx, d)))(
      s.pipeline_state.data
    ),
    "control": lambda s, a: env.control(s.pipeline_state.data, a),
    "hull_xfrc": lambda s, a: hull_only(
      s.pipeline_state.data, s.pipeline_state.wave, s.pipeline_state.current
    ),
  }
  dev = _common.device_info()
  rows = []
  for n in args.envs:
    keys = jax.random.split(jax.random.PRNGKey(0), n)
    state = jax.jit(jax.vmap(env.reset))(keys)
    act = jax.random.uniform(jax.random.PRNGKey(1), (n, env.action_size), minval=-1, maxval=1)
    step = jax.jit(jax.vmap(env.step))
    for _ in range(3):
      state = step(state, act)
    jax.block_until_ready(state)
    for part in args.parts:
      f = jax.jit(jax.vmap(phys(fns[part])))
      t0 = time.time()
      compiled = f.lower(state, act).compile()
      compile_s = time.time() - t0
      jax.block_until_ready(compiled(state, act))
      t0 = time.time()
      jax.block_until_ready(compiled(state, act))
      calls = max(3, int(args.target_s / max(time.time() - t0, 1e-6)))
      t0 = time.time()
      for _ in range(calls):
        out = compiled(state, act)
      jax.block_until_ready(out)
      per_call = (time.time() - t0) / calls
      row = {
        **_common.row_head("step_breakdown", dev),
        "config": {
          "scene": "dock",
          "wave_model": args.wave_model,
          "sea_state": args.sea_state,
          "envs": n,
          "substeps": n_sub,
          "iterations": int(sim.m.opt.iterations),
          "ls_iterations": int(sim.m.opt.ls_iterations),
          "tolerance": float(sim.m.opt.tolerance),
          "precision": precision.PHYSICS_PRECISION,
          "xla_flags": os.environ.get("XLA_FLAGS", ""),
        },
        "part": part,
        "envs": n,
        "calls": calls,
        "compile_s": round(compile_s, 2),
        "ms_per_call": round(1e3 * per_call, 3),
        "env_calls_per_s": round(n / per_call, 1),
      }
      rows.append(row)
      print(
        f"envs {n:6d} {part:10s}: {1e3 * per_call:9.2f} ms per batched call "
        f"({n / per_call:12,.0f} env calls/s; compile {compile_s:5.1f} s)",
        flush=True,
      )
  _common.finish(args.json, rows, dev)
  return 0


if __name__ == "__main__":
  sys.exit(main(build_parser().parse_args()))
