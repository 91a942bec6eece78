"""`dockgrasp eval policy`: trained policies (default: the shipped one) across sea states, beside
the scripted baseline and the paper's numbers, on the same episodes; and the policy loading that
`eval robustness` shares (checkpoints, their names, the first one's training config as the
overrides' defaults)."""

from __future__ import annotations

import dataclasses
import pathlib
from typing import Annotated

import tyro

from dockgrasp_mjx import config, resources
from dockgrasp_mjx.cli.eval import args as eval_args, outputs, report
from dockgrasp_mjx.envs import registry
from dockgrasp_mjx.signals import INTERRUPTED

Checkpoints = Annotated[
  tuple[pathlib.Path, ...],
  tyro.conf.arg(help_behavior_hint="(default: policies/wave_sac_cpu_randomized)"),
]


@dataclasses.dataclass(frozen=True)
class Policy:
  """Evaluate a trained policy (default: the shipped randomised one, policies/wave_sac_cpu_randomized) across sea states, beside the scripted baseline and the paper's numbers; overrides left out keep the policy's training config."""

  checkpoint: Checkpoints = ()
  """run folders or policy.msgpack files written by `dockgrasp train` (the paper's static-scene policy is policies/static_sac_cpu, the rough-sea one policies/wave_sac_spectral_cpu_3seeds/seed_00); with several, each is a column of the table (named by its folder) on the same episodes"""
  evaluation: eval_args.EvalArg = config.EvalConfig()
  baseline: bool = True
  """also evaluate the scripted baseline on the same episodes"""
  oracle: bool = False
  """also evaluate the privileged oracle on the same episodes (envs/grasp/oracle.py: the scripted controller timing its grasp on the future waves)"""
  oracle_timed: bool = False
  """also evaluate each policy with the oracle's timing (privileged: it hovers above the cube until the oracle's start, then the policy acts), as column NAME_timed"""
  json: pathlib.Path | None = None
  """write the rows (full precision), the policies' provenance and the env config as JSON here"""
  csv: pathlib.Path | None = None
  """write the rows as CSV here"""
  md: pathlib.Path | None = None
  """write the table as markdown here"""
  plot: pathlib.Path | None = None
  """folder for distance_vs_time.png and success_vs_sea_state.png"""
  video: pathlib.Path | None = None
  """render one episode per sea state with the policy (.mp4 or .gif)"""
  overrides: eval_args.EnvArg = eval_args.EnvOverrides()


def default_policy() -> pathlib.Path:
  """The policy `eval policy` evaluates without --checkpoint (resources.DEFAULT_POLICY)."""
  return resources.policy_dir()


def agent_names(paths) -> list[str]:
  """Table names of checkpoints: each one's folder (or its msgpack's folder), with the folder
  above it where two would otherwise share a name (static/member_00, waves/member_00)."""
  dirs = [
    pathlib.Path(p).parent if pathlib.Path(p).suffix == ".msgpack" else pathlib.Path(p)
    for p in paths
  ]
  names = [d.name for d in dirs]
  if len(set(names)) < len(names):
    names = [f"{d.parent.name}/{d.name}" for d in dirs]
  if len(set(names)) < len(names):
    names = [str(d) for d in dirs]
  return names


def policy_base(argv: list[str]) -> tuple[list[pathlib.Path], config.EnvConfig | None]:
  """The checkpoints of `eval policy` (first pass over argv) and the first one's training env
  config (None if its policy.json has none)."""
  import argparse

  from dockgrasp_mjx.run import checkpoints

  p = argparse.ArgumentParser(add_help=False)
  p.add_argument("--checkpoint", nargs="*", type=pathlib.Path, default=[])
  known, _ = p.parse_known_args(argv)
  paths = list(known.checkpoint) or [default_policy()]
  meta = checkpoints.policy_meta(paths[0])
  return paths, (config.from_dict(config.EnvConfig, meta["env"]) if "env" in meta else None)


def policy_default(base: config.EnvConfig | None, cls: type = Policy):
  """`eval policy`'s (or `cls`'s: Robustness) defaults: the overrides at the values of the
  training config `base` (EnvOverrides.of)."""
  if base is None:
    return cls()
  return dataclasses.replace(cls(), overrides=eval_args.EnvOverrides.of(base))


