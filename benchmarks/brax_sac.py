"""Brax's own SAC against ours on DockGraspEnv: eval success against env steps and wall time.

  # CPU smoke (2-core VM: ~7 min, 5 of them compiling; nothing is learned at this size, it
  # checks the plumbing end to end)
  python benchmarks/brax_sac.py --num-envs 8 --env-steps 3200 --updates-per-step 2 \
    --batch-size 64 --eval-envs 8 --replay-size 20000 --json /tmp/brax_sac.jsonl
  # H100, the fast preset's size before 0.7.0 (2048 envs, 16 updates/step, batch 1024, 1024
  # eval episodes), 3M env steps = 15 epochs: one side per call, each expected to take ~4-6 min
  # (not yet measured)
  python benchmarks/brax_sac.py --env-steps 3000000 --num-envs 2048 --updates-per-step 16 \
    --replay-size 2000000 --eval-envs 1024 --no-ours
  python benchmarks/brax_sac.py --env-steps 3000000 --num-envs 2048 --updates-per-step 16 \
    --replay-size 2000000 --eval-envs 1024 --no-brax

Both sides train in the `--preset` (default `fast`) task: the static scene of `TrainConfig.env`,
horizon 100 control steps, and run the same number of envs, gradient steps per batched env step,
batch size, learning rate, replay size and warm-up, for the same env-step budget (`--env-steps`
rounded up to whole epochs of `num_envs * horizon` steps, our trainer's unit). Each side records,
at every evaluation, (wall time since its start, env steps, eval success); the wall time includes
building the env, compiling and evaluating. The summary gives time and env steps to 50 / 80 / 93 %
eval success and the final success; one JSON line per side goes to `--json`.

What is measured
  * Ours: `Trainer(cfg)`, `init`, the epoch compiled ahead of time, then epochs (one episode of
    every env each) with `Trainer.evaluate` after each, as `train_loop.train` does, but without
    its run folder, checkpoints, logs and final dock evaluation (none of which brax does either).
    Eval success = `TrainingEval.success` (run/train_eval.py): deterministic policy tanh(mean), `eval_envs` fresh
    training episodes of `horizon` steps, success (grasped and lifted >= 20 cm,
    `metrics["success"]`) at the episode's last step.
  * Brax: `brax.training.agents.sac.train.train` on `BraxTaskAdapter(registry.make(cfg.env))`,
    with brax's own wrapping (`envs.training.wrap`: vmap, EpisodeWrapper(episode_length=horizon,
    action_repeat=1), AutoResetWrapper) and its `Evaluator` (`deterministic_eval=True`,
    `num_eval_envs=eval_envs`, fresh resets per evaluation, `horizon` steps). The evaluator sums
    every metric over an episode (up to and including its done step), so the per-step success would
    give "steps in success". The adapter therefore adds the metric `success_end` = success on the
    step the episode ends (time-out or terminal), whose episode sum is the success at the last step,
    a rate in [0, 1]: `eval/episode_success_end` is the same quantity as our eval success.
    Brax evaluates once before training too (env steps 0). Its first `min_replay_size` env steps
    (prefill) are counted in its env steps, like our warm-up.
  * compile_s: the union of the time spans of JAX's tracing, lowering and XLA-compile events
    (`jax.monitoring`) during that side's run, every jitted function included (brax compiles its
    prefill, training epoch and evaluation separately; ours the epoch and the evaluation).
    run_s = wall_s - compile_s.

Why the adapter: our env counts its own steps in `info["steps"]` and ends an episode at the horizon
itself (done = 1, `info["truncation"]` = 1). Under brax's EpisodeWrapper, which keeps its count in
the same key, the count would advance twice per step (episodes of 50 steps), and the wrapper
would read our time-out as a terminal (its truncation = 1 - done = 0). The adapter undoes our
env's step increment and reports done only for true terminals (cube off the support, non-finite
state), so the EpisodeWrapper alone times episodes out (truncation = 1 there, as ours).

Parameter mapping (brax argument = our preset's value)
  discounting = gamma (0.98); learning_rate = lr (actor and critics); reward_scaling =
  reward_scale (1); tau = tau (0.005); batch_size; grad_updates_per_step = updates_per_step (same
  meaning: gradient steps per batched env step); max_replay_size = replay_size; min_replay_size =
  warmup_steps * num_envs (our warm-up, 10 batched steps); normalize_observations = normalize_obs;
  network_factory = make_sac_networks(hidden_layer_sizes=actor_hidden) (3 x 256, ReLU; brax has
  one size list for actor and critic, so they must agree); deterministic_eval = True;
  num_evals = epochs + 1 (one evaluation per epoch of ours, plus brax's initial one).
Remaining differences (brax 0.14.2 has no argument for them)
  * Temperature: brax starts at alpha = 1 (ours init_alpha 0.5), targets entropy -|A|/2 = -2.5
    (ours -|A| = -5) and uses Adam lr 3e-4 for it (ours: learning_rate; equal in `fast`).
  * Update order: brax updates alpha, then the critics, then the actor against the critics
    before this step's update; ours critics, actor (against the new critics), then alpha.
  * Warm-up actions: brax prefills with its initial stochastic policy, ours with uniform random.
  * Time-outs: brax drops truncated transitions from the critic loss (its next obs is the reset
    obs); ours keeps them and bootstraps from the true next obs. Brax's critic loss is the mean
    over both critics (ours the sum: a factor 2).
  * Resets: brax's AutoResetWrapper restarts a finished env from that env's first initial state,
    so training sees `num_envs` fixed cube poses; ours draws a fresh pose for every env each
    epoch. Brax's envs reset one by one after terminals; ours all together at epoch ends.
  * Policy head: brax scale = softplus(x) + 0.001, lecun-uniform init; ours exp(clip(log_std,
    -5, 2)), flax's lecun-normal. Brax's observation normaliser does not clip (ours to +-10).
  * Several GPUs: brax pmaps over all local devices; ours shards over `num_groups` groups.

jax shims (`install_jax_shims`, this process only): brax 0.14.2 calls `jax.device_put_replicated`
(to place its initial training state), which jax 0.10 removed (0.10.2 here, 0.11 on the GPU host).
The shim stacks each leaf along a new leading axis of len(devices) and places it with a
NamedSharding over those devices, on the mesh jax's pmap itself builds for brax's axis name "i".
With a mesh of another name the shardings of brax's donated evaluation state drifted between two
meshes and its jitted evaluation recompiled at every evaluation (~45 s each on the CPU); now it
compiles twice (its first, pre-training call starts from an unsharded reset state). A stub
`jax.experimental.pjit` module is added only if jax lacks it (brax imports it; SAC never calls it).
No other removed API was reached on SAC's path with jax 0.10.2 (brax's other
`device_put_replicated` callers, `pmap.bcast_local_devices`, PPO and APG, would use the same shim).
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.metadata
import importlib.util
import math
import os
import sys
import time
import types

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import _common  # noqa: E402

from dockgrasp_mjx import xla_flags  # noqa: E402  (no jax import)

xla_flags.set_cpu_flags()  # before jax is imported: MJX on XLA:CPU 0.10 is ~100x faster

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
from brax.envs import base as brax_base  # noqa: E402

from dockgrasp_mjx import config, presets  # noqa: E402
from dockgrasp_mjx.envs import registry  # noqa: E402

THRESHOLDS = (0.5, 0.8, 0.93)
BRAX_PMAP_AXIS = "i"  # brax.training.agents.sac.train._PMAP_AXIS_NAME
COMPILE_EVENTS = (
  "/jax/core/compile/jaxpr_trace_duration",
  "/jax/core/compile/jaxpr_to_mlir_module_duration",
  "/jax/core/compile/backend_compile_duration",
)


def install_jax_shims() -> list[str]:
  """Puts back the jax APIs that brax 0.14.2 calls and this jax removed; returns their names."""
  installed = []
  if not hasattr(jax, "device_put_replicated"):
    # Removed in jax 0.10; brax's SAC uses it to place the initial training state for its pmap.
    # Same result as the old API: each leaf stacked len(devices) times along a new leading axis,
    # one slice per device. The mesh is the one jax's pmap (now jit + shard_map) builds for
    # brax's axis name "i", so the state and pmap's outputs carry equal shardings: with a mesh
    # of another name, brax's jitted evaluation, whose donated state inherits the policy
    # params' sharding, retraced and recompiled at every evaluation.
    def device_put_replicated(x, devices):
      devices = list(devices)
      mesh = jax.sharding.Mesh(np.array(devices), (BRAX_PMAP_AXIS,))
      sharding = jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec(BRAX_PMAP_AXIS))

      def one(a):
        a = jnp.asarray(a)
        return jax.device_put(jnp.broadcast_to(a, (len(devices),) + a.shape), sharding)

      return jax.tree.map(one, x)

    jax.device_put_replicated = device_put_replicated
    installed.append("device_put_replicated")
  if importlib.util.find_spec("jax.experimental.pjit") is None:
    # brax.training.replay_buffers imports this module (deprecated since jax 0.8) at import
    # time; SAC never calls it (only brax's PjitWrapper does). Present in jax 0.10.2.
    stub = types.ModuleType("jax.experimental.pjit")
    stub.pjit = jax.jit
    sys.modules["jax.experimental.pjit"] = stub
    installed.append("jax.experimental.pjit")
  return installed


class BraxTaskAdapter(brax_base.Wrapper):
  """DockGraspEnv under brax's training wrappers (see the module docstring): the EpisodeWrapper
  owns `info["steps"]` and the time-out; done = terminal only; adds the metric `success_end`."""

  def reset(self, rng: jax.Array) -> brax_base.State:
    s = self.env.reset(rng)
    return s.replace(metrics=dict(s.metrics, success_end=jnp.zeros(())))

  def step(self, state: brax_base.State, action: jax.Array) -> brax_base.State:
    ns = self.env.step(state, action)  # times out itself when info["steps"] + 1 >= horizon
    terminal = ns.done * (1.0 - ns.info["truncation"])
    success_end = ns.metrics["success"] * ns.done  # success on the episode's last step
    info = dict(ns.info, steps=state.info["steps"])  # the EpisodeWrapper adds the step
    # Our step returns a new metrics dict: keep keys added above us (EvalWrapper's "reward").
    metrics = dict(state.metrics, **ns.metrics, success_end=success_end)
    return ns.replace(done=terminal, info=info, metrics=metrics)


class CompileClock:
  """Seconds spent tracing, lowering and compiling (union of jax.monitoring time spans) per side."""

  def __init__(self):
    self.side = None
    self.spans: dict[str, list[tuple[float, float]]] = {}
    jax.monitoring.register_event_time_span_listener(self._on_span)

  def _on_span(self, event, start, end, **kwargs):
    if self.side is not None and event in COMPILE_EVENTS:
      self.spans.setdefault(self.side, []).append((start, end))

  def seconds(self, side: str) -> float:
    total, last = 0.0, -math.inf
    for start, end in sorted(self.spans.get(side, [])):  # nested spans (inner jits) count once
      if end > last:
        total += end - max(start, last)
        last = end
    return total


class StopTraining(Exception):
  """Raised from brax's progress_fn once --stop-at is reached (brax has no early stop)."""


