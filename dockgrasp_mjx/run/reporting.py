"""Run logging: metrics.jsonl, TensorBoard events, and plots of learning curves."""

from __future__ import annotations

import json
import math
import pathlib
import time


class NullLogger:
  """RunLogger's interface, writing nothing (processes other than 0 of a multi-process run)."""

  def log(self, row: dict) -> None:
    del row

  def close(self) -> None:
    pass


class RunLogger:
  """Appends one JSON line per epoch to metrics.jsonl and mirrors scalars to TensorBoard."""

  def __init__(self, run_dir: pathlib.Path, tensorboard: bool = True):
    self.run_dir = pathlib.Path(run_dir)
    self.run_dir.mkdir(parents=True, exist_ok=True)
    self.path = self.run_dir / "metrics.jsonl"
    self._tb = None
    if tensorboard:
      try:
        from tensorboardX import SummaryWriter

        self._tb = SummaryWriter(str(self.run_dir / "tb"))
      except ImportError:  # optional on the GPU image
        self._tb = None

  def log(self, row: dict) -> None:
    row = {
      k: (float(v) if hasattr(v, "__float__") and not isinstance(v, (int, bool)) else v)
      for k, v in row.items()
    }
    row.setdefault("time", time.time())
    with self.path.open("a") as f:
      f.write(json.dumps(row) + "\n")
    if self._tb is not None:
      step = int(row.get("env_steps", 0))
      for k, v in row.items():
        if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v):
          self._tb.add_scalar(k, v, step)
      self._tb.flush()

  def close(self) -> None:
    if self._tb is not None:
      self._tb.close()


def _pyplot():
  import matplotlib

  matplotlib.use("Agg")
  import matplotlib.pyplot as plt

  return plt


def _save(plt, fig, out: pathlib.Path) -> pathlib.Path:
  out = pathlib.Path(out)
  out.parent.mkdir(parents=True, exist_ok=True)
  fig.savefig(out, dpi=120)
  plt.close(fig)
  return out


def read_metrics(path: pathlib.Path) -> list[dict]:
  path = pathlib.Path(path)
  if path.is_dir():
    path = path / "metrics.jsonl"
  return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def run_wall_clock(rows: list[dict]) -> list[float]:
  """Wall clock of each metrics row across resumed segments: each process logs wall_s from its own
  start, so where wall_s falls a new segment began and continues from the previous one's end."""
  out, offset, last = [], 0.0, None
  for r in rows:
    w = float(r["wall_s"])
    if last is not None and w < last:
      offset = out[-1]
    out.append(offset + w)
    last = w
  return out


def plot_learning_curve(
  rows: list[dict], out: pathlib.Path, title: str = "", target: float | None = 0.93
) -> pathlib.Path:
  """Success (deterministic eval and training) vs wall clock (summed over resumed segments) and
  env steps."""
  plt = _pyplot()

  rows = [r for r in rows if "env_steps" in r]
  if all("wall_s" in r for r in rows):
    rows = [dict(r, wall_s=w) for r, w in zip(rows, run_wall_clock(rows))]
  fig, axes = plt.subplots(1, 2, figsize=(11, 4))
  for ax, xkey, xlabel in (
    (axes[0], "wall_s", "wall clock (s, compile included; resumed segments added)"),
    (axes[1], "env_steps", "environment steps"),
  ):
    xs = [r[xkey] for r in rows if xkey in r]
    if "eval_success" in rows[0]:
      # Epochs without an evaluation log NaN: join the measured points only.
      ev = [
        (x, r["eval_success"])
        for x, r in zip(xs, rows)
        if math.isfinite(r.get("eval_success", math.nan))
      ]
      ax.plot([x for x, _ in ev], [y for _, y in ev], "o-", label="eval (deterministic)")
    ax.plot(
      xs,
      [r.get("train_success", math.nan) for r in rows],
      ".-",
      alpha=0.7,
      label="training episodes (stochastic)",
    )
    if target is not None:
      ax.axhline(target, color="gray", ls="--", lw=1, label=f"paper {target:.0%}")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("success rate")
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
  axes[0].legend(loc="lower right")
  fig.suptitle(title)
  fig.tight_layout()
  return _save(plt, fig, out)


