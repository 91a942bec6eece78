"""`dockgrasp eval scripted`: the privileged scripted controller (and the oracle) of an
environment on the static scene and the dock, and a video of it."""

from __future__ import annotations

import dataclasses
import pathlib
from typing import Annotated

import tyro

from dockgrasp_mjx import config
from dockgrasp_mjx.cli.eval import args as eval_args, outputs, report
from dockgrasp_mjx.envs import registry
from dockgrasp_mjx.signals import INTERRUPTED


@dataclasses.dataclass(frozen=True)
class ScriptedEvalConfig(config.EvalConfig):
  """config.EvalConfig with the episodes optional: a video alone runs none."""

  episodes: Annotated[
    int | None,
    tyro.conf.arg(
      help_behavior_hint=f"(default: {config.EvalConfig.episodes}; 0 with --video: the video only)"
    ),
  ] = None
  """episodes per condition"""


@dataclasses.dataclass(frozen=True)
class Scripted:
  """Evaluate the privileged scripted controller: static scene (training horizon) and the dock."""

  env: str = registry.DEFAULT
  """the environment whose scripted baseline runs (`dockgrasp envs` lists them)"""
  evaluation: Annotated[ScriptedEvalConfig, tyro.conf.arg(name="")] = ScriptedEvalConfig(
    static=True
  )
  oracle: bool = False
  """also evaluate the privileged oracle on the same episodes (envs/grasp/oracle.py: the scripted controller timing its grasp on the future waves)"""
  scripted: bool = True
  """evaluate the scripted controller (--no-scripted --oracle: the oracle alone)"""
  json: pathlib.Path | None = None
  """write the rows as JSON here"""
  md: pathlib.Path | None = None
  """write the table as markdown here"""
  video: pathlib.Path | None = None
  """render one dock episode per sea state to this .mp4 or .gif"""
  overrides: eval_args.EnvArg = eval_args.EnvOverrides()


def run(args: Scripted) -> int:
  from dockgrasp_mjx.evaluation import evaluate as ev

  w = outputs.writes()
  episodes = args.evaluation.episodes
  if episodes is None:
    episodes = 0 if args.video else config.EvalConfig.episodes
  try:
    outputs.check_outputs(args)
    if episodes < 0 or (episodes == 0 and args.video is None):
      raise ValueError(f"--episodes must be >= 1, got {episodes}")
    if not args.scripted and not args.oracle and episodes > 0:
      raise ValueError("nothing to evaluate: --no-scripted needs --oracle (the oracle alone)")
    env_spec = registry.get(args.env)
    base = args.overrides.apply(registry.config_for(args.env))
    spec = eval_args.eval_spec(base, args.evaluation, episodes=max(episodes, 1))
    spec.validate()
    agents = [ev.Agent("scripted", env_spec.baseline("scripted"))] if args.scripted else []
    if args.oracle and episodes > 0:
      agents.append(ev.Agent("oracle", env_spec.baseline("oracle")))
  except ValueError as e:
    return outputs.error(e)
  if episodes > 0:
    code, _ = report.evaluate_and_report(spec, agents, args, w)
    if code == 2 or code == INTERRUPTED:
      return code
  if args.video is not None:
    return report.video("scripted", spec, env_spec.baseline("scripted"), args.video, w)
  return w.code
