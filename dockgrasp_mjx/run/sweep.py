"""Hyperparameter sweeps in one program: seeds x learning rates x gammas x taus, vmapped.

  python train.py sweep --preset smoke --seeds 0-3 --learning-rate 1e-4,3e-4 --out runs/sweep

Every member is a full SAC run with its own envs and replay; the members' states are stacked on a
leading axis and one `jit(vmap(epoch))` advances them all. Writes summary.md / summary.csv (final
deterministic success, mean +- std over seeds, per setting), members.csv (every member's curve and
when it first reached target_success) and member_NN/policy.msgpack (each member's policy, loadable
by `eval.py policy --checkpoint`) with member_NN/checkpoints/ (its SAC state, no replay), from
which `--init-from SWEEP` starts a new sweep's members one to one (e.g. wave-aware fine-tuning of
static seeds: `python train.py sweep --preset cpu_waves_mbzirc --seeds 0-2 --init-from
runs/sweep_cpu`). Members are evaluated every `eval_every` epochs and after the
last (NaN in members.csv between). Stops early once every member has reached target_success.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import itertools
import json
import pathlib
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np

from dockgrasp_mjx import config
from dockgrasp_mjx.run import checkpoints, trainer as trainer_lib


def parse_seeds(text: str) -> list[int]:
  """'0-3' -> [0, 1, 2, 3]; '1,5,7' -> [1, 5, 7]."""
  out = []
  for part in text.split(","):
    part = part.strip()
    if "-" in part:
      lo, hi = part.split("-")
      out += list(range(int(lo), int(hi) + 1))
    elif part:
      out.append(int(part))
  if not out:
    raise ValueError(f"no seeds in {text!r}; use e.g. 0-7 or 0,1,2")
  return out


def parse_floats(text: str | None) -> list[float] | None:
  if text is None:
    return None
  vals = [float(v) for v in text.split(",") if v.strip()]
  if not vals:
    raise ValueError(f"no values in {text!r}; use e.g. 1e-4,3e-4")
  return vals


def member_state(ts, i: int):
  """Member i of a stacked sweep state (every leaf's leading axis indexed)."""
  return jax.tree.map(lambda a: a[i], ts)


def member_sources(init_from: pathlib.Path, n: int) -> list[pathlib.Path]:
  """Where each of n members starts from: a sweep folder gives member i its member_NN (as many
  members as this sweep's), a run folder or checkpoints/epoch_* folder is shared by all."""
  p = pathlib.Path(init_from)
  srcs = sorted(q for q in p.glob("member_[0-9][0-9]") if q.is_dir())
  if not srcs:
    if not p.exists():
      raise FileNotFoundError(
        f"--init-from {p} does not exist; pass a sweep folder (member_NN/), "
        "a run folder or a checkpoints/epoch_* folder"
      )
    return [p] * n
  if len(srcs) != n:
    raise ValueError(
      f"--init-from {p} has {len(srcs)} members, this sweep has {n}; use as many "
      "seeds x settings, or pass one run folder for all"
    )
  return srcs


def start_members_from(init_from: pathlib.Path, ts, n: int):
  """The stacked sweep state `ts` of n members with each member's SAC state (networks, temperature,
  normaliser, optimiser moments) restored from its source (member_sources), keeping this sweep's
  gamma / tau / learning rates; env steps, epochs, keys and replay stay fresh. Returns
  (ts, source paths)."""
  srcs = member_sources(init_from, n)

  def keep_lr(opt, fresh):
    return opt._replace(
      hyperparams={**opt.hyperparams, "learning_rate": fresh.hyperparams["learning_rate"]}
    )

  sacs = []
  for i, src in enumerate(srcs):
    fresh = member_state(ts, i)
    got, _ = checkpoints.restore_networks(src, fresh)
    f = fresh.sac
    sacs.append(
      got.sac.replace(
        hyper=f.hyper,
        actor_opt=keep_lr(got.sac.actor_opt, f.actor_opt),
        critic_opt=keep_lr(got.sac.critic_opt, f.critic_opt),
        alpha_opt=keep_lr(got.sac.alpha_opt, f.alpha_opt),
      )
    )
  sac_state = jax.tree.map(lambda *a: jnp.stack([jnp.asarray(x) for x in a]), *sacs)
  return ts.replace(sac=sac_state), srcs


def run_sweep(
  cfg: config.TrainConfig,
  seeds: list[int],
  lrs: list[float],
  gammas: list[float],
  taus: list[float],
  out: pathlib.Path,
  progress: bool = True,
  command: str = "",
  init_from: pathlib.Path | None = None,
) -> list[dict]:
  """Trains every member; with init_from, each starts from a trained SAC state
  (start_members_from), e.g. wave-aware fine-tuning of a static sweep's seeds. Each member's
  policy and full SAC state (checkpoints/, no replay: `--init-from` this sweep) go to member_NN/."""
  from tqdm import tqdm

  members = list(itertools.product(lrs, gammas, taus, seeds))
  tr = trainer_lib.Trainer(dataclasses.replace(cfg, num_groups=1), devices=jax.local_devices()[:1])
  lr = jnp.array([m[0] for m in members], jnp.float32)
  keys = jnp.stack([jax.random.PRNGKey(m[3]) for m in members])
  ts = jax.jit(jax.vmap(tr.init_state))(keys, lr)
  hyper = ts.sac.hyper.replace(
    gamma=jnp.array([m[1] for m in members], jnp.float32),
    tau=jnp.array([m[2] for m in members], jnp.float32),
  )
  ts = ts.replace(sac=ts.sac.replace(hyper=hyper))
  sources = None
  if init_from is not None:
    ts, sources = start_members_from(init_from, ts, len(members))
    print(f"members start from {', '.join(str(p) for p in dict.fromkeys(sources))}")
  epoch = jax.jit(jax.vmap(tr._epoch), donate_argnums=0)  # pylint: disable=protected-access
  evaluate = jax.jit(jax.vmap(tr.eval_success, in_axes=(0, None)))
  curves = [[] for _ in members]
  t0 = time.time()
  n_epochs = max(1, -(-cfg.max_env_steps // cfg.epoch_env_steps))
  bar = tqdm(
    total=n_epochs, desc=f"sweep of {len(members)} runs", unit="epoch", disable=not progress
  )
  reached = [None] * len(members)  # (epoch, wall s) when a member first reached target_success
  epoch_wall = []  # wall seconds since the start at the end of each epoch (compile included)
  status = "max_env_steps"
  from dockgrasp_mjx.run.loop import StopRequest  # pylint: disable=import-outside-toplevel

  stop = StopRequest()
  with stop.installed():
    for e in range(n_epochs):
      ts, m = epoch(ts)
      jax.block_until_ready(ts)
      over_wall = bool(cfg.max_wall_s) and time.time() - t0 >= cfg.max_wall_s
      last = e == n_epochs - 1 or stop.requested or over_wall
      if (e + 1) % cfg.eval_every == 0 or last:  # the last epoch is always evaluated
        k = jax.random.fold_in(jax.random.PRNGKey(cfg.seed + 1_000_003), e + 1)
        succ = np.asarray(
          evaluate((ts.sac.actor, ts.sac.normalizer), jax.random.split(k, cfg.eval_envs))
        )
      else:
        succ = np.full(len(members), np.nan)
      epoch_wall.append(time.time() - t0)
      for i, s in enumerate(succ):
        curves[i].append(float(s))
        if reached[i] is None and s >= cfg.target_success:
          reached[i] = (e + 1, epoch_wall[-1])
      bar.update(1)
      if not np.isnan(succ).any():
        bar.set_postfix(best=f"{succ.max():.2f}", mean=f"{succ.mean():.2f}")
      if all(r is not None for r in reached):  # every member reached the target: stop
        status = "target"
        break
      if stop.requested:  # Ctrl-C / SIGINT: export what was learnt so far
        status = "interrupted"
        break
      if over_wall:
        status = "wall"
        break
  bar.close()
  n_done = len(curves[0])
  out.mkdir(parents=True, exist_ok=True)
  with (out / "members.csv").open("w", newline="") as f:
    w = csv.writer(f)
    w.writerow(
      ["learning_rate", "gamma", "tau", "seed", "target_epoch", "target_wall_s"]
      + [f"epoch_{i + 1}" for i in range(n_done)]
    )
    for mem, c, r in zip(members, curves, reached):
      w.writerow(list(mem) + (list(r) if r else ["", ""]) + c)
  for i, (lr_i, g_i, tau_i, seed_i) in enumerate(members):  # each member's policy, as train.py's
    member_cfg = dataclasses.replace(
      cfg, seed=seed_i, sac=dataclasses.replace(cfg.sac, learning_rate=lr_i, gamma=g_i, tau=tau_i)
    )
    ts_i = member_state(ts, i)
    checkpoints.save(out / f"member_{i:02d}", ts_i, with_replay=False, keep=1)
    checkpoints.export_policy(
      out / f"member_{i:02d}",
      ts_i,
      member_cfg,
      extra={
        "command": command,
        "init_from": None if sources is None else str(pathlib.Path(sources[i]).resolve()),
        "sweep_member": {"learning_rate": lr_i, "gamma": g_i, "tau": tau_i, "seed": seed_i},
        "target_reached": None
        if reached[i] is None
        else {"epoch": reached[i][0], "wall_s": reached[i][1]},
        "final_eval_success": curves[i][-1],
      },
    )
  rows = []
  for setting in itertools.product(lrs, gammas, taus):
    finals = [c[-1] for mem, c in zip(members, curves) if mem[:3] == setting]
    rows.append(
      {
        "learning_rate": setting[0],
        "gamma": setting[1],
        "tau": setting[2],
        "seeds": len(finals),
        "success_mean": float(np.mean(finals)),
        "success_std": float(np.std(finals)),
      }
    )
  with (out / "summary.csv").open("w", newline="") as f:
    w = csv.DictWriter(f, fieldnames=list(rows[0]))
    w.writeheader()
    w.writerows(rows)
  md = [
    "| learning rate | gamma | tau | seeds | final success (mean ± std) |",
    "|---|---|---|---|---|",
  ]
  md += [
    f"| {r['learning_rate']:g} | {r['gamma']:g} | {r['tau']:g} | {r['seeds']} "
    f"| {r['success_mean']:.3f} ± {r['success_std']:.3f} |"
    for r in rows
  ]
  (out / "summary.md").write_text("\n".join(md) + "\n")
  (out / "sweep.json").write_text(
    json.dumps(
      {
        "config": dataclasses.asdict(cfg),
        "seeds": seeds,
        "wall_s": time.time() - t0,
        "epochs": n_done,
        "env_steps_per_member": n_done * cfg.epoch_env_steps,
        "status": status,
        "epoch_wall_s": epoch_wall,
        "init_from": None if sources is None else [str(p) for p in sources],
        "device": str(jax.devices()[0]),
      },
      indent=2,
    )
    + "\n"
  )
  print("\n".join(md))
  return rows


def main(argv: list[str]) -> int:
  p = argparse.ArgumentParser(prog="train.py sweep", description=__doc__.split("\n\n")[0])
  p.add_argument("--preset", default="smoke")
  p.add_argument("--seeds", default="0-3")
  p.add_argument("--learning-rate", default=None, help="comma list, e.g. 1e-4,3e-4")
  p.add_argument("--gamma", default=None, help="comma list")
  p.add_argument("--tau", default=None, help="comma list")
  p.add_argument("--max-env-steps", type=int, default=None)
  p.add_argument("--num-envs", type=int, default=None)
  p.add_argument("--updates-per-step", type=int, default=None)
  p.add_argument("--replay-size", type=int, default=None)
  p.add_argument(
    "--max-wall-s",
    type=float,
    default=None,
    help="stop after the epoch that passes this many seconds (0 = no limit)",
  )
  p.add_argument(
    "--target-success",
    type=float,
    default=None,
    help="stop once every member's deterministic success reaches this (> 1: no target)",
  )
  p.add_argument("--out", type=pathlib.Path, default=None)
  p.add_argument("--force", action="store_true", help="overwrite an existing sweep folder")
  p.add_argument(
    "--init-from",
    type=pathlib.Path,
    default=None,
    help="start each member from a trained SAC state: a sweep folder (member i from "
    "its member_NN) or one run folder for all, e.g. wave-aware fine-tuning",
  )
  a = p.parse_args(argv)
  try:
    cfg = config.train_preset(a.preset)
    over = {
      k: v
      for k, v in (
        ("max_env_steps", a.max_env_steps),
        ("num_envs", a.num_envs),
        ("max_wall_s", a.max_wall_s),
        ("updates_per_step", a.updates_per_step),
        ("replay_size", a.replay_size),
        ("target_success", a.target_success),
      )
      if v is not None
    }
    cfg = dataclasses.replace(cfg, **over)
    cfg.validate()
    seeds = parse_seeds(a.seeds)
    lrs = parse_floats(a.learning_rate) or [cfg.sac.learning_rate]
    gammas = parse_floats(a.gamma) or [cfg.sac.gamma]
    taus = parse_floats(a.tau) or [cfg.sac.tau]
    for g in gammas:
      dataclasses.replace(cfg.sac, gamma=g).validate()
    if a.init_from is not None:  # before anything compiles
      member_sources(a.init_from, len(seeds) * len(lrs) * len(gammas) * len(taus))
    out = a.out or pathlib.Path("runs") / f"sweep_{a.preset}"
    if out.exists() and any(out.iterdir()) and not a.force:
      raise FileExistsError(f"sweep folder {out} exists; pass --force to overwrite")
  except (ValueError, FileExistsError, FileNotFoundError) as e:
    print(f"error: {e}", file=sys.stderr)
    return 2
  try:
    run_sweep(
      cfg,
      seeds,
      lrs,
      gammas,
      taus,
      out,
      command="python train.py sweep " + " ".join(argv),
      init_from=a.init_from,
    )
  except (ValueError, FileNotFoundError) as e:
    print(f"error: {e}", file=sys.stderr)
    return 2
  return 0
