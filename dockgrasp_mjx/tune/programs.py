"""Trials batched into one program: K members of a sweep (trainer.init_members), one compiled
epoch for all, each member a trial with its own learning rate, gamma, tau and seed.

  result = run_program(cfg, slots, decide, refill, stop)

Every `eval_every` epochs (and at a member's budget) each running member's in-training
evaluation goes to `decide(handle, row)`, which says whether it goes on, is pruned or is done.
A freed slot takes a new trial from `refill()` at that epoch boundary: its member starts fresh
(networks, replay, env steps) in place of the old one, so the program keeps every member
learning. A pruned member cannot simply stop costing gradient steps: a vmapped epoch computes
every member whatever its state, so an idle slot would burn the same time for nothing. Once
`refill` has nothing more, freed slots idle and the program ends when no member runs.

A member's cost is its share of the program's wall clock: (epoch + evaluation seconds) / K per
epoch it ran (its `cost_s`, what the `time` objective counts).
"""

from __future__ import annotations

import dataclasses
import functools
import time
from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from dockgrasp_mjx import config, files, signals
from dockgrasp_mjx.agents import registry as agent_registry
from dockgrasp_mjx.run import train_eval

Member = tuple[float, float, float, int]  # (learning rate, gamma, tau, seed)


def member_of(cfg: config.TrainConfig) -> Member:
  """The per-member values of a trial's config (space.MEMBER_FIELDS)."""
  return (cfg.sac.learning_rate, cfg.sac.gamma, cfg.sac.tau, cfg.seed)


@dataclasses.dataclass
class Slot:
  """A running trial in one member of the program.

  Attributes:
    handle: the caller's trial (passed back to decide).
    member: its (learning rate, gamma, tau, seed).
    metrics: its metrics.jsonl (None: not written).
    epochs, env_steps, cost_s: what it has run so far.
  """

  handle: Any
  member: Member
  metrics: Any = None
  epochs: int = 0
  env_steps: int = 0
  cost_s: float = 0.0


@dataclasses.dataclass
class ProgramResult:
  running: list  # handles of the trials still running when a stop was requested
  epochs: int
  compile_s: float
  wall_s: float


def _replace_members(ts, fresh, idx):
  """`ts` with the members at indices `idx` taken from the stacked state `fresh`."""
  return jax.tree.map(lambda a, b: a.at[idx].set(b[idx]), ts, fresh)


def run_program(
  cfg: config.TrainConfig,
  slots: list[Slot],
  decide: Callable[[Any, dict], str],
  refill: Callable[[], Slot | None],
  stop: signals.StopRequest,
  progress: Callable[[str], None] | None = None,
) -> ProgramResult:
  """Trains the K = len(slots) members of a program until none runs, or a stop is requested.

  decide(handle, row) -> "go" | "prune" | "done", with row = {epoch, env_steps, success,
  cost_s, wall_s, last} after each evaluation of that member (last: its budget is spent, so
  "go" is not an answer). refill() -> a new Slot of the same
  program or None. cfg: the trials' shared config (its structure; the members' own values are
  in the slots); cfg.max_env_steps is each member's budget.
  """
  k = len(slots)
  t_start = time.time()
  spec = agent_registry.of(cfg)
  sweep_cfg = dataclasses.replace(cfg, num_groups=1)
  devices = spec.usable_devices(sweep_cfg, k)
  tr = spec.trainer(sweep_cfg, devices=devices, members=k)
  ev = train_eval.TrainingEval(tr)
  members = [s.member for s in slots]  # each member's (lr, gamma, tau, seed), idle ones' last
  ts = tr.init_members(members)
  replace = jax.jit(_replace_members)
  t_c = time.time()
  epoch_fn = signals.run_interruptibly(lambda: tr.epoch.lower(ts).compile())
  signals.run_interruptibly(lambda: ev.compile_members(ts))  # not in the first trials' cost
  compile_s = time.time() - t_c
  stop.in_epochs = True
  live: list[Slot | None] = list(slots)
  epoch = 0
  while any(s is not None for s in live) and stop.requested is None:
    t0 = time.time()
    ts, metrics = signals.run_interruptibly(functools.partial(epoch_fn, ts))
    host = jax.device_get(metrics)  # waits for the epoch (the call above only dispatches it)
    epoch_s = time.time() - t0
    epoch += 1
    steps = np.asarray(jax.device_get(ts.env_steps)).reshape(-1)
    for i, s in enumerate(live):
      if s is not None:
        s.epochs += 1
        s.env_steps = int(steps[i])
    due = [
      s is not None and (s.epochs % cfg.eval_every == 0 or s.env_steps >= cfg.max_env_steps)
      for s in live
    ]
    eval_s = 0.0
    success = None
    if any(due):
      t1 = time.time()
      success = signals.run_interruptibly(functools.partial(ev.success, ts, ev.key(epoch)))
      success = np.atleast_1d(np.asarray(success, np.float64))
      eval_s = time.time() - t1
    share = (epoch_s + eval_s) / k
    replaced = []
    for i, s in enumerate(live):
      if s is None:
        continue
      s.cost_s += share
      row = {
        "epoch": s.epochs,
        "env_steps": s.env_steps,
        "success": float(success[i]) if due[i] else None,
        "cost_s": s.cost_s,
        "wall_s": time.time() - t_start,
        "last": s.env_steps >= cfg.max_env_steps,
      }
      if s.metrics is not None:
        extra = {name: float(np.asarray(v).reshape(-1)[i]) for name, v in host.items()}
        _append(s.metrics, {**row, **extra, "program_epoch": epoch})
      if not due[i]:
        continue
      verdict = decide(s.handle, row)
      if verdict not in ("go", "prune", "done"):
        raise ValueError(f"decide returned {verdict!r}; expected go, prune or done")
      if verdict == "go" and row["last"]:
        raise ValueError("decide returned go for a member whose budget is spent")
      if verdict == "go":
        continue
      live[i] = None
      new = refill() if stop.requested is None else None
      if new is not None:
        live[i], members[i] = new, new.member
        replaced.append(i)
    if replaced:  # the agent's own initial state of the new members (trainer.init_members)
      fresh = tr.init_members(members)
      ts = tr.place(replace(ts, fresh, jnp.asarray(replaced)))
    if progress is not None:
      running = sum(s is not None for s in live)
      best = "" if success is None else f", best evaluation {np.max(success):.2f}"
      progress(f"program epoch {epoch}: {running}/{k} members running{best} ({epoch_s:.0f} s)")
  return ProgramResult(
    running=[s.handle for s in live if s is not None],
    epochs=epoch,
    compile_s=compile_s,
    wall_s=time.time() - t_start,
  )


def _append(path, row: dict) -> None:
  with open(path, "a") as f:
    f.write(files.json_text(row, indent=None) + "\n")