def build_parser() -> argparse.ArgumentParser:
  p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
  p.add_argument("--preset", default="fast", help="train preset the defaults come from")
  p.add_argument("--num-envs", type=int, default=None, help="parallel envs (default: preset)")
  p.add_argument(
    "--env-steps",
    type=int,
    default=3_000_000,
    help="env-step budget of each side, rounded up to whole epochs",
  )
  p.add_argument(
    "--updates-per-step",
    type=int,
    default=None,
    help="gradient steps per batched env step (brax: grad_updates_per_step)",
  )
  p.add_argument("--batch-size", type=int, default=None)
  p.add_argument("--learning-rate", type=float, default=None)
  p.add_argument("--replay-size", type=int, default=None, help="replay capacity (both sides)")
  p.add_argument("--eval-envs", type=int, default=None, help="episodes per evaluation")
  p.add_argument(
    "--num-evals",
    type=int,
    default=None,
    help="brax's num_evals (default: epochs + 1, i.e. our evaluation cadence)",
  )
  p.add_argument(
    "--stop-at",
    type=float,
    default=None,
    help="stop a side once its eval success reaches this (default: full budget)",
  )
  p.add_argument("--seed", type=int, default=0)
  p.add_argument(
    "--brax", action=argparse.BooleanOptionalAction, default=True, help="run brax's SAC"
  )
  p.add_argument(
    "--ours",
    action=argparse.BooleanOptionalAction,
    default=True,
    help="run our SAC (--no-ours: brax only)",
  )
  p.add_argument("--json", default="benchmarks/results.jsonl", help="JSON-lines file ('': none)")
  return p


