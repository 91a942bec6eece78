"""An evaluation of `eval policy` and `eval scripted` run, printed and written: the rows as each
condition is done, the console table, --json / --md / --csv, and a video of one episode per sea
state.
"""

from __future__ import annotations

import dataclasses
import pathlib

from dockgrasp_mjx.cli.eval import outputs
from dockgrasp_mjx.signals import INTERRUPTED, hard_exit as stop, run_interruptibly


def evaluate_and_report(
  spec, agents, args, w: outputs.Writes, provenance: dict | None = None, note: str = ""
):
  """Runs `evaluate` (Ctrl-C / SIGTERM: prints the conditions done and writes them to
  NAME.partial.json where --json is given), prints the console table (and `note` beside the wall
  time) and writes --json (rows, `provenance`'s items, device, wall time, seed, env config), --md
  and --csv if asked (through `w`). Returns (exit code, Result or None)."""
  import jax
  from tqdm import tqdm

  from dockgrasp_mjx.evaluation import evaluate as ev, tables

  done: list[dict] = []
  total = spec.n_conditions * len(agents)
  bar = tqdm(total=spec.episodes * total, desc="episodes", unit="ep")

  def report(rows: list[dict]) -> None:  # the first numbers as soon as a condition is done
    done.extend(rows)
    for r in rows:
      lo, hi = r["success_ci95"]
      bar.write(
        f"{tables.condition_label(r)}, {r.get('agent', '')}: success at the end "
        f"{r['success_rate']:.3f} [{lo:.3f}, {hi:.3f}] of {r['episodes']}"
      )

  def payload() -> dict:
    return {
      **(provenance or {}),
      "device": str(jax.devices()[0]),
      "eval_seed": spec.seed,
      "env": dataclasses.asdict(spec.env),
    }

  try:
    result = run_interruptibly(lambda: ev.evaluate(spec, agents, bar.update, on_condition=report))
  except KeyboardInterrupt:
    bar.close()
    names = [a.name for a in agents]
    rows = outputs.in_agent_order(list(done), names)  # a copy: the worker may still be adding
    info = {"conditions_done": len(rows), "conditions_total": total}
    partial = outputs.write_partial(w, args.json, rows, {**info, **payload()})
    code = outputs.interrupted(
      rows, total, names, spec.env.reward.success_lift_m, partial, outputs.given_outputs(args)
    )
    return stop(code), None
  except ValueError as e:
    bar.close()
    return outputs.error(e), None
  bar.close()
  device = jax.devices()[0]
  print(tables.console_table(result.rows, lift_m=spec.env.reward.success_lift_m))
  print(f"({result.wall_s:.1f} s wall on {device.platform}{note})")
  if args.json is not None:
    obj = {"rows": result.rows, "complete": True, **payload(), "wall_s": result.wall_s}
    w.json(args.json, obj)
  if args.md is not None:
    w(args.md, tables.comparison_table(result.rows) + "\n")
  if getattr(args, "csv", None) is not None:
    w(args.csv, tables.csv_text(result.rows))
  return w.code, result


def video(label: str, spec, policy, path: pathlib.Path, w: outputs.Writes, params=None) -> int:
  """One episode per sea state rendered to `path` (Ctrl-C / SIGTERM: exit 130 at once, nothing
  left at `path`). Returns the exit code (1 where the video went to a copy)."""
  from dockgrasp_mjx.evaluation import rollouts, video as video_lib

  cfgs = [
    (
      f"{label}, {spec.wave_model} sea state {ss}",
      rollouts.sea_state_env(spec.env, ss, spec.wave_model, spec.seconds),
    )
    for ss in spec.sea_states
  ]
  try:
    out = run_interruptibly(
      lambda: video_lib.policy_video(
        cfgs, policy, path, seed=spec.seed, params=params, log=outputs.stderr
      )
    )
  except KeyboardInterrupt:
    outputs.stderr(f"interrupted: no video written to {path}")
    return stop(INTERRUPTED)
  w.went(path, out)
  return w.code
