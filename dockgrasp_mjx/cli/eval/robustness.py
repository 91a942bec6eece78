"""`dockgrasp eval robustness`: success at each sea state over a grid of scene parameters
(evaluation/robustness.py), for the policies and the scripted baseline on the same episodes."""

from __future__ import annotations

import dataclasses
import pathlib
from typing import Annotated

import tyro

from dockgrasp_mjx import config
from dockgrasp_mjx.cli.eval import args as eval_args, outputs, policy as policy_cli
from dockgrasp_mjx.envs import registry
from dockgrasp_mjx.signals import INTERRUPTED, hard_exit as stop, run_interruptibly


@dataclasses.dataclass(frozen=True)
class RobustnessEvalConfig(config.EvalConfig):
  """config.EvalConfig of the grid's cells: the dock only, fewer episodes per cell."""

  episodes: int = 256
  """episodes per cell and sea state (the same episodes in every cell, for every agent)"""
  static: tyro.conf.Suppress[bool] = False


@dataclasses.dataclass(frozen=True)
class Robustness:
  """Robustness table: success at each sea state over a grid of scene parameters (support offset, cube edge, mass, friction, wave and current direction), one at a time with the others at the default, for the policies and the scripted baseline on the same episodes; the default cell once, shared (docs/scene_parameters.md#robustness-table)."""

  checkpoint: policy_cli.Checkpoints = ()
  """run folders or policy.msgpack files written by `dockgrasp train`; the first one's training config is the default cell (with the overrides below); policies of one network shape run side by side"""
  policy: bool = True
  """evaluate the policies of --checkpoint (--no-policy: the scripted baseline alone, on config.EnvConfig())"""
  baseline: bool = True
  """also evaluate the scripted baseline on the same episodes"""
  evaluation: Annotated[RobustnessEvalConfig, tyro.conf.arg(name="")] = RobustnessEvalConfig()
  json: pathlib.Path | None = None
  """write the rows (parameter, value, sea state, agent, success, interval, episodes, ...), the defaults, the grid and the per-cell cost as JSON here; Ctrl-C writes the cells done to NAME.partial.json beside it instead"""
  md: pathlib.Path | None = None
  """write the tables (one per parameter) as markdown here"""
  plot: pathlib.Path | None = None
  """folder for robustness.png (one panel per parameter)"""
  grid: config.GridConfig = config.GridConfig()
  overrides: eval_args.EnvArg = eval_args.EnvOverrides()


def run(args: Robustness, base: config.EnvConfig | None = None) -> int:
  """`eval robustness`; `base`: the training config of the first checkpoint (read again if None)."""
  import jax
  from tqdm import tqdm

  from dockgrasp_mjx.evaluation import evaluate as ev, plots, robustness, rollouts, tables

  w = outputs.writes()
  paths = (list(args.checkpoint) or [policy_cli.default_policy()]) if args.policy else []
  try:
    outputs.check_outputs(args)
    if not args.policy and not args.baseline:
      raise ValueError("nothing to evaluate: give --policy (the default) and/or --baseline")
    if args.checkpoint and not args.policy:
      raise ValueError("--checkpoint with --no-policy: leave out one of them")
    trained, provenance = [], {}
    if paths:
      base, loaded = policy_cli.load_policies(paths, base)
      trained, provenance = policy_cli.trained_agents(paths, loaded)
    else:
      base = config.EnvConfig()
    env = args.overrides.apply(base)
    spec = eval_args.eval_spec(env, args.evaluation)
    cells = robustness.grid_cells(env, args.grid)
    robustness.check_cells(spec, cells)  # every cell's spec (the default's: spec) validated
    if args.plot is not None and len(cells) == 1:
      raise ValueError(
        "--plot: the grid has only the default cell (every value is the default's), nothing to "
        "plot; give other --grid values or leave out --plot"
      )
    baseline = (
      [ev.Agent("scripted", registry.of(env).baseline("scripted"))] if args.baseline else []
    )
  except (ValueError, FileNotFoundError, KeyError) as e:
    return outputs.error(e)
  agents = trained + baseline
  names = [a.name for a in agents]
  n_ss = len(spec.sea_states)
  per_agent = len(cells) * n_ss * spec.episodes
  steps = rollouts.sea_state_env(env, spec.sea_states[0], spec.wave_model, spec.seconds).horizon
  compiles = robustness.expected_compiles(cells, spec, agents)
  print(
    f"robustness: {len(cells)} cells (the default once + {len(cells) - 1}) x {n_ss} sea states x "
    f"{spec.episodes} episodes = {per_agent} episodes of {steps} control steps per agent; "
    f"{len(agents)} agents ({', '.join(names)}): {per_agent * len(agents)} episodes, all cells "
    f"in the same batches; {compiles} rollout compiles (one per side-by-side group)"
  )
  done: list[tuple[list[dict], dict]] = []  # (rows, cost) per cell done, appended whole
  bar = tqdm(total=per_agent * len(agents), desc="episodes", unit="ep")

  def on_cell(cell, rows, entry):
    done.append((rows, entry))
    for r in rows:
      lo, hi = r["success_ci95"]
      bar.write(
        f"{cell.label}, {r['wave_model']} {r['sea_state']}, {r['agent']}: "
        f"{r['success_rate']:.3f} [{lo:.3f}, {hi:.3f}] of {r['episodes']}"
      )

  def payload(cell_info) -> dict:
    return {
      "cells_done": len(cell_info),
      "cells_total": len(cells),
      "defaults": robustness.defaults(env, args.grid),
      "grid": dataclasses.asdict(args.grid),
      "cells": cell_info,
      **provenance,
      "agents": names,
      "device": str(jax.devices()[0]),
      "eval_seed": spec.seed,
      "env": dataclasses.asdict(env),
    }

  cache = rollouts.RolloutCache()
  try:
    result = run_interruptibly(
      lambda: robustness.run(
        spec, args.grid, agents, cache=cache, on_cell=on_cell, cells=cells, progress=bar.update
      )
    )
  except KeyboardInterrupt:
    bar.close()
    snapshot = list(done)  # the worker may still be adding
    rows = [r for cell_rows, _ in snapshot for r in cell_rows]
    info = [entry for _, entry in snapshot]
    if rows:
      print(tables.robustness_tables(rows, robustness.defaults(env, args.grid)))
    partial = outputs.write_partial(w, args.json, rows, payload(info))
    msg = f"interrupted: {len(info)} of {len(cells)} cells done" + (", shown above" if rows else "")
    outputs.stderr(msg + outputs.where(partial, outputs.given_outputs(args)))
    return stop(INTERRUPTED)
  except ValueError as e:
    bar.close()
    return outputs.error(e)
  bar.close()
  md = tables.robustness_tables(result.rows, result.defaults)
  print(md)
  print(
    f"({result.wall_s:.1f} s wall on {jax.devices()[0].platform}; {len(cache)} rollouts compiled "
    f"for {len(cells)} cells)"
  )
  if args.json is not None:
    w.json(
      args.json,
      {"rows": result.rows, "complete": True, **payload(result.cells), "wall_s": result.wall_s},
    )
  if args.md is not None:
    w(args.md, md)
  if args.plot is not None:
    try:
      plots.plot_robustness(
        result.rows,
        result.defaults,
        args.plot / "robustness.png",
        title=f"{spec.wave_model} waves, {spec.episodes} episodes per cell",
        write=w,
      )
    except ValueError as e:
      return outputs.error(e)
  return w.code
