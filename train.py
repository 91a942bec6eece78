"""Training CLI.

python train.py --preset smoke                      # seconds, CPU
python train.py --preset fast --out runs/fast       # one GPU
python train.py --preset cpu --num-envs 32          # any TrainConfig field can be overridden
python train.py --preset fast_waves                 # wave-aware: random sea states + current
python train.py --resume runs/fast                  # continue a run (same counters, same numbers)
python train.py --resume runs/fast --max-env-steps 12000000   # ... and train it longer
python train.py --preset fast_waves_mbzirc --init-from runs/fast  # waves, from the static agent
python train.py sweep --preset smoke --seeds 0-3 --learning-rate 1e-4,3e-4
python train.py --preset fast --coordinator-address host0:12345 --num-processes 2 --process-id 0
                                                    # one of several processes (distributed.py)
"""

from __future__ import annotations

from dockgrasp_mjx import xla_flags  # noqa: E402  (no jax import)

xla_flags.set_cpu_flags()  # before jax is imported: MJX on XLA:CPU 0.10 is ~100x faster
xla_flags.set_compile_cache()  # XLA programs kept on disk: a later run skips their compile

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import pathlib  # noqa: E402
import shlex  # noqa: E402
import sys  # noqa: E402
from typing import Annotated  # noqa: E402

import tyro  # noqa: E402

from dockgrasp_mjx import config  # noqa: E402
from dockgrasp_mjx.run import distributed


@dataclasses.dataclass(frozen=True)
class TrainArgs:
  """Train SAC on the dock-grasp task."""

  cfg: Annotated[config.TrainConfig, tyro.conf.arg(name="")]
  preset: str = "paper"
  """paper | fast | cpu | smoke | fast_waves | fast_waves_mbzirc | cpu_waves_mbzirc |
  cpu_waves_mbzirc_30s | cpu_waves_spectral_30s | smoke_waves (chosen before the other flags apply)"""
  out: pathlib.Path | None = None
  """run folder (default runs/PRESET)"""
  resume: pathlib.Path | None = None
  """continue the run in this folder with its saved config; --max-env-steps, --max-wall-s and
  --target-success given with it change that run's limits (e.g. to train it longer)"""
  init_from: pathlib.Path | None = None
  """start a new run from the networks (actor, critics, alpha, optimisers, normaliser) of this run
  folder's newest checkpoint, e.g. wave-aware training from the static agent; sizes must match"""
  force: bool = False
  """overwrite an existing run folder"""
  dist: Annotated[distributed.DistributedArgs, tyro.conf.arg(name="")] = (
    distributed.DistributedArgs()
  )
  """several processes/hosts in one run (see dockgrasp_mjx/distributed.py)"""


def _preset_name(argv: list[str]) -> str:
  p = argparse.ArgumentParser(add_help=False)
  p.add_argument("--preset", default="paper")
  known, _ = p.parse_known_args(argv)
  return known.preset


def main(argv: list[str] | None = None) -> int:
  argv = sys.argv[1:] if argv is None else argv
  if argv and argv[0] == "sweep":
    from dockgrasp_mjx.run import sweep

    return sweep.main(argv[1:])
  try:
    base = config.train_preset(_preset_name(argv))
  except ValueError as e:
    print(f"error: {e}", file=sys.stderr)
    return 2
  args = tyro.cli(
    TrainArgs, default=TrainArgs(cfg=base, preset=_preset_name(argv)), args=argv, prog="train.py"
  )
  try:
    distributed.initialize(args.dist)
  except ValueError as e:
    print(f"error: {e}", file=sys.stderr)
    return 2
  from dockgrasp_mjx.run import loop

  command = "python train.py " + shlex.join(argv)
  try:
    if args.resume is not None:  # limits given on the command line extend the saved run
      flags = {f"--{k.replace('_', '-')}": k for k in loop.RESUME_LIMITS}
      given = {flags[a.split("=")[0]] for a in argv if a.split("=")[0] in flags}
      summary = loop.train(
        args.cfg,
        args.resume,
        resume=True,
        command=command,
        resume_limits={k: getattr(args.cfg, k) for k in given},
        init_from=args.init_from,
      )
    else:
      out = args.out or pathlib.Path("runs") / args.preset
      summary = loop.train(
        args.cfg, out, force=args.force, command=command, init_from=args.init_from
      )
  except (FileExistsError, FileNotFoundError, ValueError, loop.TrainingDiverged) as e:
    print(f"error: {e}", file=sys.stderr)
    return 2
  keys = ("status", "env_steps", "grad_steps", "eval_success", "wall_s", "compile_s")
  print("summary: " + ", ".join(f"{k}={summary[k]}" for k in keys if k in summary))
  return 0


if __name__ == "__main__":
  sys.exit(main())
