"""What a study leaves to look at, in its tune folder: the trials table (trials.csv, trials.md),
the best trial's config (best_config.json, which `dockgrasp train --config` trains), Optuna's
history and parameter-importance plots (history.png, importance.png) and the command that opens
optuna-dashboard on the study."""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import pathlib
import warnings

import optuna

from dockgrasp_mjx import config, files
from dockgrasp_mjx.tune import space

warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)


def trial_rows(study: optuna.Study, params: list[space.Param]) -> list[dict]:
  rows = []
  for t in study.get_trials(deepcopy=False):
    curve = t.user_attrs.get("curve", [])
    rows.append(
      {
        "trial": t.number,
        "state": t.state.name.lower(),
        "value": t.value if t.state.name == "COMPLETE" else "",  # a pruned one's: its last report
        **{p.name: t.params.get(p.name, "") for p in params},
        "evaluations": len(curve),
        "env_steps": curve[-1][0] if curve else "",
        "best_success": max((c[1] for c in curve), default=""),
        "cost_s": round(float(t.user_attrs.get("cost_s", 0.0)), 1),
        "worker": t.user_attrs.get("worker", ""),
      }
    )
  return rows


def _fmt(v) -> str:
  if isinstance(v, float):
    return f"{v:.4g}"
  return str(v)


def markdown(rows: list[dict]) -> str:
  if not rows:
    return "(no trials yet)\n"
  keys = [k for k in rows[0] if k != "worker"]
  lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
  lines += ["| " + " | ".join(_fmt(r[k]) for k in keys) + " |" for r in rows]
  return "\n".join(lines) + "\n"


def best_trial(study: optuna.Study) -> optuna.trial.FrozenTrial | None:
  """The best complete trial; of a time / env-steps study (minimised), the best of those that
  reached the target if any did (a trial short of it scores a projection, objective.py, which
  may undercut a slower one that got there). None: no trial complete yet."""
  done = [t for t in study.get_trials(deepcopy=False) if t.state.name == "COMPLETE"]
  if not done:
    return None
  if study.direction == optuna.study.StudyDirection.MAXIMIZE:
    return max(done, key=lambda t: t.value)
  reached = [t for t in done if t.user_attrs.get("reached_target")]
  return min(reached or done, key=lambda t: t.value)


def best_config(study: optuna.Study, params: list[space.Param]) -> config.TrainConfig | None:
  """The base config with the best trial's values (best_trial; None: no trial complete yet)."""
  best = best_trial(study)
  if best is None:
    return None
  base = config.from_dict(config.TrainConfig, json.loads(study.user_attrs["base_config"]))
  values = {p.name: p.value(best.params[p.name]) for p in params}
  return space.apply(base, params, values)


def dashboard_command(url: str) -> str:
  return f"optuna-dashboard {url}   # pip install optuna-dashboard; then open http://127.0.0.1:8080"


def write(study: optuna.Study, params: list[space.Param], out: pathlib.Path, url: str) -> dict:
  """Writes the folder's tables, best config and plots; returns what was written (name -> path)."""
  out = pathlib.Path(out)
  rows = trial_rows(study, params)
  written = {}
  if rows:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]))
    w.writeheader()
    w.writerows(rows)
    written["trials.csv"] = files.atomic_write(out / "trials.csv", buf.getvalue())
  written["trials.md"] = files.atomic_write(out / "trials.md", markdown(rows))
  cfg = best_config(study, params)
  if cfg is not None:
    best = best_trial(study)
    body = {
      "config": dataclasses.asdict(cfg),
      "study": study.study_name,
      "trial": best.number,
      "value": best.value,
      "reached_target": bool(best.user_attrs.get("reached_target")),
      "params": best.params,
      "train": f"dockgrasp train --config {out / 'best_config.json'}",
    }
    written["best_config.json"] = files.write_json(out / "best_config.json", body)
  written.update(_plots(study, out))
  return written


def _plots(study: optuna.Study, out: pathlib.Path) -> dict:
  import matplotlib

  matplotlib.use("Agg")
  import matplotlib.pyplot as plt
  import optuna.visualization.matplotlib as vis

  done = [t for t in study.get_trials(deepcopy=False) if t.state.name == "COMPLETE"]
  written = {}
  plots = [("history.png", vis.plot_optimization_history, 1)]
  plots.append(("importance.png", vis.plot_param_importances, 2))
  for name, plot, least in plots:
    if len(done) < least:
      continue
    try:
      ax = plot(study)
    except (ValueError, RuntimeError, ZeroDivisionError):  # e.g. no parameter varied yet
      plt.close("all")
      continue
    fig = ax.figure if hasattr(ax, "figure") else ax[0].figure
    fig.set_size_inches(7, 4.5)
    fig.tight_layout()
    tmp = out / (name + ".partial.png")
    fig.savefig(tmp, dpi=110, bbox_inches="tight")
    plt.close(fig)
    tmp.replace(out / name)
    written[name] = out / name
  return written
