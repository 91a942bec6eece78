"""`dockgrasp train` and `dockgrasp sweep`: one tyro command line over the config dataclasses.

The preset (a scale and the conditions, presets.py) or, with --resume, the run's saved config is read first,
so that every other flag's default (and --help) is that of the config actually chosen.
"""

from __future__ import annotations

import argparse
import dataclasses
import pathlib
import shlex
import sys
from typing import Annotated

import tyro

from dockgrasp_mjx import config, presets, signals, xla_flags
from dockgrasp_mjx.cli import backend, parsing, removed


@dataclasses.dataclass(frozen=True)
class RunOptions:
  """Where the run goes and what it starts from."""

  preset: str = "paper"
  """the scale (paper, fast, cpu, smoke); chosen before the other flags apply (see the list above)"""
  config: pathlib.Path | None = None
  """start from the config in this JSON file instead of a preset (a run's config.json, or the best_config.json of `dockgrasp tune`); the other flags apply on top"""
  conditions: str | None = None
  """the seas, currents and randomisation ranges trained in (static, waves_spectral, waves_mbzirc, ...; default static); see the list above"""
  out: pathlib.Path | None = None
  """run folder (default runs/PRESET, or runs/PRESET_CONDITIONS for conditions other than static)"""
  resume: pathlib.Path | None = None
  """continue the run in this folder with its saved config; --max-env-steps, --max-wall-s and --target-success given with it change that run's limits (e.g. to train it longer)"""
  init_from: pathlib.Path | None = None
  """start a new run from the networks (actor, critics, alpha, optimisers, normaliser) of this run folder's newest checkpoint (a sweep folder: member i from its member_NN), e.g. wave-aware training from the static agent; sizes must match"""
  force: bool = False
  """replace an existing run folder (only one that dockgrasp wrote, holding nothing else)"""


@dataclasses.dataclass(frozen=True)
class Train:
  """Train SAC on an environment (default: grasp, the paper's)."""

  cfg: Annotated[config.TrainConfig, tyro.conf.arg(name="")]
  run: Annotated[RunOptions, tyro.conf.arg(name="")] = RunOptions()
  dist: Annotated[config.DistributedConfig, tyro.conf.arg(name="")] = config.DistributedConfig()


@dataclasses.dataclass(frozen=True)
class Sweep(Train):
  """Train every combination of seeds and hyperparameters in one vmapped program."""

  sweep: config.SweepConfig = config.SweepConfig()


def first_pass(argv: list[str]) -> argparse.Namespace:
  p = argparse.ArgumentParser(add_help=False)
  p.add_argument("--preset", default="paper")
  p.add_argument("--config", default=None)
  p.add_argument("--conditions", default=None)
  p.add_argument("--resume", default=None)
  p.add_argument("--env", default=None)
  known, _ = p.parse_known_args(argv)
  return known


def _without_env(argv: list[str]) -> list[str]:
  """argv less `--env NAME` / `--env=NAME` (read by the first pass; `--env.FIELD` flags stay)."""
  out, skip = [], False
  for i, a in enumerate(argv):
    if skip:
      skip = False
    elif a == "--env":
      skip = i + 1 < len(argv)
    elif not a.startswith("--env="):
      out.append(a)
  return out


def _env_name(first: argparse.Namespace) -> str | None:
  """The --env name after a registry check (ValueError listing the names); None if not given."""
  if first.env is None:
    return None
  from dockgrasp_mjx.envs import registry

  registry.get(first.env)
  return first.env


def _preset(scale: str, conditions: str | None, first: argparse.Namespace) -> config.TrainConfig:
  """The preset's TrainConfig for the --env of `first`, its episodes raised to that
  environment's least length (registry.config_for)."""
  from dockgrasp_mjx.envs import registry

  if first.config is not None:
    if first.conditions is not None or first.env is not None:
      raise ValueError(
        "--config gives the whole config, its environment and conditions included; leave out "
        "--conditions and --env (set single fields with their flags)"
      )
    return config.load_file(first.config)
  cfg = presets.train_preset(scale, conditions, _env_name(first))
  return dataclasses.replace(cfg, env=registry.config_for(cfg.env.name, cfg.env))


