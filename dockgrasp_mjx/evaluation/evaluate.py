"""The evaluation entry point: agents (policies with their params) on the same episodes of a set of
conditions (the static training scene, the dock at each sea state of one wave model).

  spec = EvalSpec(env=base, episodes=1000)  # config.EvalConfig's conditions on `base`
  spec.validate()
  agents = [Agent("policy", actor_policy(nets), params), Agent("scripted", scripted.policy())]
  result = evaluate(spec, agents)
  print(tables.console_table(result.rows))

Every agent runs the same episodes (cube poses and waves from `spec.seed`). Trained agents of one
network shape (the same policy function, params of the same shapes) run side by side in one batch
(`rollouts.condition_rows_many`); the scripted controller (params None) runs alone. Compiled
rollouts live in the `rollouts.RolloutCache` passed in (none: compiled for this call). The spec is
validated once, where it is made (EvalSpec.validate), not here.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import jax

from dockgrasp_mjx import config
from dockgrasp_mjx.envs import registry
from dockgrasp_mjx.evaluation import rollouts
from dockgrasp_mjx.evaluation.policies import Policy


@dataclasses.dataclass(frozen=True)
class EvalSpec(config.EvalConfig):
  """What an evaluation runs: the conditions of config.EvalConfig (sea states, wave model,
  episodes, seconds, seed, static, batch; their defaults) on an environment config.

  Attributes:
    env: base env config (a policy's training config with any overrides); each condition
      replaces its scene, wave model, sea state and horizon and turns randomisation off
      (rollouts.sea_state_env). The static scene keeps env.horizon.
  """

  env: config.EnvConfig = config.EnvConfig()

  @classmethod
  def of(cls, env: config.EnvConfig, conditions: config.EvalConfig, **changes) -> EvalSpec:
    """The spec of `conditions` (a config.EvalConfig or a subclass's instance: its fields) on
    `env`, with `changes` to its fields."""
    fields = {f.name: getattr(conditions, f.name) for f in dataclasses.fields(config.EvalConfig)}
    return cls(env=env, **{**fields, **changes})

  def validate(self) -> None:
    """Everything an evaluation of this spec needs, checked before anything compiles (called
    once, where the spec is made: the CLI, robustness.check_cells): the env config, the
    conditions, each sea state's waves, the episode length against ctrl_dt, and the scene
    parameters against the arm and gripper of each scene run (model-dependent)."""
    self.env.validate()
    super().validate()
    for ss in self.sea_states:  # the env's wave settings (n_spectral) with the evaluated model
      dataclasses.replace(self.env.sim.waves, model=self.wave_model, sea_state=ss).validate()
    rollouts.check_seconds(self.seconds, self.env.ctrl_dt)
    env_spec = registry.of(self.env)  # also: the environment is a registered one
    kinds = ("static", "dock") if self.static else ("dock",)
    for kind in kinds:  # each condition's scene, randomisation off (rollouts.sea_state_env)
      sim = dataclasses.replace(
        self.env.sim, scene=env_spec.scenes[kind], randomize=config.RandomizationConfig()
      )
      env_spec.validate(dataclasses.replace(self.env, sim=sim))


@dataclasses.dataclass(frozen=True)
class Agent:
  """One column of an evaluation.

  Attributes:
    name: the rows' "agent".
    policy: `policy(params, env, state) -> action` (policies.py; scripted.policy()).
    params: the policy's params (None for the scripted controller).
    info: further items of this agent's rows (e.g. a sweep member's hyperparameters).
  """

  name: str
  policy: Policy
  params: Any = None
  info: Mapping[str, Any] = dataclasses.field(default_factory=dict)


@dataclasses.dataclass(frozen=True)
class Result:
  """What `evaluate` returns.

  Attributes:
    rows: one summary row per agent and condition, agent by agent in the order given, each
      agent's static row first (rollouts.summarize's fields with the condition's).
    episodes: agent name -> sea state -> the dock Episodes (for plots).
    wall_s: wall-clock time of the whole evaluation, compile included, s.
  """

  rows: list[dict]
  episodes: dict[str, dict[int, rollouts.Episodes]]
  wall_s: float


def condition_fields(env: config.EnvConfig, wave_model: str | None = None) -> dict:
  """The rows' fields that tell conditions apart beyond scene, waves and length: the current,
  buoyancy points (of `wave_model`, the one evaluated; default env's), joint speed scale, and
  where set solver overrides, scene parameters (`scene_<field>`), a fixed wave direction and a
  current's fixed direction other than 0 (tables.condition_key)."""
  h, w = env.sim.hull, env.sim.waves
  out = {
    "current_m_s": h.current_speed,
    "current_drift_rad": h.current_direction_drift_rad,
    "current_random_direction": h.current_random_direction,
    "buoyancy_samples": h.samples(wave_model or w.model),
    "speed_scale": env.speed_scale,
  }
  if env.name != registry.DEFAULT:  # rows of the default environment stay as they were
    out["env"] = env.name
  if h.current_speed and not h.current_random_direction and h.current_direction_rad:
    out["current_direction_rad"] = h.current_direction_rad
  if not w.random_direction and w.mean_direction_rad:
    out["wave_direction_rad"] = w.mean_direction_rad
  for f in dataclasses.fields(env.sim.solver):
    value = getattr(env.sim.solver, f.name)
    if value is not None:
      out[f"solver_{f.name}"] = value
  p = env.sim.scene_params
  for f in dataclasses.fields(p):
    value = getattr(p, f.name)
    if value is not None and value != f.default:
      out[f"scene_{f.name}"] = value
  return out


def stacked_agents(names: Sequence[str], policy: Policy, params, info=None) -> list[Agent]:
  """One Agent per member of params stacked along a first axis (a sweep's members), in order;
  `info`: per-member row items (default none)."""
  info = list(info) if info is not None else [{} for _ in names]
  if len(info) != len(names):
    raise ValueError(f"{len(names)} names but {len(info)} info items")
  n = jax.tree.leaves(params)[0].shape[0]
  if n != len(names):
    raise ValueError(f"params stack {n} members but {len(names)} names were given")
  return [
    Agent(name, policy, jax.tree.map(lambda a: a[i], params), x)  # noqa: B023 (used at once)
    for i, (name, x) in enumerate(zip(names, info))
  ]


def _group_key(agent: Agent):
  """Agents that can run side by side share this: the policy function and the params' shapes."""
  if agent.params is None:
    return ("alone", agent.name)
  leaves, treedef = jax.tree.flatten(agent.params)
  return (id(agent.policy), treedef, tuple((x.shape, str(x.dtype)) for x in leaves))


def agent_groups(agents: Sequence[Agent]) -> list[list[Agent]]:
  """The agents in side-by-side groups (one compiled rollout each), in the order first met: trained
  agents of one policy function and params' shapes together, the scripted controller alone."""
  groups: dict = {}
  for agent in agents:
    groups.setdefault(_group_key(agent), []).append(agent)
  return list(groups.values())


def evaluate(
  spec: EvalSpec,
  agents: Sequence[Agent],
  progress: Callable[[int], Any] | None = None,
  *,
  cache: rollouts.RolloutCache | None = None,
  on_condition: Callable[[list[dict]], Any] | None = None,
) -> Result:
  """Runs every agent on the spec's conditions.

  Args:
    spec: conditions, episodes and seed (validated: EvalSpec.validate).
    agents: the agents, names distinct.
    progress: called with the number of episodes just done (over all agents); the total is
      spec.episodes x spec.n_conditions x len(agents).
    cache: compiled rollouts to take and keep (None: compiled for this call).
    on_condition: called with each condition's rows (one per agent of a side-by-side group) as
      soon as it is done, before the whole evaluation is (a dock row's wall_s_all_sea_states is
      None until all its sea states are).

  Returns:
    Result: rows, the dock Episodes per agent and sea state, wall time.
  """
  if not agents:
    raise ValueError("evaluate needs at least one agent")
  names = [a.name for a in agents]
  if len(set(names)) != len(names):
    raise ValueError(f"agent names must be distinct, got {names}")
  cache = cache if cache is not None else rollouts.RolloutCache()
  groups = agent_groups(agents)
  fields = condition_fields(spec.env, spec.wave_model)
  run = dict(progress=progress, cache=cache, on_condition=on_condition)
  t0 = time.time()
  results = {}  # agent name -> (rows, Episodes per sea state)
  for group in groups:
    extras = [{"agent": a.name, **a.info, **fields} for a in group]
    if len(group) == 1:
      a = group[0]
      results[a.name] = rollouts.condition_rows(
        spec, a.policy, params=a.params, extra=extras[0], **run
      )
    else:
      many = rollouts.condition_rows_many(
        spec, group[0].policy, [a.params for a in group], extras=extras, **run
      )
      results.update({a.name: r for a, r in zip(group, many)})
  rows = [row for a in agents for row in results[a.name][0]]
  return Result(
    rows=rows, episodes={a.name: results[a.name][1] for a in agents}, wall_s=time.time() - t0
  )
