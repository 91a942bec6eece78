"""`dockgrasp eval`: evaluate trained policies and the scripted controller, report sea motion,
tabulate ablations, tabulate robustness over a grid of scene parameters.

  dockgrasp eval policy --sea-states 0 1 2 --episodes 1000 --md results.md --plot plots/
  dockgrasp eval policy --checkpoint runs/fast --wave-model regular --video policy.mp4
  dockgrasp eval policy --episodes 64 --hull.current-speed 0.5 --hull.buoyancy-samples 24
  dockgrasp eval scripted --scene-params.support-offset-m -0.1 --scene-params.cube-mass-kg 2
  dockgrasp eval scripted --sea-states 0 1 2 --episodes 1000 --json scripted.json
  dockgrasp eval motion --sea-states 0 1 2 --wave-model mbzirc --seconds 60 --json motion.json
  dockgrasp eval table a.json b.json --group static='seed_*' --group waves='member_*' --md t.md
  dockgrasp eval robustness --sea-states 0 1 2 --episodes 256 --json r.json --md r.md --plot r/
  dockgrasp eval robustness --no-policy --grid.parameters cube_mass_kg --grid.cube-mass-kg 0.5 2

The conditions (sea states, wave model, episodes, seconds, seed, static, batch) are the fields of
config.EvalConfig, flags without a prefix, each default written there once. The overrides of the
environment are its own config dataclasses: `--waves.*` (config.WaveConfig; its model and sea
state are --wave-model and --sea-states; the mean direction --waves.mean-direction-rad),
`--hull.*` (config.HullConfig: current and its direction --hull.current-direction-rad, buoyancy
points, station keeping), `--solver.*` (config.SolverConfig), `--scene-params.*`
(config.SceneParamsConfig: support height offset, cube edge, mass and friction;
docs/scene_parameters.md) and `--speed-scale`. `eval policy` reads the policy's policy.json first,
so every override left out keeps the policy's training config (and --help shows it). A flag
removed in 0.10 is refused with its --hull.* spelling (cli/removed.py).

One module per subcommand wires it (policy, scripted, motion, table, robustness); `args` holds the
arguments they share, `outputs` what they write and say, `report` an evaluation's run and report.

Ctrl-C or SIGTERM (what a batch scheduler sends) stops an evaluation within about a second: the
conditions already done are printed, with --json written to NAME.partial.json ("complete": false),
and the command exits with 130 (the episodes run in a worker thread, so that a long compiled call
does not hold the signal back; the process then exits at once, leaving that call unfinished).
Every output path (--json, --csv, --md, --plot, --video) is checked before the evaluation starts;
each file is written whole or not at all (files.atomic_write), after the results are printed, and
one that still cannot be written goes to the temporary folder, said in one line (exit 1).
"""

from __future__ import annotations

import sys
from typing import Annotated

import tyro

from dockgrasp_mjx import signals, xla_flags
from dockgrasp_mjx.cli import backend, parsing, removed
from dockgrasp_mjx.cli.eval import motion, outputs, policy, robustness, scripted, table
from dockgrasp_mjx.signals import INTERRUPTED, hard_exit as stop

PROG = "dockgrasp eval"
SUBCOMMANDS = ("policy", "scripted", "motion", "table", "robustness")


def parse(commands, argv: list[str]):
  """tyro.cli over the subcommands (parsing.parse: a parse error is one `error: ...` line)."""
  sub = argv[0] if argv and argv[0] in SUBCOMMANDS else ""
  return parsing.parse(
    commands,
    argv,
    prog=PROG,
    error_prog=f"{PROG} {sub}".strip(),
    description=__doc__.split("\n\n")[0].replace("\n", " "),
  )


def commands(policy_args: policy.Policy, robust: robustness.Robustness | None = None):
  """The subcommands, the defaults of `eval policy` (and `eval robustness`) those of the policy's
  training config."""
  return (
    Annotated[policy.Policy, tyro.conf.subcommand("policy", default=policy_args)]
    | Annotated[scripted.Scripted, tyro.conf.subcommand("scripted", default=scripted.Scripted())]
    | Annotated[motion.Motion, tyro.conf.subcommand("motion", default=motion.Motion())]
    | Annotated[table.Table, tyro.conf.subcommand("table")]
    | Annotated[
      robustness.Robustness,
      tyro.conf.subcommand("robustness", default=robust or robustness.Robustness()),
    ]
  )


def main(argv: list[str] | None = None) -> int:
  """`dockgrasp eval SUBCOMMAND ...` (argv: the arguments after `eval`; default sys.argv[1:]).

  SIGTERM is handled as Ctrl-C throughout (signals.interrupts_as_keyboard): the conditions done
  are kept (see each subcommand), and a signal outside an evaluation (while jax is imported, a
  policy loads or the outputs are written) ends in one line; exit 130 either way."""
  outputs.RUNNING.clear()
  with signals.interrupts_as_keyboard():
    try:
      return _main(argv)
    except KeyboardInterrupt as e:
      name = e.args[0] if e.args and isinstance(e.args[0], str) else "SIGINT"
      written = [str(p) for p in outputs.RUNNING[0].written] if outputs.RUNNING else []
      outputs.stderr(
        f"interrupted ({name}); "
        + (f"wrote {', '.join(written)}" if written else "nothing written")
      )
      return stop(INTERRUPTED)


def _main(argv: list[str] | None) -> int:
  xla_flags.set_cpu_flags()  # before jax is imported: MJX on XLA:CPU 0.10 is ~100x faster
  xla_flags.set_eval_flags()  # no GPU autotuning: a shorter cold compile, the same run time
  xla_flags.set_compile_cache()  # XLA programs kept on disk: a later run skips their compile
  argv = list(sys.argv[1:] if argv is None else argv)
  try:
    removed.check(argv, "eval")
  except ValueError as e:
    return outputs.error(e)
  if "--video" in argv:
    xla_flags.set_headless_gl()
  base = None
  policies = argv and (
    argv[0] == "policy" or (argv[0] == "robustness" and "--no-policy" not in argv)
  )
  if policies:
    try:
      _, base = policy.policy_base(argv[1:])
    except (FileNotFoundError, ValueError, KeyError) as e:
      return outputs.error(e)
  defaults = policy.policy_default(base), policy.policy_default(base, robustness.Robustness)
  try:
    cmd = parse(commands(*defaults), argv)
  except SystemExit as e:
    return e.code if isinstance(e.code, int) else 2
  if not isinstance(cmd, table.Table):  # every other subcommand runs jax
    try:
      backend.check()
    except ValueError as e:
      return outputs.error(e)
  if isinstance(cmd, policy.Policy):
    return policy.run(cmd, base)
  if isinstance(cmd, robustness.Robustness):
    return robustness.run(cmd, base if cmd.policy else None)
  if isinstance(cmd, scripted.Scripted):
    return scripted.run(cmd)
  if isinstance(cmd, motion.Motion):
    return motion.run(cmd)
  if isinstance(cmd, table.Table):
    return table.run(cmd)
  raise AssertionError(cmd)
