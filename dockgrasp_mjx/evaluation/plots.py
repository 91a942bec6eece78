"""The evaluation's figures: distance vs time (the paper's figure), success vs sea state, the
ablation's success per condition, the robustness table's success vs each scene parameter; and
the matplotlib helpers run/reporting.py's learning curve uses too (headless Agg backend, imported
on first use).

Every figure is rendered in memory and then written whole (files.atomic_write: a temporary file
beside it, then a rename), so a failed or interrupted save leaves no half-written image and no
temporary file. Each plot function takes `write(path, data) -> path`, how the image's bytes are
written (default files.atomic_write; the CLI passes one that puts a copy in the temporary folder
where the path cannot be written, files.write_or_copy).
"""

from __future__ import annotations

import pathlib
from collections.abc import Callable

from dockgrasp_mjx import config


def pyplot():
  """matplotlib.pyplot on the headless Agg backend (matplotlib imported on first use)."""
  import matplotlib

  matplotlib.use("Agg")
  import matplotlib.pyplot as plt

  return plt


Write = Callable[[pathlib.Path, bytes], "pathlib.Path | None"]


def save(plt, fig, out: pathlib.Path, write: Write | None = None) -> pathlib.Path | None:
  """fig rendered (in the format of out's suffix, PNG without one) and closed, then written with
  `write` (default files.atomic_write). Returns what `write` returns (where the image went)."""
  import io

  from dockgrasp_mjx import files

  out = pathlib.Path(out)
  buf = io.BytesIO()
  try:
    fig.savefig(buf, format=out.suffix[1:].lower() or "png", dpi=120)
  finally:
    plt.close(fig)
  return (write or files.atomic_write)(out, buf.getvalue())


def plot_distance_vs_time(
  curves: dict,
  dt: float,
  out: pathlib.Path,
  n_show: int = 8,
  title: str = "gripper-cube distance",
  write: Write | None = None,
) -> pathlib.Path | None:
  """The paper's figure: distance gripper-to-cube vs time for sample episodes per condition.

  curves: label -> (N, T) distance array (m).
  """
  plt = pyplot()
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
  return save(plt, fig, out, write)


def plot_success_vs_sea_state(
  series: dict,
  out: pathlib.Path,
  paper: dict | None = None,
  title: str = "success vs sea state",
  write: Write | None = None,
) -> pathlib.Path | None:
  """Success rate with 95% intervals per sea state; series: label -> list of summary rows."""
  plt = pyplot()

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
  return _finish_success_plot(plt, fig, ax, "success rate", "lower left", title, out, write)


def _finish_success_plot(
  plt, fig, ax, ylabel: str, legend_loc: str, title: str, out: pathlib.Path, write=None
) -> pathlib.Path | None:
  """The success-rate axes' common end: label, 0-1 range, grid, legend, title; saved to out."""
  ax.set_ylabel(ylabel)
  ax.set_ylim(-0.02, 1.05)
  ax.grid(alpha=0.3)
  ax.legend(loc=legend_loc)
  ax.set_title(title)
  fig.tight_layout()
  return save(plt, fig, out, write)


def plot_ablation(
  body: list,
  out: pathlib.Path,
  title: str = "ablation",
  names: list[str] | None = None,
  write: Write | None = None,
) -> pathlib.Path | None:
  """Each group's pooled success with its 95% interval per condition (x axis, in table order),
  each agent's own rate as a small dot beside it; body: `tables.table_rows` output; names:
  the groups in legend order (default: as they first appear)."""
  plt = pyplot()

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
    plt, fig, ax, "success rate (pooled, 95% CI; dots: agents)", "best", title, out, write
  )


def plot_robustness(
  rows: list[dict],
  defaults: dict,
  out: pathlib.Path,
  title: str = "robustness",
  write: Write | None = None,
) -> pathlib.Path | None:
  """The robustness table as a figure: one panel per parameter, success vs its value, one line per
  agent (colour) and sea state (line style) with its 95% Wilson band; the default cell at its
  value on each axis that has it (a dotted line across a panel where it has not: a current
  direction, whose default has no such current). rows, defaults: robustness.run's."""
  plt = pyplot()
  import math

  from dockgrasp_mjx.evaluation import robustness, tables

  present = {r.get("parameter") for r in rows}
  params = [p for p in config.GRID_PARAMETERS if p in present]
  if not params:
    raise ValueError("no parameter cells to plot (only the default cell was run)")
  default = [r for r in rows if r.get("parameter") == robustness.DEFAULT]
  agents = list(dict.fromkeys(r["agent"] for r in rows))
  states = list(dict.fromkeys(r["sea_state"] for r in rows))
  styles = ["-", "--", ":", "-."]
  colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
  ncols = min(3, len(params))
  nrows = math.ceil(len(params) / ncols)
  fig, axes = plt.subplots(
    nrows, ncols, figsize=(4.4 * ncols, 3.4 * nrows + 0.6), squeeze=False, sharey=True
  )
  for ax, p in zip(axes.flat, params):
    d_value = defaults.get(p)
    for i, a in enumerate(agents):
      for j, ss in enumerate(states):
        pick = [
          r for r in rows if r.get("parameter") == p and r["agent"] == a and r["sea_state"] == ss
        ]
        base = [r for r in default if r["agent"] == a and r["sea_state"] == ss]
        if d_value is not None:
          pick += [{**r, "value": d_value} for r in base]
        pick.sort(key=lambda r: r["value"])
        xs = [r["value"] for r in pick]
        kw = dict(color=colours[i % len(colours)], ls=styles[j % len(styles)])
        ax.plot(
          xs,
          [r["success_rate"] for r in pick],
          marker="o",
          ms=3,
          label=f"{a}, sea state {ss}",
          **kw,
        )
        ax.fill_between(
          xs,
          [r["success_ci95"][0] for r in pick],
          [r["success_ci95"][1] for r in pick],
          color=kw["color"],
          alpha=0.12,
          lw=0,
        )
        if d_value is None and base:
          ax.axhline(base[0]["success_rate"], color=kw["color"], ls=":", lw=0.8, alpha=0.7)
    if d_value is not None:
      ax.axvline(d_value, color="0.6", lw=0.8, ls="--")
    ax.set_xlabel(tables.robustness_heading(p, rows))
    ax.set_ylim(-0.02, 1.05)
    ax.grid(alpha=0.3)
  for ax in axes.flat[len(params) :]:
    ax.set_visible(False)
  for ax in axes[:, 0]:
    ax.set_ylabel("success rate (95% CI)")
  handles, labels = axes.flat[0].get_legend_handles_labels()
  fig.legend(handles, labels, loc="lower center", ncol=min(len(labels), 4), fontsize=8)
  fig.suptitle(title)
  fig.tight_layout(rect=(0, 0.06 + 0.02 * ((len(labels) - 1) // 4), 1, 1))
  return save(plt, fig, out, write)
