"""Evaluation speed: the shipped policy's episodes at several sea states, cold and compiled.

  python benchmarks/eval_throughput.py --episodes 1000 --seconds 30     # GPU, 3 x 1000 episodes
  python benchmarks/eval_throughput.py --episodes 8 --seconds 2         # CPU, small

Runs `rollouts.run_sea_states` (what `eval.py policy` runs per agent: every sea state in one
compiled rollout) `--repeats` times on the same episodes: the first call is what a fresh
`eval.py` pays (trace + compile + run), later ones the compiled rollout alone. Prints both and
appends one JSON line (git sha, device, versions, config, seconds per call, episodes/s, and the
cold call's seconds of tracing, lowering and XLA compilation from jax.monitoring).
Without --compile-cache the cold call compiles from scratch (a fresh machine); with an empty DIR
twice, the second run's cold call is a later `eval.py` process on the same machine.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import _common  # noqa: E402

SHIPPED = _common.REPO / "policies" / "static_sac_cpu"


def build_parser() -> argparse.ArgumentParser:
  p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
  p.add_argument("--checkpoint", type=pathlib.Path, default=SHIPPED)
  p.add_argument("--episodes", type=int, default=1000, help="per sea state")
  p.add_argument("--sea-states", type=int, nargs="+", default=[0, 1, 2])
  p.add_argument("--wave-model", default="mbzirc")
  p.add_argument("--seconds", type=float, default=30.0)
  p.add_argument("--batch", type=int, default=None, help="default: eval.py's")
  p.add_argument("--repeats", type=int, default=2, help=">= 2: the first is cold")
  p.add_argument(
    "--compile-cache",
    default=None,
    metavar="DIR",
    help="XLA's persistent compilation cache (eval.py's default is on); run twice "
    "on an empty DIR: the second run's cold call is a fresh process's with a "
    "warm cache. Default: no cache",
  )
  p.add_argument("--json", default="benchmarks/results.jsonl")
  return p


def main(args) -> int:
  if args.repeats < 2 or args.episodes < 1:
    print(
      "error: --repeats must be >= 2 (the first call is the cold one) and --episodes >= 1",
      file=sys.stderr,
    )
    return 2
  from dockgrasp_mjx import xla_flags

  xla_flags.set_cpu_flags()
  xla_flags.set_eval_flags()  # eval.py's: no GPU autotuning (XLA_FLAGS=--xla_gpu_autotune_level=N: other)
  if args.compile_cache:
    os.environ["JAX_COMPILATION_CACHE_DIR"] = args.compile_cache
    cache_entries = len(list(pathlib.Path(args.compile_cache).glob("*")))
  else:
    os.environ["JAX_ENABLE_COMPILATION_CACHE"] = "false"
    cache_entries = None
  import jax

  from dockgrasp_mjx import config
  from dockgrasp_mjx.evaluation import evaluate, policies, rollouts
  from dockgrasp_mjx.run import checkpoints

  try:
    nets, params, meta = checkpoints.load_policy(args.checkpoint)
  except (FileNotFoundError, ValueError) as e:
    print(f"error: {e}", file=sys.stderr)
    return 2
  base = config.from_dict(config.EnvConfig, meta["env"])
  policy = policies.actor_policy(nets)
  dev = _common.device_info()
  key = jax.random.PRNGKey(0)
  keys = {ss: jax.random.fold_in(key, ss) for ss in args.sea_states}
  spec = evaluate.EvalSpec(
    env=base,
    sea_states=tuple(args.sea_states),
    wave_model=args.wave_model,
    episodes=args.episodes,
    seconds=args.seconds,
    batch=args.batch,
  )
  calls, success = [], []
  cache = rollouts.RolloutCache()  # the repeats after the first run the compiled rollout
  for i in range(args.repeats):
    t0 = time.time()
    with _common.CompileTimes() as ct:
      eps = rollouts.run_sea_states(spec, policy, keys, params=params, cache=cache)
    calls.append(time.time() - t0)
    if i == 0:
      cold_parts = ct.summary()
    success.append([float(eps[ss].success.mean()) for ss in args.sea_states])
  # Bitwise equal on the CPU; on an H100 (2026-12-15) repeated calls on the same episodes gave
  # different success rates: reported, not fatal (the timing is what this script measures).
  deterministic = all(r == success[0] for r in success)
  if not deterministic:
    print(
      f"warning: repeated calls on the same episodes disagree: success {success}", file=sys.stderr
    )
  n = args.episodes * len(args.sea_states)
  warm = min(calls[1:])
  steps = n * round(args.seconds / base.ctrl_dt)
  ck = args.checkpoint.resolve()
  row = {
    **_common.row_head("eval_throughput", dev),
    "config": {
      "checkpoint": str(ck.relative_to(_common.REPO))
      if ck.is_relative_to(_common.REPO)
      else str(args.checkpoint),
      "episodes_per_sea_state": args.episodes,
      "sea_states": args.sea_states,
      "wave_model": args.wave_model,
      "seconds": args.seconds,
      "batch": rollouts.default_batch(n, args.batch),
      "compile_cache": bool(args.compile_cache),
      "compile_cache_entries_before": cache_entries,
      "xla_flags": os.environ.get("XLA_FLAGS", ""),
    },
    "episodes": n,
    "cold_s": round(calls[0], 2),
    "compiled_s": round(warm, 2),
    "calls_s": [round(c, 2) for c in calls],
    "compile_s_estimate": round(calls[0] - warm, 2),
    "episodes_per_s_compiled": round(n / warm, 1),
    "control_steps_per_s_compiled": round(steps / warm, 1),
    "success": success[0],
    "success_per_call": success,
    "repeats_agree": deterministic,
    "cold_compile_parts": cold_parts,
  }
  cached = f"; cache had {cache_entries} entries" if args.compile_cache else ""
  print(
    f"{n} episodes ({args.episodes} x sea states {args.sea_states}, {args.seconds:g} s, "
    f"{args.wave_model}): cold {calls[0]:.1f} s (trace + compile + run{cached}), compiled {warm:.1f} s "
    f"({n / warm:,.0f} episodes/s, {steps / warm:,.0f} control steps/s); success {success[0]}"
  )
  print(
    "cold call: trace {trace_s} s, lowering {lower_s} s, XLA compile {backend_compile_s} s "
    "({compiles} programs)".format(**cold_parts)
  )
  _common.finish(args.json, [row], dev)
  return 0


if __name__ == "__main__":
  sys.exit(main(build_parser().parse_args()))
