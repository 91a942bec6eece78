"""The command line: `dockgrasp train | sweep | tune | eval {policy, scripted, motion, table, robustness}
| study NAME | envs`.

  dockgrasp train --preset smoke                       # end to end in about a minute, CPU
  dockgrasp train --preset cpu --out runs/cpu          # a 2-core CPU, <= 15 min
  dockgrasp train --preset fast                        # one GPU
  dockgrasp train --preset fast --conditions waves_spectral  # one GPU, wave-aware training
  dockgrasp train --resume runs/cpu --max-env-steps 2000000   # continue a run, train it longer
  dockgrasp sweep --preset cpu --sweep.seeds 0 1 2 --out runs/sweep_cpu
  dockgrasp tune --preset cpu --space cpu --trials 16   # Optuna, trials vmapped
  dockgrasp eval policy --episodes 200                 # the shipped policy at sea states 0-2
  dockgrasp study --list                               # the physics and grasp studies
  dockgrasp envs                                       # the environments (--env NAME)

Every flag is a field of a config dataclass (config.py), reached through tyro's nesting
(`--sac.batch-size`, `--env.sim.waves.model`); `--help` shows the defaults of the preset chosen.
`python train.py ...` and `python eval.py ...` are the same commands. The XLA flags are set here,
before jax is imported (xla_flags.py), so this module imports nothing heavy at import time.
"""

from __future__ import annotations

import sys

USAGE = """usage: dockgrasp [--version] {train,sweep,tune,eval,study,envs} ...

  train   train SAC on an environment (one run; default: grasp, the paper's)
  sweep   train several seeds / hyperparameters in one vmapped program (the same loop)
  tune    search hyperparameters with Optuna, trials batched into vmapped programs
  eval    evaluate: policy | scripted | motion | table | robustness
  study   run a physics or grasp study (`dockgrasp study --list`)
  envs    list the environments that --env NAME picks

`dockgrasp COMMAND --help` for each command's flags."""


def main(argv: list[str] | None = None) -> int:
  argv = sys.argv[1:] if argv is None else list(argv)
  if not argv or argv[0] in ("-h", "--help"):
    print(USAGE)
    return 0 if argv else 2
  if argv[0] in ("-V", "--version"):
    from dockgrasp_mjx import resources

    print(f"dockgrasp {resources.version()}")
    return 0
  command, rest = argv[0], argv[1:]
  if command == "train":
    return train_main(rest)
  if command == "sweep":
    return sweep_main(rest)
  if command == "tune":
    return tune_main(rest)
  if command == "eval":
    return eval_main(rest)
  if command == "study":
    return study_main(rest)
  if command == "envs":
    return envs_main(rest)
  print(
    f"error: unknown command {command!r}; valid: train, sweep, tune, eval, study, envs (see "
    "`dockgrasp --help`)",
    file=sys.stderr,
  )
  return 2


def train_main(argv: list[str] | None = None) -> int:
  from dockgrasp_mjx.cli import train

  return train.main(sys.argv[1:] if argv is None else argv, sweep=False)


def sweep_main(argv: list[str] | None = None) -> int:
  from dockgrasp_mjx.cli import train

  return train.main(sys.argv[1:] if argv is None else argv, sweep=True)


def tune_main(argv: list[str] | None = None) -> int:
  from dockgrasp_mjx.cli import tune

  return tune.main(sys.argv[1:] if argv is None else argv)


def eval_main(argv: list[str] | None = None) -> int:
  from dockgrasp_mjx.cli import eval as eval_cli

  return eval_cli.main(sys.argv[1:] if argv is None else argv)


def study_main(argv: list[str] | None = None) -> int:
  """`dockgrasp study NAME [ARGS...]`: runs dockgrasp_mjx/studies/NAME.py's main with ARGS;
  without a name (or with --list) prints the studies."""
  import importlib

  from dockgrasp_mjx import studies

  argv = sys.argv[1:] if argv is None else list(argv)
  if not argv or argv[0] in ("--list", "-h", "--help"):
    print("usage: dockgrasp study NAME [ARGS...]   (`dockgrasp study NAME --help` for its flags)\n")
    print(studies.listing())
    return 0
  name, rest = argv[0], argv[1:]
  if name not in studies.STUDIES:
    print(f"error: unknown study {name!r}; `dockgrasp study --list` names them", file=sys.stderr)
    return 2
  return importlib.import_module(f"dockgrasp_mjx.studies.{name}").main(rest)


def envs_main(argv: list[str] | None = None) -> int:
  """`dockgrasp envs`: every registered environment with its scenes, sizes and baselines."""
  argv = sys.argv[1:] if argv is None else list(argv)
  if argv and argv[0] not in ("-h", "--help"):
    print(f"error: `dockgrasp envs` takes no arguments, got {' '.join(argv)}", file=sys.stderr)
    return 2
  from dockgrasp_mjx.envs import registry

  if argv:
    print("usage: dockgrasp envs\n\nLists the environments (train / eval --env NAME).")
    return 0
  for name in registry.names():
    try:
      spec = registry.get(name)
    except Exception as e:  # noqa: BLE001 - a broken plug-in is listed, not fatal
      print(f"{name:12s} (cannot be loaded: {str(e).splitlines()[0]})")
      continue
    cfg = registry.config_for(name)
    default = " (default)" if name == registry.DEFAULT else ""
    print(f"{name}{default}: {spec.summary}")
    scenes = ", ".join(f"{k} = {v}" for k, v in spec.scenes.items())
    baselines = ", ".join(spec.baselines) or "none"
    print(
      f"  scenes: {scenes}; observation {spec.observation_size(cfg)}, action "
      f"{spec.action_size}; baselines: {baselines}"
    )
  return 0
