"""The training run's final evaluation under its two seedings: the one before 0.5
(split(PRNGKey(seed + 7), 3)[i] for the i-th sea state) and `evaluate()`'s (fold_in(PRNGKey(seed
+ 7), sea_state)), on the shipped policy at mbzirc sea states 0-2; the rates should agree within
their Wilson intervals.

  dockgrasp study final_eval_seeding --episodes 1000     # ~4 min on one H100
"""

from __future__ import annotations

import argparse
import json
import sys
import time

from dockgrasp_mjx import xla_flags


def build_parser() -> argparse.ArgumentParser:
  p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
  p.add_argument("--episodes", type=int, default=1000)
  p.add_argument("--json", default="final_eval_seeding.json")
  return p


def main(argv: list[str] | None = None) -> int:
  args = build_parser().parse_args(sys.argv[1:] if argv is None else argv)
  xla_flags.set_cpu_flags()
  xla_flags.set_eval_flags()
  import jax

  from dockgrasp_mjx import config, resources
  from dockgrasp_mjx.evaluation import evaluate, rollouts
  from dockgrasp_mjx.evaluation.policies import actor_policy
  from dockgrasp_mjx.run import checkpoints

  nets, params, meta = checkpoints.load_policy(resources.policy_dir(resources.STATIC_POLICY))
  env = config.from_dict(config.EnvConfig, meta["env"])
  policy = actor_policy(nets)
  spec = evaluate.EvalSpec(env=env, episodes=args.episodes, seed=7)  # mbzirc 0-2, 30 s
  spec.validate()
  ss, n = spec.sea_states, spec.episodes
  t0 = time.time()
  keys = dict(zip(ss, jax.random.split(jax.random.PRNGKey(7), len(ss))))
  eps = rollouts.run_sea_states(spec, policy, keys, params=params)
  old = [{"sea_state": s, **rollouts.summarize(eps[s])} for s in ss]
  t1 = time.time()
  new = evaluate.evaluate(spec, [evaluate.Agent("policy", policy, params)]).rows
  out = {
    "device": str(jax.devices()[0]),
    "jax": jax.__version__,
    "episodes": n,
    "split_keys": old,
    "fold_in_keys": new,
    "wall_split_s": round(t1 - t0, 1),
    "wall_fold_in_s": round(time.time() - t1, 1),
  }
  with open(args.json, "w") as f:
    json.dump(out, f, indent=1)
  for o, w in zip(old, new):
    print(
      f"sea state {o['sea_state']}: split {o['successes']}/{n} {o['success_ci95']}, "
      f"fold_in {w['successes']}/{n} {w['success_ci95']}"
    )
  return 0


if __name__ == "__main__":
  sys.exit(main())
