"""Run logging: metrics.jsonl, TensorBoard events, and plots of learning curves (the evaluation's
figures are in evaluation/plots.py)."""

from __future__ import annotations

import json
import math
import pathlib
import time

from dockgrasp_mjx.evaluation.plots import _pyplot, _save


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


def plot_learning_curves(
  runs: dict[str, list[list[dict]]], out: pathlib.Path, title: str = "", target: float | None = None
) -> pathlib.Path:
  """Deterministic evaluation success of several runs vs wall clock (compile included) and env
  steps: `runs` maps a label to the metrics rows of each of its runs (one colour per label)."""
  plt = _pyplot()

  fig, axes = plt.subplots(1, 2, figsize=(11, 4))
  colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
  for c, (label, group) in enumerate(runs.items()):
    for i, rows in enumerate(group):
      rows = [r for r in rows if math.isfinite(r.get("eval_success", math.nan))]
      wall = run_wall_clock(rows)
      for ax, xs in ((axes[0], wall), (axes[1], [r["env_steps"] for r in rows])):
        ax.plot(
          xs,
          [r["eval_success"] for r in rows],
          "o-",
          ms=3,
          color=colours[c % len(colours)],
          alpha=0.8,
          label=f"{label} ({len(group)} run{'s' if len(group) > 1 else ''})" if i == 0 else None,
        )
  axes[1].set_xscale("log")
  axes[1].xaxis.set_minor_formatter(plt.NullFormatter())  # decades only: minor labels overlap
  for ax, xlabel in zip(axes, ("wall clock (s, compile included)", "environment steps (log)")):
    if target is not None:
      ax.axhline(target, color="gray", ls="--", lw=1)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("evaluation success (deterministic)")
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
  axes[0].legend(loc="lower right", fontsize=8)
  fig.suptitle(title)
  fig.tight_layout()
  return _save(plt, fig, out)