def load_policies(paths, base: config.EnvConfig | None):
  """(the first policy's training config, [(nets, params, meta)] of every path); `base`: that
  config if already read (None: read here)."""
  from dockgrasp_mjx.run import checkpoints

  if base is None:
    first = checkpoints.policy_meta(paths[0])  # the env (and observation variant) of the run
    if "env" not in first:
      raise ValueError(
        f"{paths[0]}: its policy.json has no 'env' (the environment it was trained on); export "
        "the policy again with this version of dockgrasp_mjx"
      )
    base = config.from_dict(config.EnvConfig, first["env"])
  spec = registry.of(base)
  loaded = [
    checkpoints.load_policy(p, spec.observation_size(base), spec.action_size) for p in paths
  ]
  return base, loaded


def trained_agents(paths, loaded) -> tuple[list, dict]:
  """One evaluate.Agent per loaded policy (named "policy" if alone, else by agent_names) and the
  provenance items of the JSON (policy, policy_meta, policies)."""
  from dockgrasp_mjx.evaluation import evaluate as ev, policies

  fns = {}  # one policy function per network shape: params are jit arguments, so policies of
  agents = []  # the same shape share one compiled rollout and run side by side
  for name, (nets, prm, m) in zip(["policy"] if len(paths) == 1 else agent_names(paths), loaded):
    shape = (tuple(m["actor_hidden"]), m["normalize_obs"])
    fns.setdefault(shape, policies.actor_policy(nets))
    agents.append(ev.Agent(name, fns[shape], prm))
  keep = ("command", "git_sha", "env_steps", "grad_steps", "train_summary", "sweep_member")
  meta = loaded[0][2]
  provenance = {
    "policy": str(paths[0]),
    "policy_meta": {k: meta.get(k) for k in keep},
    "policies": {
      a.name: {"path": str(p), **{k: m.get(k) for k in keep}}
      for a, p, (_, _, m) in zip(agents, paths, loaded)
    },
  }
  return agents, provenance


def run(args: Policy, base: config.EnvConfig | None = None) -> int:
  """`eval policy`; `base`: the training config of the first checkpoint (read again if None)."""
  from dockgrasp_mjx.evaluation import evaluate as ev, plots, rollouts

  w = outputs.writes()
  paths = list(args.checkpoint) or [default_policy()]
  try:
    outputs.check_outputs(args)
    base, loaded = load_policies(paths, base)
    env = args.overrides.apply(base)
    spec = eval_args.eval_spec(env, args.evaluation)
    spec.validate()
    env_spec = registry.of(env)
    trained, provenance = trained_agents(paths, loaded)
    agents = list(trained)
    if args.baseline:
      agents.append(ev.Agent("scripted", env_spec.baseline("scripted")))
    if args.oracle:
      agents.append(ev.Agent("oracle", env_spec.baseline("oracle")))
    if args.oracle_timed:
      if env_spec.timed is None:
        raise ValueError(f"environment {env.name!r} has no oracle to time a policy with")
      agents += [ev.Agent(f"{a.name}_timed", env_spec.timed(a.policy), a.params) for a in trained]
  except (ValueError, FileNotFoundError, KeyError) as e:
    return outputs.error(e)
  code, result = report.evaluate_and_report(
    spec, agents, args, w, provenance, f"; policy {paths[0]}"
  )
  if code == 2 or code == INTERRUPTED:
    return code
  if args.plot is not None:
    curves = {
      f"sea state {ss}": ep.distance[:8] for ss, ep in result.episodes[trained[0].name].items()
    }
    plots.plot_distance_vs_time(
      curves,
      env.ctrl_dt,
      args.plot / "distance_vs_time.png",
      title=f"policy, {spec.wave_model} waves: gripper-cube distance",
      write=w,
    )
    series = {
      a.name: [r for r in result.rows if r["agent"] == a.name and r["scene"] == "dock"]
      for a in agents
    }
    paper = rollouts.PAPER_SUCCESS if spec.wave_model in rollouts.PAPER_WAVE_MODELS else None
    plots.plot_success_vs_sea_state(
      series,
      args.plot / "success_vs_sea_state.png",
      paper,
      title=f"{spec.wave_model} waves, {spec.episodes} episodes",
      write=w,
    )
  if args.video is not None:
    return report.video("policy", spec, trained[0].policy, args.video, w, params=trained[0].params)
  return w.code
