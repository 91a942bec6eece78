"""`dockgrasp eval motion`: the arm held at home on the floating USV; the wave, hull and arm-base
motion per sea state (evaluation/motion.py)."""

from __future__ import annotations

import dataclasses
import pathlib
import time

from dockgrasp_mjx import config
from dockgrasp_mjx.cli.eval import args as eval_args, outputs
from dockgrasp_mjx.signals import INTERRUPTED, hard_exit as stop, run_interruptibly


@dataclasses.dataclass(frozen=True)
class Motion:
  """Hold the arm at home on the floating USV and report wave, hull and arm-base motion."""

  sea_states: tuple[int, ...] = config.EvalConfig.sea_states
  """WMO sea-state codes"""
  wave_model: str = config.EvalConfig.wave_model
  """mbzirc | regular | spectral"""
  seconds: float = 60.0
  """simulated seconds per environment (statistics after the first 10 s of ramp-in)"""
  envs: int = 4
  """parallel environments per sea state (random wave phase each); statistics are averaged"""
  seed: int = 0
  """seed of the waves"""
  json: pathlib.Path | None = None
  """write the rows as JSON here"""
  sea: eval_args.SeaArg = eval_args.SeaOverrides()


def run(args: Motion) -> int:
  from tqdm import tqdm

  from dockgrasp_mjx.evaluation import motion, tables

  w = outputs.writes()
  try:
    outputs.check_outputs(args)
    base = args.sea.sim_config(config.SimConfig(scene="dock"))
    base.validate()
    motion.check_args(args.sea_states, args.wave_model, args.seconds, args.envs)
  except ValueError as e:
    return outputs.error(e)
  rows: list[dict] = []
  bar = tqdm(total=len(args.sea_states), desc="sea states", unit="ss")
  t0 = time.time()
  try:
    run_interruptibly(
      lambda: motion.report(
        args.sea_states,
        args.wave_model,
        args.seconds,
        args.envs,
        args.seed,
        progress=lambda r: (rows.append(r), bar.update(1)),
        base=base,
      )
    )
  except ValueError as e:
    bar.close()
    return outputs.error(e)
  except KeyboardInterrupt:
    bar.close()
    done = list(rows)  # the worker may still be adding
    if done:
      print(tables.motion_table(done))
    partial = outputs.write_partial(w, args.json, done, {"keys": list(motion.KEYS)})
    msg = f"interrupted: {len(done)} of {len(args.sea_states)} sea states done"
    msg += (", shown above" if done else "") + outputs.where(partial, outputs.given_outputs(args))
    outputs.stderr(msg)
    return stop(INTERRUPTED)
  bar.close()
  print(tables.motion_table(rows))
  print(f"({args.envs} envs x {args.seconds:.0f} s per sea state, {time.time() - t0:.1f} s wall)")
  if args.json is not None:
    w.json(args.json, {"rows": rows, "complete": True, "keys": list(motion.KEYS)})
  return w.code
