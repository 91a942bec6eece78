"""A sweep's members: where each starts from, how one is taken out of the stacked state, and the
sweep's summary files. The training itself is the one host loop (loop.py) with a members axis.

  dockgrasp sweep --preset smoke --sweep.seeds 0 1 2 3 --sweep.learning-rates 1e-4 3e-4

Every member is a full SAC run with its own envs and replay; the members' states are stacked on a
leading axis and one `jit(vmap(epoch))` advances them all (trainer.py). Besides what every run
writes (config.json, checkpoints/ of the whole stacked state for --resume), a sweep folder holds
member_NN/ per member (its metrics.jsonl, tb/, policy.msgpack + policy.json loadable by
`dockgrasp eval policy --checkpoint`, and checkpoints/ with its SAC state, from which
`--init-from SWEEP` starts a new sweep's members one to one), members.csv (every member's
evaluation curve and when it first reached target_success) and summary.md / summary.csv (final
deterministic success, mean +- std over seeds, per setting).
"""

from __future__ import annotations

import csv
import pathlib

import jax
import jax.numpy as jnp
import numpy as np

from dockgrasp_mjx.run import checkpoints

MEMBER_DIR = "member_{:02d}"


def member_dir(run_dir: pathlib.Path, i: int) -> pathlib.Path:
  return pathlib.Path(run_dir) / MEMBER_DIR.format(i)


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


def start_members_from(init_from: pathlib.Path, ts, n: int, env=None):
  """The stacked sweep state `ts` of n members with each member's SAC state (networks, temperature,
  normaliser, optimiser moments) restored from its source (member_sources), keeping this sweep's
  gamma / tau / learning rates; env steps, epochs, keys and replay stay fresh; `env` (this sweep's
  task) widens a source with fewer observation fields (checkpoints.restore_networks). Returns
  (ts, source paths)."""
  srcs = member_sources(init_from, n)
  started = []
  for i, src in enumerate(srcs):
    fresh = member_state(ts, i)
    got, _ = checkpoints.restore_networks(src, fresh, env)
    started.append(fresh.learned_from(got))
  return jax.tree.map(lambda *a: jnp.stack([jnp.asarray(x) for x in a]), *started), srcs


def write_summary(
  run_dir: pathlib.Path,
  members: list[tuple[float, float, float, int]],
  curves: list[list[float]],
  reached: list[tuple[int, float] | None],
) -> str:
  """members.csv, summary.csv and summary.md of a sweep; returns the markdown table.

  Args:
    members: (learning rate, gamma, tau, seed) per member.
    curves: per member, its evaluation success per epoch (NaN where not evaluated).
    reached: per member, (epoch, wall s) when it first reached target_success, or None.
  """
  run_dir = pathlib.Path(run_dir)
  n_done = max(len(c) for c in curves)
  with (run_dir / "members.csv").open("w", newline="") as f:
    w = csv.writer(f)
    w.writerow(
      ["learning_rate", "gamma", "tau", "seed", "target_epoch", "target_wall_s"]
      + [f"epoch_{i + 1}" for i in range(n_done)]
    )
    for mem, c, r in zip(members, curves, reached):
      w.writerow(list(mem) + (list(r) if r else ["", ""]) + c)
  rows = []
  for setting in dict.fromkeys(m[:3] for m in members):
    finals = [_last_finite(c) for mem, c in zip(members, curves) if mem[:3] == setting]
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
  with (run_dir / "summary.csv").open("w", newline="") as f:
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
  (run_dir / "summary.md").write_text("\n".join(md) + "\n")
  return "\n".join(md)


def _last_finite(curve: list[float]) -> float:
  finite = [v for v in curve if np.isfinite(v)]
  return finite[-1] if finite else float("nan")
