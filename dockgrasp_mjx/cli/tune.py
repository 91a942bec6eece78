"""`dockgrasp tune`: an Optuna search over TrainConfig fields, its trials batched into vmapped
programs (dockgrasp_mjx/tune/).

  dockgrasp tune --preset cpu --space cpu --trials 16 --out runs/tune_cpu
  dockgrasp tune --preset cpu --param sac.learning_rate=log:1e-4:1e-3 --trials 8
  dockgrasp tune --resume --out runs/tune_cpu ...            # the same flags: continue it
  dockgrasp tune --storage postgresql://host/db --study cpu ...   # one worker per machine

Every flag that `dockgrasp train` takes (--preset, --env, --conditions, --config, --sac.*, ...)
sets the base config that the trials vary; its --max-env-steps is each trial's budget.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import shlex
import sys

from dockgrasp_mjx import files, signals, xla_flags

MARKER = ".dockgrasp_tune"


def build_parser() -> argparse.ArgumentParser:
  p = argparse.ArgumentParser(
    prog="dockgrasp tune",
    description="Search hyperparameters with Optuna; trials run as members of vmapped programs. "
    "Any `dockgrasp train` flag sets the base config (e.g. --preset cpu --env grasp).",
    epilog="docs/tuning.md: the search-space file, objectives, pruning, storage, workers.",
  )
  a = p.add_argument
  a("--space", help="search space: a TOML or JSON file ([params.NAME] tables), or cpu / fast "
    "(the built-in spaces around those presets)")  # fmt: skip
  a("--param", action="append", default=[], metavar="FIELD=SPEC", help="a searched field, e.g. "
    "sac.learning_rate=log:1e-4:1e-3, sac.batch_size=choice:128,256 (repeatable)")  # fmt: skip
  a("--trials", type=int, default=16, help="finished (complete or pruned) trials of the study")
  a("--members", type=int, default=2, help="trials per program (members of one vmapped epoch)")
  a("--trials-per-program", type=int, default=0, help="trials one program takes in all, the "
    "replacements of finished and pruned members included (0: 2 x --members)")  # fmt: skip
  a("--objective", default="time", help="time (to --target; default), env_steps or success")
  a("--target", type=float, default=None, help="success that ends a time / env_steps trial "
    "(default: the base config's target_success)")  # fmt: skip
  a("--sampler", default="tpe", help="tpe (default), random or cmaes")
  a("--pruner", default="median", help="median (default), halving or none")
  a("--prune-startup", type=int, default=4, help="complete trials before the median prunes")
  a("--prune-warmup-env-steps", type=int, default=0, help="env steps before a trial may be pruned")
  a("--seed", type=int, default=0, help="the sampler's seed")
  a("--out", type=pathlib.Path, default=None, help="tune folder (default runs/tune_PRESET)")
  a("--storage", default=None, help="SQLAlchemy URL of the study (default: SQLite in --out)")
  a("--study", default="tune", help="the study's name in its storage")
  a("--resume", action="store_true", help="continue the study in --out (or --storage)")
  return p


def main(argv: list[str]) -> int:
  """An error is one `error: ...` line (exit 2); Ctrl-C / SIGTERM stop after the current epoch,
  failing the running trials and keeping every finished one (exit 130)."""
  try:
    with signals.interrupts_as_keyboard():
      code = _main(argv)
  except (KeyboardInterrupt, signals.Interrupted) as e:
    what = getattr(e, "signame", None) or (e.args[0] if e.args else "SIGINT")
    print(f"\n{what} before the first trial ran: stopped", file=sys.stderr)
    code = signals.INTERRUPTED
  return signals.hard_exit(code) if code == signals.INTERRUPTED else code


def _out_dir(out: pathlib.Path, resume: bool) -> None:
  """A tune folder: new, or one that dockgrasp tune made (never another folder)."""
  files.check_output("--out", out, folder=True)
  if out.exists() and not (out / MARKER).exists():
    if any(out.iterdir()):
      raise ValueError(f"{out} exists and is not a tune folder; choose a new --out")
  if resume and not (out / MARKER).exists():
    raise ValueError(f"--resume: {out} is not a tune folder (no study started there)")
  out.mkdir(parents=True, exist_ok=True)
  (out / MARKER).touch()


def _main(argv: list[str]) -> int:
  xla_flags.set_cpu_flags()
  xla_flags.set_compile_cache()
  parser = build_parser()
  args, rest = parser.parse_known_args(argv)
  from dockgrasp_mjx.cli import train
  from dockgrasp_mjx.tune import objective as objective_lib, space

  try:
    params = [space.parse_flag(t) for t in args.param]
    if args.space is not None:
      params = space.load(args.space) + params
    params = space.combine(params)
    if args.trials < 1 or args.members < 1 or args.trials_per_program < 0:
      raise ValueError("--trials and --members must be >= 1, --trials-per-program >= 0")
  except (ValueError, FileNotFoundError) as e:
    print(f"error: {e}", file=sys.stderr)
    return 2
  try:
    base = train.config_of(rest)
  except SystemExit as e:
    return e.code if isinstance(e.code, int) else 2
  try:
    base.validate()
    target = base.target_success if args.target is None else args.target
    objective = objective_lib.Objective(args.objective, min(target, 1.0))
  except ValueError as e:
    print(f"error: {train.flag_names(str(e), False)}", file=sys.stderr)
    return 2
  first = train.first_pass(rest)
  out = args.out or pathlib.Path("runs") / f"tune_{first.preset}"
  try:
    _out_dir(out, args.resume)
  except (ValueError, files.OutputError) as e:
    print(f"error: {e}", file=sys.stderr)
    return 2
  from tqdm import tqdm

  from dockgrasp_mjx.tune import report, study as study_lib

  url = args.storage or study_lib.sqlite_url(out / "study.db")
  command = "dockgrasp tune " + shlex.join(argv)
  try:
    from dockgrasp_mjx.cli import backend

    backend.check()
    smp = study_lib.sampler(args.sampler, args.seed)
    prn = study_lib.pruner(args.pruner, args.prune_startup, args.prune_warmup_env_steps)
    st = study_lib.open_study(
      url,
      args.study,
      objective.direction,
      base,
      smp,
      prn,
      create=not args.resume,
      join=args.resume or args.storage is not None,
    )
  except ValueError as e:
    print(f"error: {e}", file=sys.stderr)
    return 2
  stale = study_lib.fail_stale(st)
  if stale:
    print(f"trials {stale} were left running by a process that is gone: marked failed")
  files.write_json(out / "tune.json", {"command": command, "storage": url, "study": args.study})
  bar = tqdm(total=args.trials, unit="trial", dynamic_ncols=True)

  def log(line: str) -> None:
    bar.write(line)
    done = tuner.counts()[0]
    bar.update(max(0, min(args.trials, done) - bar.n))

  tuner = study_lib.Tuner(st, base, params, objective, trials_dir=out / "trials", log=log)
  bar.update(min(args.trials, tuner.counts()[0]))  # the trials finished before this worker
  stop = signals.StopRequest()
  code = 0
  try:
    with stop.installed():
      tuner.run(args.trials, args.members, stop, args.trials_per_program)
  except signals.Interrupted as e:
    stop.requested = e.signame
  finally:
    bar.close()
  if stop.requested is not None:
    failed = tuner.fail_running(stop.requested)
    print(
      f"{stop.requested}: stopped; trials {failed} were running and are marked failed; the "
      f"finished ones are kept. Continue with `dockgrasp tune --resume --out {out} ...`"
    )
    code = signals.INTERRUPTED
  written = report.write(st, params, out, url)
  print(report.markdown(report.trial_rows(st, params)))
  if "best_config.json" in written:
    best = report.best_trial(st)
    print(
      f"best: trial {best.number}, {args.objective} {best.value:.4g}, {json.dumps(best.params)}"
    )
  print(f"wrote {out}/ ({', '.join(written)}); look at the study: {report.dashboard_command(url)}")
  return code