def _run_options(first: argparse.Namespace) -> RunOptions:
  config_file = None if first.config is None else pathlib.Path(first.config)
  return RunOptions(preset=first.preset, conditions=first.conditions, config=config_file)


def config_of(argv: list[str]) -> config.TrainConfig:
  """The TrainConfig that `dockgrasp train ARGV` (no --resume) trains, parsed as `_main` parses
  it and not validated; a parse error raises SystemExit(2) after its `error: ...` line."""
  first = first_pass(argv)
  removed.check(argv, "train")
  base = _preset(first.preset, first.conditions, first)
  default = Train(cfg=base, run=_run_options(first))
  return parsing.parse(Train, _without_env(argv), prog="dockgrasp train", default=default).cfg


def _changed(a, b, prefix: str = "") -> list[str]:
  """Dotted names of the fields where config dataclasses a and b differ."""
  out = []
  for f in dataclasses.fields(a):
    x, y = getattr(a, f.name), getattr(b, f.name)
    if dataclasses.is_dataclass(x):
      out += _changed(x, y, f"{prefix}{f.name}.")
    elif x != y:
      out.append(prefix + f.name)
  return out


def _fmt(v) -> str:
  if isinstance(v, float):
    return f"{v:.3f}" if abs(v) < 1e4 else f"{v:,.0f}"
  if isinstance(v, list):
    return "[" + ", ".join(_fmt(x) for x in v) + "]"
  return f"{v:,}" if isinstance(v, int) else str(v)


def _check_resumable(run_dir: pathlib.Path, name: str) -> None:
  """A run folder that a killed start left before its config.json: the way to start it over."""
  from dockgrasp_mjx.run import run_dir as run_dir_lib

  if (run_dir / run_dir_lib.MARKER).is_file() and not (run_dir / "config.json").exists():
    raise FileNotFoundError(
      f"{run_dir} holds a run that stopped before its config was written; start it over with "
      f"`dockgrasp {name} --out {run_dir}` and the flags it was started with"
    )


def flag_names(message: str, sweep: bool) -> str:
  """A validation message with its config field names spelled as the flags of --help."""
  message = parsing.with_flags(message, config.TrainConfig)
  return parsing.with_flags(message, config.SweepConfig, "sweep.") if sweep else message


def main(argv: list[str], sweep: bool) -> int:
  """`dockgrasp train` / `dockgrasp sweep`: an error is one `error: ...` line (exit 2); Ctrl-C or
  SIGTERM before the first checkpoint leaves nothing behind (exit 130), after it saves the run."""
  try:
    with signals.interrupts_as_keyboard():  # until the training loop installs its own handler
      code = _main(argv, sweep)
  except signals.Interrupted as e:  # during the run's set-up: what it wrote is gone
    print(f"\n{e.signame} during set-up: stopped; nothing of the run was kept", file=sys.stderr)
    code = signals.INTERRUPTED
  except KeyboardInterrupt as e:
    what = e.args[0] if e.args and str(e.args[0]).startswith("SIG") else "SIGINT"
    print(f"\n{what} before training started: stopped; nothing was written", file=sys.stderr)
    code = signals.INTERRUPTED
  return signals.hard_exit(code) if code == signals.INTERRUPTED else code


