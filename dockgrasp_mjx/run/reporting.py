"""Run logging: metrics.jsonl, TensorBoard events, and plots of learning curves (the evaluation's
figures are in evaluation/plots.py)."""

from __future__ import annotations

import json
import math
import pathlib
import time

from dockgrasp_mjx import files
from dockgrasp_mjx.evaluation.plots import pyplot, save


class NullLogger:
  """RunLogger's interface, writing nothing (processes other than 0 of a multi-process run)."""

  def log(self, row: dict) -> None:
    del row

  def close(self) -> None:
    pass


class RunLogger:
  """Appends one JSON line per epoch to metrics.jsonl and mirrors scalars to TensorBoard.

  resumed_at: (epoch, env_steps) of the checkpoint a resumed run starts from: the rows of later
  epochs (logged before the checkpoint that the run resumes from was overtaken by a stop) are
  cut from metrics.jsonl and TensorBoard drops its events past that step (purge_step), so every
  epoch is logged once."""

  def __init__(
    self,
    run_dir: pathlib.Path,
    tensorboard: bool = True,
    resumed_at: tuple[int, int] | None = None,
  ):
    self.run_dir = pathlib.Path(run_dir)
    self.run_dir.mkdir(parents=True, exist_ok=True)
    self.path = self.run_dir / "metrics.jsonl"
    purge_step = None
    if resumed_at is not None:
      trim_metrics(self.path, resumed_at[0])
      purge_step = resumed_at[1] + 1
    self._tb = None
    if tensorboard:
      try:
        from tensorboardX import SummaryWriter

        self._tb = SummaryWriter(str(self.run_dir / "tb"), purge_step=purge_step)
      except ImportError:  # optional on the GPU image
        self._tb = None

  def log(self, row: dict) -> None:
    row = {
      k: (float(v) if hasattr(v, "__float__") and not isinstance(v, (int, bool)) else v)
      for k, v in row.items()
    }
    row.setdefault("time", time.time())
    with self.path.open("a") as f:
      f.write(files.json_text(row, indent=None) + "\n")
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
  """The rows of metrics.jsonl (a file or the run folder holding it); null (a value not measured
  that epoch, e.g. eval_success without an evaluation) reads as NaN. A last line cut short by a
  killed process is left out."""
  path = pathlib.Path(path)
  if path.is_dir():
    path = path / "metrics.jsonl"
  rows = []
  for line in path.read_text().splitlines():
    if not line.strip():
      continue
    try:
      row = json.loads(line, parse_constant=float)
    except ValueError:
      continue  # a partial line (the process was killed while writing it)
    rows.append({k: math.nan if v is None else v for k, v in row.items()})
  return rows


def trim_metrics(path: pathlib.Path, last_epoch: int) -> int:
  """Rewrites metrics.jsonl (atomically) without the rows of epochs after `last_epoch` (and
  partial lines); returns how many rows were cut."""
  path = pathlib.Path(path)
  if not path.is_file():
    return 0
  lines = [line for line in path.read_text().splitlines() if line.strip()]
  kept = []
  for line in lines:
    try:
      row = json.loads(line, parse_constant=float)
    except ValueError:
      continue
    if int(row.get("epoch", 0)) <= last_epoch:
      kept.append(line)
  if len(kept) != len(lines):
    files.atomic_write(path, "".join(line + "\n" for line in kept))
  return len(lines) - len(kept)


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
  plt = pyplot()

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
  return save(plt, fig, out)


def plot_learning_curves(
  runs: dict[str, list[list[dict]]], out: pathlib.Path, title: str = "", target: float | None = None
) -> pathlib.Path:
  """Deterministic evaluation success of several runs vs wall clock (compile included) and env
  steps: `runs` maps a label to the metrics rows of each of its runs (one colour per label)."""
  plt = pyplot()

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
  return save(plt, fig, out)
