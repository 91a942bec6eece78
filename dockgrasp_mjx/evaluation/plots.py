"""The evaluation's figures: distance vs time (the paper's figure), success vs sea state, the
ablation's success per condition; and the matplotlib helpers run/reporting.py's learning curve
uses too (headless Agg backend, imported on first use).
"""

from __future__ import annotations

import pathlib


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
  each agent's own rate as a small dot beside it; body: `tables.table_rows` output; names:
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