def train_config(args) -> config.TrainConfig:
  """The preset with the CLI overrides; max_env_steps = the budget in whole epochs."""
  base = presets.train_preset(args.preset)
  pick = lambda v, d: d if v is None else v  # noqa: E731
  sac = dataclasses.replace(
    base.sac,
    batch_size=pick(args.batch_size, base.sac.batch_size),
    learning_rate=pick(args.learning_rate, base.sac.learning_rate),
  )
  cfg = dataclasses.replace(
    base,
    sac=sac,
    num_envs=pick(args.num_envs, base.num_envs),
    updates_per_step=pick(args.updates_per_step, base.updates_per_step),
    replay_size=pick(args.replay_size, base.replay_size),
    eval_envs=pick(args.eval_envs, base.eval_envs),
    seed=args.seed,
    target_success=2.0,
  )
  epochs = max(1, -(-args.env_steps // cfg.epoch_env_steps))
  cfg = dataclasses.replace(cfg, max_env_steps=epochs * cfg.epoch_env_steps)
  cfg.validate(len(jax.local_devices()))
  if cfg.updates_per_step < 1:
    raise SystemExit("--updates-per-step must be >= 1 (brax reshapes its batch by it)")
  if getattr(cfg, "curriculum_env_steps", 0):
    raise SystemExit(
      f"preset {args.preset!r} has a curriculum: brax's reset cannot take its "
      "difficulty; use a preset without one (e.g. fast)"
    )
  if tuple(cfg.sac.actor_hidden) != tuple(cfg.sac.critic_hidden):
    raise SystemExit("brax's make_sac_networks has one hidden_layer_sizes for actor and critic")
  return cfg


def run_brax(cfg: config.TrainConfig, num_evals: int, stop_at, clock: CompileClock) -> dict:
  import functools  # noqa: PLC0415

  from brax.training.agents.sac import (
    networks as sac_networks,  # noqa: PLC0415
    train as sac_train,  # noqa: PLC0415
  )

  curve = []
  t0 = time.time()
  clock.side = "brax"

  def progress(step, metrics):
    row = {
      "wall_s": round(time.time() - t0, 2),
      "env_steps": int(step),
      "eval_success": float(metrics["eval/episode_success_end"]),
      "eval_s": round(float(metrics["eval/epoch_eval_time"]), 2),
    }
    if "training/sps" in metrics:
      row["train_sps"] = round(float(metrics["training/sps"]), 1)
    curve.append(row)
    print(
      f"brax  {row['env_steps']:>11,} env steps  {row['wall_s']:8.1f} s  "
      f"eval success {row['eval_success']:.3f}",
      flush=True,
    )
    if stop_at is not None and row["eval_success"] >= stop_at:
      raise StopTraining

  env = BraxTaskAdapter(registry.make(cfg.env))
  s = cfg.sac
  status = "budget"
  try:
    sac_train.train(
      environment=env,
      num_timesteps=cfg.max_env_steps,
      episode_length=cfg.env.horizon,
      action_repeat=1,
      num_envs=cfg.num_envs,
      num_eval_envs=cfg.eval_envs,
      learning_rate=s.learning_rate,
      discounting=s.gamma,
      seed=cfg.seed,
      batch_size=s.batch_size,
      num_evals=num_evals,
      normalize_observations=s.normalize_obs,
      reward_scaling=s.reward_scale,
      tau=s.tau,
      min_replay_size=cfg.warmup_steps * cfg.num_envs,
      max_replay_size=cfg.replay_size,
      grad_updates_per_step=cfg.updates_per_step,
      deterministic_eval=True,
      network_factory=functools.partial(
        sac_networks.make_sac_networks, hidden_layer_sizes=tuple(s.actor_hidden)
      ),
      progress_fn=progress,
    )
  except StopTraining:
    status = "target"
  clock.side = None
  return {"status": status, "wall_s": time.time() - t0, "curve": curve}


def run_ours(cfg: config.TrainConfig, stop_at, clock: CompileClock) -> dict:
  from dockgrasp_mjx.agents.sac import trainer as trainer_lib  # noqa: PLC0415
  from dockgrasp_mjx.run import train_eval  # noqa: PLC0415

  curve = []
  t0 = time.time()
  clock.side = "ours"
  tr = trainer_lib.Trainer(cfg)
  ev = train_eval.TrainingEval(tr)
  ts = tr.init(jax.random.PRNGKey(cfg.seed))
  epoch_fn = tr.epoch.lower(ts).compile()
  status = "budget"
  while int(ts.env_steps) < cfg.max_env_steps:
    t_epoch = time.time()
    ts, m = epoch_fn(ts)
    m = jax.device_get(m)
    epoch_s = time.time() - t_epoch
    t_eval = time.time()
    success = ev.success(ts, ev.key(int(ts.epoch)))
    row = {
      "wall_s": round(time.time() - t0, 2),
      "env_steps": int(ts.env_steps),
      "eval_success": success,
      "eval_s": round(time.time() - t_eval, 2),
      "train_sps": round(cfg.epoch_env_steps / epoch_s, 1),
      "train_success": float(m["train_success"]),
    }
    curve.append(row)
    print(
      f"ours  {row['env_steps']:>11,} env steps  {row['wall_s']:8.1f} s  "
      f"eval success {success:.3f}",
      flush=True,
    )
    if stop_at is not None and success >= stop_at:
      status = "target"
      break
  clock.side = None
  return {"status": status, "wall_s": time.time() - t0, "curve": curve}


def summarize(result: dict, clock: CompileClock, side: str) -> dict:
  """Thresholds (first evaluation at or above each), final success and the compile split."""
  curve = result["curve"]
  out = {"status": result["status"], "wall_s": round(result["wall_s"], 2)}
  out["compile_s"] = round(clock.seconds(side), 2)
  out["run_s"] = round(result["wall_s"] - out["compile_s"], 2)
  out["env_steps"] = curve[-1]["env_steps"] if curve else 0
  out["final_success"] = curve[-1]["eval_success"] if curve else None
  out["best_success"] = max((r["eval_success"] for r in curve), default=None)
  out["thresholds"] = {}
  for thr in THRESHOLDS:
    hit = next((r for r in curve if r["eval_success"] >= thr), None)
    out["thresholds"][f"{thr:g}"] = (
      None if hit is None else {"env_steps": hit["env_steps"], "wall_s": hit["wall_s"]}
    )
  out["curve"] = curve  # every evaluation: wall_s, env_steps, eval_success, eval_s, train_sps
  return out


def versions() -> dict:
  out = _common.versions()
  for name in ("brax", "flax", "optax"):
    try:
      out[name] = importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
      out[name] = None
  return out


def main(args) -> int:
  if not (args.brax or args.ours):
    raise SystemExit("nothing to run: drop --no-brax or --no-ours")
  shims = install_jax_shims()
  cfg = train_config(args)
  epochs = cfg.max_env_steps // cfg.epoch_env_steps
  num_evals = args.num_evals or epochs + 1
  dev = _common.device_info()
  print(
    f"{args.preset} preset: {cfg.num_envs} envs x {cfg.env.horizon} steps per epoch, "
    f"{epochs} epochs = {cfg.max_env_steps:,} env steps; {cfg.updates_per_step} updates/step, "
    f"batch {cfg.sac.batch_size}, lr {cfg.sac.learning_rate:g}, replay {cfg.replay_size:,}, "
    f"{cfg.eval_envs} eval episodes; brax num_evals {num_evals}; jax shims: "
    f"{', '.join(shims) or 'none'}",
    flush=True,
  )
  clock = CompileClock()
  results = {}
  if args.brax:
    results["brax"] = summarize(run_brax(cfg, num_evals, args.stop_at, clock), clock, "brax")
  if args.ours:
    results["ours"] = summarize(run_ours(cfg, args.stop_at, clock), clock, "ours")
  return report(args, cfg, num_evals, shims, dev, results)


def report(args, cfg, num_evals, shims, dev, results) -> int:
  table = []
  for side, r in results.items():
    row = {
      "impl": side,
      "env_steps": r["env_steps"],
      "wall_s": r["wall_s"],
      "compile_s": r["compile_s"],
      "final": r["final_success"],
      "best": r["best_success"],
    }
    for thr, hit in r["thresholds"].items():
      row[f"t{thr}"] = None if hit is None else hit["wall_s"]
      row[f"s{thr}"] = None if hit is None else hit["env_steps"] / 1e6
    table.append(row)
  cols = [
    ("impl", "impl", "s"),
    ("env_steps", "env steps", ",d"),
    ("wall_s", "wall s", ".1f"),
    ("compile_s", "compile s", ".1f"),
  ]
  for thr in THRESHOLDS:
    cols += [(f"t{thr:g}", f"s to {thr:.0%}", ".1f"), (f"s{thr:g}", f"Msteps to {thr:.0%}", ".2f")]
  cols += [("final", "final success", ".3f"), ("best", "best", ".3f")]
  print(_common.format_table(table, cols))
  if not args.json:
    return 0
  conf = {
    "preset": args.preset,
    "scene": cfg.env.sim.scene,
    "horizon": cfg.env.horizon,
    "substeps": cfg.env.n_substeps,
    "num_envs": cfg.num_envs,
    "env_steps_budget": cfg.max_env_steps,
    "updates_per_step": cfg.updates_per_step,
    "batch_size": cfg.sac.batch_size,
    "learning_rate": cfg.sac.learning_rate,
    "gamma": cfg.sac.gamma,
    "tau": cfg.sac.tau,
    "reward_scale": cfg.sac.reward_scale,
    "hidden": list(cfg.sac.actor_hidden),
    "replay_size": cfg.replay_size,
    "warmup_env_steps": cfg.warmup_steps * cfg.num_envs,
    "eval_envs": cfg.eval_envs,
    "brax_num_evals": num_evals,
    "stop_at": args.stop_at,
    "seed": cfg.seed,
    "jax_shims": shims,
    "xla_flags": os.environ.get("XLA_FLAGS"),
  }
  rows = []
  for side, r in results.items():
    rows.append(
      {
        "benchmark": "brax_sac",
        "git_sha": _common.git_sha(),
        "time": _common.timestamp(),
        "impl": side,
        "device": dev,
        "versions": versions(),
        "command": _common.command(),
        "config": conf,
        **r,
      }
    )
  _common.finish(args.json, rows, dev)
  return 0


if __name__ == "__main__":
  sys.exit(main(build_parser().parse_args()))
