"""The evaluation entry point: agents (policies with their params) on the same episodes of a set of
conditions (the static training scene, the dock at each sea state of one wave model).

  spec = EvalSpec(env=base, sea_states=(0, 1, 2), episodes=1000)
  agents = [Agent("policy", actor_policy(nets), params), Agent("scripted", scripted.policy())]
  result = evaluate(spec, agents)
  print(tables.console_table(result.rows))

Every agent runs the same episodes (cube poses and waves from `spec.seed`). Trained agents of one
network shape (the same policy function, params of the same shapes) run side by side in one batch
(`rollouts.condition_rows_many`); the scripted controller (params None) runs alone. Compiled
rollouts live in the `rollouts.RolloutCache` passed in (none: compiled for this call).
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
class EvalSpec:
  """What an evaluation runs: conditions, episodes and their seed.

  Attributes:
    env: base task config (a policy's training config with any overrides); each condition
      replaces its scene, wave model, sea state and horizon and turns randomisation off
      (rollouts.sea_state_env).
    sea_states: WMO codes of the dock conditions (empty: the static scene alone).
    wave_model: mbzirc | regular | spectral.
    episodes: episodes per condition (the same ones for every agent).
    seconds: simulated seconds of a dock episode (the static scene keeps env.horizon).
    seed: seed of the episodes: static scene fold_in(key, 100), sea state ss fold_in(key, ss).
    static: also run the static training scene (before the dock conditions).
    batch: environments stepped in parallel (None: rollouts.default_batch).
  """

  env: config.EnvConfig = config.EnvConfig()
  sea_states: tuple[int, ...] = (0, 1, 2)
  wave_model: str = "mbzirc"
  episodes: int = 1000
  seconds: float = 30.0
  seed: int = 0
  static: bool = False
  batch: int | None = None

  def validate(self) -> None:
    self.env.validate()
    if not self.sea_states and not self.static:
      raise ValueError(
        "--sea-states is empty; give at least one WMO code, e.g. 0 1 2 (or --static: the static "
        "scene alone)"
      )
    if len(set(self.sea_states)) != len(self.sea_states):
      raise ValueError(f"--sea-states has repeats {self.sea_states}; list each code once")
    if not (isinstance(self.episodes, int) and self.episodes >= 1):
      raise ValueError(f"--episodes must be >= 1, got {self.episodes}")
    rollouts.check_seconds(self.seconds, self.env.ctrl_dt)
    if self.batch is not None and self.batch < 1:
      raise ValueError(f"--batch must be >= 1 (or left out: the default), got {self.batch}")
    for ss in self.sea_states:  # also checks the wave model
      rollouts.sea_state_env(self.env, ss, self.wave_model, self.seconds)
    # The scene parameters against the arm and gripper of each scene run (model-dependent).
    env_spec = registry.of(self.env)  # also: the environment is a registered one
    kinds = ("static", "dock") if self.static else ("dock",)
    for kind in kinds:
      scene = env_spec.scenes[kind]
      env_spec.check(
        dataclasses.replace(self.env, sim=dataclasses.replace(self.env.sim, scene=scene))
      )

  @property
  def n_conditions(self) -> int:
    return len(self.sea_states) + (1 if self.static else 0)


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
    spec: conditions, episodes and seed.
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
  spec.validate()
  if not agents:
    raise ValueError("evaluate needs at least one agent")
  names = [a.name for a in agents]
  if len(set(names)) != len(names):
    raise ValueError(f"agent names must be distinct, got {names}")
  cache = cache if cache is not None else rollouts.RolloutCache()
  groups = agent_groups(agents)
  fields = condition_fields(spec.env, spec.wave_model)
  key = jax.random.PRNGKey(spec.seed)  # the same for each agent: same cubes and waves
  cond = dict(
    sea_states=spec.sea_states,
    wave_model=spec.wave_model,
    episodes=spec.episodes,
    seconds=spec.seconds,
    key=key,
    static=spec.static,
    batch=spec.batch,
    progress=progress,
    cache=cache,
    on_condition=on_condition,
  )
  t0 = time.time()
  results = {}  # agent name -> (rows, Episodes per sea state)
  for group in groups:
    extras = [{"agent": a.name, **a.info, **fields} for a in group]
    if len(group) == 1:
      a = group[0]
      results[a.name] = rollouts.condition_rows(
        spec.env, a.policy, params=a.params, extra=extras[0], **cond
      )
    else:
      many = rollouts.condition_rows_many(
        spec.env, group[0].policy, [a.params for a in group], extras=extras, **cond
      )
      results.update({a.name: r for a, r in zip(group, many)})
  rows = [row for a in agents for row in results[a.name][0]]
  return Result(
    rows=rows, episodes={a.name: results[a.name][1] for a in agents}, wall_s=time.time() - t0
  )