def plot_distance_vs_time(
  curves: dict, dt: float, out: pathlib.Path, n_show: int = 8, title: str = "gripper-cube distance"
) -> pathlib.Path:
  """The paper's figure: distance gripper-to-cube vs time for sample episodes per condition.

  curves: label -> (N, T) distance array (m).
  """
  plt = _pyplot()
  import numpy as np

  labels = list(curves)
  fig, axes = plt.subplots(
    1, len(labels), figsize=(4.2 * len(labels), 3.6), sharey=True, squeeze=False
  )
  for ax, label in zip(axes[0], labels):
    d = np.asarray(curves[label])
    t = (np.arange(d.shape[1]) + 1) * dt
    for row in d[:n_show]:
      ax.plot(t, row, lw=1, alpha=0.8)
    ax.set_title(label)
    ax.set_xlabel("time (s)")
    ax.grid(alpha=0.3)
  axes[0][0].set_ylabel("distance (m)")
  fig.suptitle(title)
  fig.tight_layout()
  return _save(plt, fig, out)


def plot_success_vs_sea_state(
  series: dict, out: pathlib.Path, paper: dict | None = None, title: str = "success vs sea state"
) -> pathlib.Path:
  """Success rate with 95% intervals per sea state; series: label -> list of summary rows."""
  plt = _pyplot()

  fig, ax = plt.subplots(figsize=(6, 4))
  for i, (label, rows) in enumerate(series.items()):
    xs = [r["sea_state"] + 0.08 * (i - (len(series) - 1) / 2) for r in rows]
    ys = [r["success_rate"] for r in rows]
    lo = [r["success_rate"] - r["success_ci95"][0] for r in rows]
    hi = [r["success_ci95"][1] - r["success_rate"] for r in rows]
    ax.errorbar(xs, ys, yerr=[lo, hi], fmt="o-", capsize=3, label=label)
  if paper:
    ks = sorted(paper)
    ax.plot(ks, [paper[k] for k in ks], "k^--", label="paper (15 trials)")
  ax.set_xlabel("WMO sea state")
  return _finish_success_plot(plt, fig, ax, "success rate", "lower left", title, out)


def _finish_success_plot(
  plt, fig, ax, ylabel: str, legend_loc: str, title: str, out: pathlib.Path
) -> pathlib.Path:
  """The success-rate axes' common end: label, 0-1 range, grid, legend, title; saved to out."""
  ax.set_ylabel(ylabel)
  ax.set_ylim(-0.02, 1.05)
  ax.grid(alpha=0.3)
  ax.legend(loc=legend_loc)
  ax.set_title(title)
  fig.tight_layout()
  return _save(plt, fig, out)


def plot_ablation(
  body: list, out: pathlib.Path, title: str = "ablation", names: list[str] | None = None
) -> pathlib.Path:
  """Each group's pooled success with its 95% interval per condition (x axis, in table order),
  each agent's own rate as a small dot beside it; body: `ablation.table_rows` output; names:
  the groups in legend order (default: as they first appear)."""
  plt = _pyplot()

  names = names or list(dict.fromkeys(n for _, stats in body for n in stats))
  fig, ax = plt.subplots(figsize=(max(6.0, 0.8 * len(body) + 2), 4.5))
  width = 0.6 / max(len(names), 1)
  for i, name in enumerate(names):
    off = width * (i - (len(names) - 1) / 2)
    xs, ys, lo, hi = [], [], [], []
    for k, (_, stats) in enumerate(body):
      if name not in stats:
        continue
      g = stats[name]
      p = g.pooled
      a, b = g.ci95
      xs.append(k + off), ys.append(p), lo.append(p - a), hi.append(b - p)
      ax.plot([k + off + width / 4] * len(g.rates), g.rates, ".", color="0.5", ms=3)
    ax.errorbar(xs, ys, yerr=[lo, hi], fmt="o", capsize=3, label=name)
  ax.set_xticks(range(len(body)), [label for label, _ in body], rotation=30, ha="right")
  return _finish_success_plot(
    plt, fig, ax, "success rate (pooled, 95% CI; dots: agents)", "best", title, out
  )