def _main(argv: list[str], sweep: bool) -> int:
  xla_flags.set_cpu_flags()  # before jax is imported: MJX on XLA:CPU 0.10 is ~100x faster
  xla_flags.set_compile_cache()  # XLA programs kept on disk: a later run skips their compile
  name = "sweep" if sweep else "train"
  first = first_pass(argv)
  saved_sweep = None
  try:
    removed.check(argv, name)
    if first.resume is not None:
      _check_resumable(pathlib.Path(first.resume), name)
      base, saved_sweep = config.load_run(first.resume)
      if (saved_sweep is not None) != sweep:
        other = "sweep" if saved_sweep is not None else "train"
        raise ValueError(f"{first.resume} is a {other} run; resume it with `dockgrasp {other}`")
      if first.env is not None and first.env != base.env.name:
        raise ValueError(
          f"{first.resume} trains environment {base.env.name!r}; leave out --env {first.env}"
        )
      scale, conditions = "(saved run)", "(saved run)"
    else:
      scale, conditions = presets.resolve(first.preset, first.conditions)
      base = _preset(scale, conditions, first)
  except (ValueError, FileNotFoundError) as e:
    print(f"error: {e}", file=sys.stderr)
    return 2
  run = _run_options(first)
  cls = Sweep if sweep else Train
  default = cls(cfg=base, run=run)
  if sweep:
    default = dataclasses.replace(default, sweep=saved_sweep or config.SweepConfig())
  source = (
    f"the run in {first.resume}"
    if first.resume is not None
    else f"--config {first.config}"
    if first.config is not None
    else f"--preset {scale} --conditions {conditions}"
  )
  other = (
    "Several seeds or hyperparameters in one vmapped program: `dockgrasp sweep`, the same flags "
    "plus --sweep.*."
    if not sweep
    else "Each member is a full run; a sweep folder holds member_NN/ per member."
  )
  from dockgrasp_mjx.envs import registry

  envs = ", ".join(registry.names())
  description = (
    f"{cls.__doc__} {other}\n\nThe defaults shown are those of {source}.\n\n"
    f"Environments (--env NAME, default {registry.DEFAULT}): {envs}.\n\n{presets.help_text()}"
  )
  try:
    args = parsing.parse(
      cls, _without_env(argv), prog=f"dockgrasp {name}", default=default, description=description
    )
  except SystemExit as e:
    return e.code if isinstance(e.code, int) else 2
  try:
    args.dist.validate()
    limits = None
    if args.run.resume is not None:
      changed = _changed(args.cfg, base)
      bad = [c for c in changed if c not in config.RESUME_LIMITS]
      if bad:
        allowed = ", ".join(parsing.flag_of(c) for c in config.RESUME_LIMITS)
        raise ValueError(
          f"a resumed run keeps its config; only {allowed} may change, not "
          f"{', '.join(parsing.flag_of(c) for c in bad)}"
        )
      if sweep and args.sweep != saved_sweep:
        raise ValueError("a resumed sweep keeps its members; --sweep.* cannot change")
      limits = {k: getattr(args.cfg, k) for k in changed}
    else:
      args.cfg.validate()
      if sweep:
        args.sweep.validate(args.cfg.sac)
  except ValueError as e:
    print(f"error: {flag_names(str(e), sweep)}", file=sys.stderr)
    return 2
  from dockgrasp_mjx.run import distributed, loop  # jax is imported from here on

  try:
    backend.check()
    distributed.initialize(args.dist)
    if args.run.resume is None:  # the scene parameters against the model, before any writing
      from dockgrasp_mjx.agents import registry as agents
      from dockgrasp_mjx.envs import registry

      agents.of(args.cfg)  # a registered agent
      registry.of(args.cfg.env).validate(args.cfg.env)
  except ValueError as e:
    print(f"error: {flag_names(str(e), sweep)}", file=sys.stderr)
    return 2
  command = f"dockgrasp {name} " + shlex.join(argv)
  if args.run.resume is not None:
    out = args.run.resume
  else:
    default_out = scale if conditions == "static" else f"{scale}_{conditions}"
    if first.config is not None:
      default_out = pathlib.Path(first.config).stem
    out = args.run.out or pathlib.Path("runs") / (f"sweep_{default_out}" if sweep else default_out)
  try:
    summary = loop.train(
      args.cfg,
      out,
      sweep=args.sweep if sweep else None,
      resume=args.run.resume is not None,
      force=args.run.force,
      command=command,
      resume_limits=limits,
      init_from=args.run.init_from,
    )
  except (OSError, ValueError, loop.TrainingDiverged) as e:  # OSError: a checkpoint not written
    print(f"error: {' '.join(str(e).split())}", file=sys.stderr)
    return 2
  keys = ("status", "env_steps", "grad_steps", "eval_success", "wall_s", "compile_s")
  print("summary: " + ", ".join(f"{k}={_fmt(summary[k])}" for k in keys if k in summary))
  print(f"wrote {out}/ (config.json, metrics.jsonl, checkpoints/, policy.msgpack, summary.json)")
  return 130 if summary.get("status") == "interrupted" else 0
