"""The robustness table: success over a grid of scene parameters, one parameter at a time with the
others at the default, at each sea state, for several agents on the same episodes.

  grid = config.GridConfig(parameters=("cube_mass_kg",), cube_mass_kg=(0.5, 1.0, 2.0))
  cells = grid_cells(base, grid)          # the default cell once, then one cell per other value
  result = run(spec, grid, agents)        # spec: sea states, episodes, seed (its env the default)
  print(tables.robustness_tables(result.rows, result.defaults))

A cell is one EnvConfig: the base (a policy's training config with any overrides) with one
parameter changed: the support offset, cube edge, mass or friction (SceneParamsConfig), the mean
wave direction (WaveConfig), or the direction of a current of GridConfig.current_speed_m_s
(HullConfig). A grid value equal to the default's (for edge, mass and friction: the MJCF's where
the base leaves them at None) is the default cell, run once and shared by every parameter's table.
Every cell runs `evaluate.evaluate` on the same episodes (the seed's cube poses and waves), so
the cells differ only in the parameter; each cell's rows are evaluate's, with "parameter" and
"value" (the default cell's: "default" and None).

Cost: every cell's episodes run through one compiled rollout per side-by-side group of agents
(evaluate.agent_groups), all cells in the same batches: the rollout's env (`grid_env`) has scene
ranges on every scene parameter and, where the grid varies the current, a current drawn per
episode, and each episode's scene parameters, waves and current are passed in
(rollouts.make_rollout's `over`) in place of what its reset draws. Per cell and sea state the
episodes are those an evaluation of that cell's config would run (same cube poses, waves and
current); the model comes from the passed scene parameters inside the program instead of being
compiled in, which can change the last float bits and so, through contacts, a few episodes.

The grid's values are config.GridConfig (`--grid.*`); this module imports only the config at
import time.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Sequence
from typing import Any

from dockgrasp_mjx import config

SCENE_FIELDS = config.SCENE_PARAMETERS
DEFAULT = "default"  # the "parameter" of the default cell's rows
_SAME = 1e-9  # a grid value this close to the default's is the default


@dataclasses.dataclass(frozen=True)
class Cell:
  """One condition of the grid.

  Attributes:
    parameter: the parameter this cell changes (DEFAULT for the default cell).
    value: its value as the grid gives it (None for the default cell).
    env: the base config with that parameter changed.
  """

  parameter: str
  value: float | None
  env: config.EnvConfig

  @property
  def label(self) -> str:
    if self.parameter == DEFAULT:
      return "default"
    return f"{self.parameter} {self.value:g}"


def mjcf_values(scene: str = "dock") -> dict[str, float]:
  """The MJCF's cube edge (m), mass (kg) and cube-gripper friction, which the scene parameters'
  None stands for."""
  from dockgrasp_mjx.physics import scene as scene_lib, scene_params

  return scene_params.cube_values(scene_lib.load_scene(scene))


def _with(
  base: config.EnvConfig, parameter: str, value: float, grid: config.GridConfig, mjcf: dict
):
  """`base` with `parameter` at `value` (edge, mass, friction at the MJCF's value: None)."""
  sim = base.sim
  if parameter in SCENE_FIELDS:
    v = None if parameter in mjcf and abs(value - mjcf[parameter]) < _SAME else value
    sim = dataclasses.replace(
      sim, scene_params=dataclasses.replace(sim.scene_params, **{parameter: v})
    )
  elif parameter == "wave_direction_rad":
    sim = dataclasses.replace(sim, waves=dataclasses.replace(sim.waves, mean_direction_rad=value))
  elif parameter == "current_direction_rad":
    hull = dataclasses.replace(
      sim.hull, current_speed=grid.current_speed_m_s, current_direction_rad=value
    )
    sim = dataclasses.replace(sim, hull=hull)
  else:
    raise ValueError(f"unknown parameter {parameter!r}; valid: {', '.join(config.GRID_PARAMETERS)}")
  return dataclasses.replace(base, sim=sim)


def _check_axis(base: config.EnvConfig, parameter: str) -> None:
  """The base must have a fixed wave / current direction for those axes to mean anything."""
  if parameter == "wave_direction_rad" and base.sim.waves.random_direction:
    raise ValueError(
      "the wave-direction cells need a fixed wave direction: leave out --waves.random-direction "
      "(or drop wave_direction_rad from --grid.parameters)"
    )
  if parameter == "current_direction_rad" and base.sim.hull.current_random_direction:
    raise ValueError(
      "the current-direction cells need a fixed current direction: leave out "
      "--hull.current-random-direction (or drop current_direction_rad from --grid.parameters)"
    )


def defaults(base: config.EnvConfig, grid: config.GridConfig) -> dict[str, float | None]:
  """Each selected parameter's value in the default cell (None where the default cell is not on
  that parameter's axis: a current direction where the base has no current of the grid's speed)."""
  from dockgrasp_mjx.physics import scene_params

  scene = scene_params.run_values(dataclasses.replace(base.sim, scene="dock"))
  h = base.sim.hull
  out: dict[str, float | None] = {}
  for name in grid.selected:
    if name in SCENE_FIELDS:
      out[name] = scene[name]
    elif name == "wave_direction_rad":
      out[name] = float(base.sim.waves.mean_direction_rad)
    else:
      same = abs(h.current_speed - grid.current_speed_m_s) < _SAME and not h.current_varies
      out[name] = float(h.current_direction_rad) if same else None
  return out


def grid_cells(base: config.EnvConfig, grid: config.GridConfig) -> list[Cell]:
  """The default cell (the base), then per selected parameter each value whose config is not the
  default's, in the grid's order. Validates the grid (not the cells' scene: `check_cells`)."""
  grid.validate()
  mjcf = mjcf_values()
  cells = [Cell(DEFAULT, None, base)]
  for name in grid.selected:
    _check_axis(base, name)
    for v in grid.values(name):
      env = _with(base, name, v, grid, mjcf)
      if env != base:
        cells.append(Cell(name, v, env))
  return cells


def check_cells(spec, cells: Sequence[Cell]) -> None:
  """Each cell's evaluation spec validated, once (the default cell's is `spec` on the base env:
  config fields, sea states, and the scene parameters against the gripper and the arm's reach;
  nothing compiles); the error names the grid flag of a cell other than the default."""
  for c in cells:
    try:
      dataclasses.replace(spec, env=c.env).validate()
    except ValueError as e:
      if c.parameter == DEFAULT:
        raise
      flag = f"--grid.{c.parameter.replace('_', '-')}"
      raise ValueError(f"{flag} value {c.value:g}: {e}") from None


def expected_compiles(cells: Sequence[Cell], spec, agents) -> int:
  """Rollouts the grid compiles: one per side-by-side group of agents (all cells share it)."""
  from dockgrasp_mjx.evaluation import evaluate as ev

  return len(ev.agent_groups(agents))


def grid_env(spec, cells: Sequence[Cell]) -> config.EnvConfig:
  """The config of the rollout that runs every cell: the default cell at the first sea state with
  the wave direction at 0 (rollouts.rollout_config), where a cell changes a scene parameter with
  scene ranges spanning the cells' values (rollouts.scene_override_config), and where a cell has
  another current with a current that varies (each episode's CurrentParams passed in)."""
  from dockgrasp_mjx.evaluation import rollouts
  from dockgrasp_mjx.physics import scene_params

  base = cells[0].env
  cfg = rollouts.rollout_config(
    rollouts.sea_state_env(base, spec.sea_states[0], spec.wave_model, spec.seconds)
  )
  if _varies_scene(cells):
    per_cell = [scene_params.run_values(c.env.sim) for c in cells]
    values = {name: tuple(v[name] for v in per_cell) for name in SCENE_FIELDS}
    cfg = rollouts.scene_override_config(cfg, values)
  if _varies_current(cells) and not cfg.sim.hull.current_varies:
    hull = dataclasses.replace(cfg.sim.hull, current_random_direction=True)
    cfg = dataclasses.replace(cfg, sim=dataclasses.replace(cfg.sim, hull=hull))
  return cfg


def _varies_scene(cells: Sequence[Cell]) -> bool:
  return any(c.env.sim.scene_params != cells[0].env.sim.scene_params for c in cells)


def _varies_current(cells: Sequence[Cell]) -> bool:
  return any(c.env.sim.hull != cells[0].env.sim.hull for c in cells)


def _cell_episodes(spec, cell: Cell, scene: bool, current: bool):
  """(keys, over) of one cell's episodes, sea state by sea state: the keys and waves that an
  evaluation of the cell's config draws (rollouts.run_sea_states), with its scene parameters and
  current as the episodes' own where the grid varies them."""
  import jax
  import jax.numpy as jnp

  from dockgrasp_mjx.envs import registry
  from dockgrasp_mjx.evaluation import rollouts
  from dockgrasp_mjx.physics import randomization, scene_params, sim as sim_lib

  reset_keys = registry.of(cell.env).reset_keys

  cfgs = [
    rollouts.sea_state_env(cell.env, ss, spec.wave_model, spec.seconds) for ss in spec.sea_states
  ]
  _, ss_keys = rollouts.episode_keys(spec)
  keys, wave = rollouts.draw_episodes(
    tuple(c.sim.waves for c in cfgs),
    jnp.stack([ss_keys[ss] for ss in spec.sea_states]),
    spec.episodes,
    reset_keys,
  )
  over = {"wave": wave}
  n = keys.shape[0]
  if scene:
    values = scene_params.run_values(cell.env.sim)
    over["scene"] = randomization.SceneDraw(
      **{name: jnp.full((n,), values[name], jnp.float32) for name in SCENE_FIELDS}
    )
  if current:  # the cells' configs have randomisation off (sea_state_env): the cell's current
    sim = cfgs[0].sim
    over["current"] = jax.vmap(lambda k: sim_lib.sample_current(sim, reset_keys(k)[1]))(keys)
  return keys, over


@dataclasses.dataclass(frozen=True)
class Result:
  """What `run` returns.

  Attributes:
    rows: evaluate's rows of every cell with "parameter" and "value", cell by cell.
    defaults: `defaults(base, grid)`.
    cells: per cell: parameter, value, wall_s (compile included) and compiled (rollouts it
      compiled).
    wall_s: wall-clock time of the whole grid, s.
  """

  rows: list[dict]
  defaults: dict[str, float | None]
  cells: list[dict]
  wall_s: float


def run(
  spec,
  grid: config.GridConfig,
  agents,
  *,
  cache=None,
  on_cell: Callable[[Cell, list[dict], dict], Any] | None = None,
  cells: Sequence[Cell] | None = None,
  progress: Callable[[int], Any] | None = None,
) -> Result:
  """Evaluates the agents in every cell of the grid on the same episodes.

  Args:
    spec: evaluate.EvalSpec: sea states, wave model, episodes, seconds, seed, batch; its env is
      the default cell (spec.static is not used: the dock only).
    grid: the values per parameter.
    agents: evaluate.Agent list (policies of one network shape run side by side).
    cache: rollouts.RolloutCache shared by the groups (None: a new one for this call).
    on_cell: called with (cell, its rows, its entry of Result.cells) as soon as every agent has
      run that cell (cells in order).
    cells: grid_cells(spec.env, grid) if None (already checked: check_cells).
    progress: called with the number of episodes just done (over all agents).

  Returns:
    Result.
  """
  import jax
  import numpy as np

  from dockgrasp_mjx.envs import registry
  from dockgrasp_mjx.evaluation import evaluate as ev, rollouts

  spec = dataclasses.replace(spec, static=False)
  if cells is None:
    cells = grid_cells(spec.env, grid)
    check_cells(spec, cells)
  cache = cache if cache is not None else rollouts.RolloutCache()
  t0 = time.time()
  scene, current = _varies_scene(cells), _varies_current(cells)
  env = registry.make(grid_env(spec, cells))
  parts = [_cell_episodes(spec, c, scene, current) for c in cells]
  keys = np.concatenate([np.asarray(k) for k, _ in parts])
  over = jax.tree.map(lambda *a: np.concatenate([np.asarray(x) for x in a]), *[o for _, o in parts])
  per_cell = len(spec.sea_states) * spec.episodes
  ends = tuple(per_cell * (i + 1) for i in range(len(cells)))
  groups = ev.agent_groups(agents)
  cell_rows: list[dict[str, list[dict]]] = [{} for _ in cells]  # per cell: agent -> rows
  info: list[dict] = []

  def rows_of(i: int, group, episodes) -> None:
    c = cells[i]
    fields = ev.condition_fields(c.env, spec.wave_model)
    for a, ep in zip(group, episodes):
      cell_rows[i][a.name] = [
        {
          "parameter": c.parameter,
          "value": c.value,
          "agent": a.name,
          **a.info,
          **fields,
          "scene": "dock",
          "sea_state": ss,
          "wave_model": spec.wave_model,
          "seconds": spec.seconds,
          **rollouts.summarize(
            rollouts.slice_episodes(ep, slice(j * spec.episodes, (j + 1) * spec.episodes))
          ),
        }
        for j, ss in enumerate(spec.sea_states)
      ]
    if len(cell_rows[i]) == len(agents):  # the last group: the cell is complete
      entry = {"parameter": c.parameter, "value": c.value, "wall_s": time.time() - t0}
      info.append(entry)
      if on_cell is not None:
        on_cell(c, [r for a in agents for r in cell_rows[i][a.name]], entry)

  for group in groups:
    many = len(group) > 1
    params = (
      jax.tree.map(lambda *a: np.stack(a), *[a.params for a in group]) if many else group[0].params
    )
    n_pol = len(group) if many else 0

    def done(p, episodes, group=group, many=many):
      i = ends.index(p)
      sl = slice(i * per_cell, p)
      eps = (
        [rollouts.slice_episodes(e, sl) for e in episodes]
        if many
        else [rollouts.slice_episodes(episodes, sl)]
      )
      rows_of(i, group, eps)

    rollouts.run_keys(
      env,
      group[0].policy,
      keys,
      over,
      env.cfg.horizon,
      spec.batch,
      progress,
      params,
      n_pol,
      cache,
      prefixes=ends,
      on_prefix=done,
    )
  rows = [r for i in range(len(cells)) for a in agents for r in cell_rows[i][a.name]]
  return Result(rows=rows, defaults=defaults(spec.env, grid), cells=info, wall_s=time.time() - t0)
