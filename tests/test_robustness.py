"""The robustness table: the grid's cells (the default once), validation before anything
compiles, the compiles a grid costs, the markdown formatter and the figure, the CLI's flags,
errors and Ctrl-C, and (slow) a tiny end-to-end run and the wave-direction cells' shared rollout."""

import dataclasses
import json
import math
import os
import pathlib
import subprocess
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from dockgrasp_mjx import config
from dockgrasp_mjx.cli import eval as eval_cli
from dockgrasp_mjx.envs import registry
from dockgrasp_mjx.envs.grasp import scripted
from dockgrasp_mjx.evaluation import evaluate as ev, plots, robustness, rollouts, tables

ROOT = pathlib.Path(__file__).resolve().parents[1]
BASE = config.EnvConfig()


def _with_sim(base, **sim):
  return dataclasses.replace(base, sim=dataclasses.replace(base.sim, **sim))


def test_default_grid_expands_to_its_cells_with_the_default_once():
  grid = config.GridConfig()
  cells = robustness.grid_cells(BASE, grid)
  assert cells[0] == robustness.Cell("default", None, BASE)
  assert [c.parameter for c in cells].count("default") == 1
  by = {}
  for c in cells[1:]:
    by.setdefault(c.parameter, []).append(c.value)
  # Values equal to the default's (offset 0, the MJCF's 0.10 m edge, 1 kg, friction 1, waves along
  # +x) are the default cell; every current direction has a 0.3 m/s current the default lacks.
  assert by == {
    "support_offset_m": [-0.15, -0.075, 0.075, 0.15],
    "cube_edge_m": [0.06, 0.08, 0.12],
    "cube_mass_kg": [0.3, 0.6, 1.5, 2.0],
    "cube_friction": [0.6, 0.8, 1.2],
    "wave_direction_rad": [math.pi / 4, math.pi / 2, 3 * math.pi / 4, math.pi],
    "current_direction_rad": [0.0, math.pi / 2, math.pi, 3 * math.pi / 2],
  }
  assert len(cells) == 23
  for c in cells[1:]:  # one parameter changed, the others at the default
    p, h, w = c.env.sim.scene_params, c.env.sim.hull, c.env.sim.waves
    changed = {
      "support_offset_m": p.support_offset_m != 0.0,
      "cube_edge_m": p.cube_edge_m is not None,
      "cube_mass_kg": p.cube_mass_kg is not None,
      "cube_friction": p.cube_friction is not None,
      "wave_direction_rad": w.mean_direction_rad != 0.0,
      "current_direction_rad": h.current_speed != 0.0,
    }
    assert [k for k, v in changed.items() if v] == [c.parameter], c
  current = [c for c in cells if c.parameter == "current_direction_rad"]
  assert {c.env.sim.hull.current_speed for c in current} == {0.3}
  assert [c.env.sim.hull.current_direction_rad for c in current] == [
    0.0,
    math.pi / 2,
    math.pi,
    3 * math.pi / 2,
  ]
  assert robustness.defaults(BASE, grid) == {
    "support_offset_m": 0.0,
    "cube_edge_m": pytest.approx(0.10),
    "cube_mass_kg": 1.0,
    "cube_friction": 1.0,
    "wave_direction_rad": 0.0,
    "current_direction_rad": None,  # the default cell has no current
  }


def test_grid_subset_and_a_base_with_the_grids_current():
  grid = config.GridConfig(
    parameters=("cube-mass-kg", "current_direction_rad"),
    cube_mass_kg=(0.5, 1.0),
    current_direction_rad=(0.0, math.pi),
  )
  base = _with_sim(BASE, hull=dataclasses.replace(BASE.sim.hull, current_speed=0.3))
  cells = robustness.grid_cells(base, grid)
  assert [(c.parameter, c.value) for c in cells] == [
    ("default", None),
    ("cube_mass_kg", 0.5),
    ("current_direction_rad", math.pi),  # direction 0 at 0.3 m/s is the default cell
  ]
  assert robustness.defaults(base, grid) == {"cube_mass_kg": 1.0, "current_direction_rad": 0.0}


def test_a_grid_compiles_one_rollout_per_group_on_an_env_spanning_its_cells():
  grid = config.GridConfig()
  cells = robustness.grid_cells(BASE, grid)
  spec = ev.EvalSpec(env=BASE, sea_states=(0, 1, 2), episodes=256)
  scripted_only = [ev.Agent("scripted", scripted.policy())]
  fake = lambda params, env, state: jnp.zeros(5) + params["w"]  # a trained agent's shape
  two = [ev.Agent(f"p{i}", fake, {"w": jnp.zeros(5)}) for i in range(2)]
  assert len(ev.agent_groups(two + scripted_only)) == 2  # the policies side by side
  assert robustness.expected_compiles(cells, spec, scripted_only) == 1
  assert robustness.expected_compiles(cells, spec, two + scripted_only) == 2
  env = robustness.grid_env(spec, cells)
  # Ranges on every scene parameter spanning the grid's values (and the MJCF's), never drawn
  # from; a current drawn per episode; the waves at direction 0 (the cells' waves passed in).
  r = env.sim.randomize
  assert r.support_offset_range_m == (-0.15, 0.15) and r.cube_edge_range_m == (0.06, 0.12)
  assert r.cube_mass_range_kg == (0.3, 2.0) and r.cube_friction_range == (0.6, 1.2)
  assert env.sim.hull.current_varies and env.sim.waves.mean_direction_rad == 0.0
  # A grid of wave directions alone changes neither the scene nor the current.
  only_waves = robustness.grid_cells(BASE, config.GridConfig(parameters=("wave_direction_rad",)))
  env = robustness.grid_env(spec, only_waves)
  assert not env.sim.randomize.scene_ranges and not env.sim.hull.current_varies
  waves = lambda d: rollouts.sea_state_env(
    _with_sim(BASE, waves=dataclasses.replace(BASE.sim.waves, mean_direction_rad=d)),
    1,
    "mbzirc",
    30.0,
  )
  assert rollouts.rollout_config(waves(1.0)) == rollouts.rollout_config(waves(0.0)) == waves(0.0)


def test_rollout_overrides_need_an_env_that_can_take_them():
  from dockgrasp_mjx.envs.grasp.env import DockGraspEnv

  env = DockGraspEnv(BASE)
  with pytest.raises(ValueError, match="scene ranges on every scene parameter"):
    rollouts.check_overrides(env, {"scene": None})
  with pytest.raises(ValueError, match="current varies"):
    rollouts.check_overrides(env, {"current": None})
  with pytest.raises(ValueError, match="unknown rollout overrides"):
    rollouts.check_overrides(env, {"waves": None})
  rollouts.check_overrides(DockGraspEnv(rollouts.scene_override_config(BASE)), {"scene": None})


@pytest.mark.parametrize(
  "grid, match",
  [
    (dict(parameters=("cube_massy",)), "unknown parameter 'cube_massy'; valid: support_offset_m"),
    (dict(parameters=()), "--grid.parameters is empty"),
    (dict(parameters=("cube_mass_kg", "cube-mass-kg")), "has repeats"),
    (dict(cube_mass_kg=()), "--grid.cube-mass-kg is empty; give one or more values"),
    (dict(cube_mass_kg=(1.0, -2.0)), "--grid.cube-mass-kg values must be > 0"),
    (dict(cube_friction=(0.5, 0.5)), "--grid.cube-friction has repeats"),
    (dict(support_offset_m=(0.0, math.inf)), "must be finite"),
    (dict(current_speed_m_s=0.0), "--grid.current-speed-m-s must be > 0"),
  ],
)
def test_bad_grids_are_one_line_errors_naming_the_fix(grid, match):
  with pytest.raises(ValueError, match=match) as e:
    robustness.grid_cells(BASE, config.GridConfig(**grid))
  assert "\n" not in str(e.value)


def test_scene_parameter_checks_of_every_cell_name_the_grid_flag():
  """An edge too wide for the open gripper or a dock out of reach is refused by the scene
  parameters' own validation, for the cell's flag, before anything compiles."""
  spec = ev.EvalSpec(env=BASE, sea_states=(0,), episodes=2, seconds=1.0)
  for grid, match in (
    (dict(parameters=("cube_edge_m",), cube_edge_m=(0.06, 0.3)), "use an edge <= 0.264 m"),
    (dict(parameters=("support_offset_m",), support_offset_m=(-0.4,)), "use an offset >= -0.29"),
  ):
    g = config.GridConfig(**grid)
    with pytest.raises(ValueError, match=match) as e:
      robustness.check_cells(spec, robustness.grid_cells(BASE, g))
    flag = "--grid." + g.parameters[0].replace("_", "-")
    assert str(e.value).startswith(f"{flag} value "), str(e.value)
  random_waves = _with_sim(BASE, waves=dataclasses.replace(BASE.sim.waves, random_direction=True))
  with pytest.raises(ValueError, match="leave out --waves.random-direction"):
    robustness.grid_cells(random_waves, config.GridConfig())


def _row(parameter, value, agent, ss, rate, lo, hi, n=256, current=0.0):
  return {
    "parameter": parameter,
    "value": value,
    "agent": agent,
    "sea_state": ss,
    "wave_model": "mbzirc",
    "success_rate": rate,
    "success_ci95": [lo, hi],
    "episodes": n,
    "successes": round(rate * n),
    "current_m_s": current,
  }


ROWS = [
  _row("default", None, "policy", 0, 0.953, 0.921, 0.9725),
  _row("default", None, "policy", 2, 0.80, 0.747, 0.844),
  _row("default", None, "scripted", 0, 1.0, 0.985, 1.0),
  _row("default", None, "scripted", 2, 0.99, 0.966, 0.997),
  _row("cube_mass_kg", 2.0, "policy", 0, 0.5, 0.439, 0.561),
  _row("cube_mass_kg", 2.0, "policy", 2, 0.25, 0.2, 0.305),
  _row("cube_mass_kg", 2.0, "scripted", 0, 0.9, 0.857, 0.931),
  _row("cube_mass_kg", 2.0, "scripted", 2, 0.875, 0.829, 0.91),
  _row("cube_mass_kg", 0.3, "policy", 0, 0.96, 0.929, 0.978),
  _row("cube_mass_kg", 0.3, "scripted", 0, 1.0, 0.985, 1.0),
  _row("current_direction_rad", math.pi / 2, "policy", 0, 0.7, 0.641, 0.753, current=0.3),
]
DEFAULTS = {"cube_mass_kg": 1.0, "current_direction_rad": None}


def test_robustness_table_of_hand_made_rows():
  assert tables.robustness_table(ROWS, DEFAULTS, "cube_mass_kg") == (
    "| cube mass (kg) | policy, mbzirc 0 | policy, mbzirc 2 | scripted, mbzirc 0 "
    "| scripted, mbzirc 2 |\n"
    "|---|---|---|---|---|\n"
    "| 0.3 | 0.96 [0.93, 0.98] | - | 1.00 [0.98, 1.00] | - |\n"
    "| 1 (default) | 0.95 [0.92, 0.97] | 0.80 [0.75, 0.84] | 1.00 [0.98, 1.00] "
    "| 0.99 [0.97, 1.00] |\n"
    "| 2 | 0.50 [0.44, 0.56] | 0.25 [0.20, 0.30] | 0.90 [0.86, 0.93] | 0.88 [0.83, 0.91] |\n"
  )
  # The current's axis does not hold the default cell (no current): it stands first, named.
  current = tables.robustness_table(ROWS, DEFAULTS, "current_direction_rad")
  lines = current.splitlines()
  assert lines[0].startswith("| current direction (rad), current 0.3 m/s | policy, mbzirc 0 |")
  assert lines[2].startswith("| default (no current) | 0.95 [0.92, 0.97] |")
  assert lines[3].startswith("| 1.571 (90°) | 0.70 [0.64, 0.75] | - |")
  every = tables.robustness_tables(ROWS, DEFAULTS)
  assert every.index("**cube mass (kg)**") < every.index("**current direction (rad)")
  assert "256 episodes per cell, agent and sea state" in every


def test_robustness_plot_writes_a_png(tmp_path):
  out = plots.plot_robustness(ROWS, DEFAULTS, tmp_path / "fig" / "robustness.png")
  assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
  with pytest.raises(ValueError, match="only the default cell"):
    plots.plot_robustness(ROWS[:4], DEFAULTS, tmp_path / "x.png")


def test_cli_flags_reach_the_grid_and_the_task():
  argv = ["robustness", "--no-policy", "--grid.parameters", "support_offset_m", "cube_edge_m"]
  argv += ["--grid.support-offset-m", "-0.1", "0.05", "--grid.cube-edge-m", "0.07"]
  argv += ["--sea-states", "1", "--episodes", "8", "--hull.current-speed", "0.2"]
  args = eval_cli.parse(eval_cli.commands(eval_cli.policy.Policy()), argv)
  assert isinstance(args, eval_cli.robustness.Robustness) and not args.policy and args.baseline
  assert args.grid.selected == ("support_offset_m", "cube_edge_m")
  assert args.grid.support_offset_m == (-0.1, 0.05) and args.grid.cube_edge_m == (0.07,)
  assert args.grid.cube_mass_kg == config.GridConfig().cube_mass_kg  # untouched
  assert (args.evaluation.sea_states, args.evaluation.episodes) == ((1,), 8)
  env = args.overrides.apply(config.EnvConfig())
  assert env.sim.hull.current_speed == 0.2
  assert eval_cli.outputs.partial_path(pathlib.Path("out/r.json")) == pathlib.Path(
    "out/r.partial.json"
  )


def _run(*args):
  env = dict(os.environ, JAX_PLATFORMS="cpu")
  return subprocess.run(
    [sys.executable, "eval.py", *args], cwd=ROOT, capture_output=True, text=True, env=env,
    timeout=600,
  )  # fmt: skip


def test_cli_bad_grid_value_is_one_line_before_anything_compiles():
  """An edge too wide for the open gripper, through the command line: one `error:` line that
  names the flag and the fix, exit 2, before the cells are counted (nothing traced)."""
  p = _run("robustness", "--no-policy", "--grid.cube-edge-m", "0.06", "0.3")
  lines = [ln for ln in p.stderr.splitlines() if ln.startswith("error:")]
  assert p.returncode == 2 and len(lines) == 1, p.stderr[-2000:]
  assert lines[0].startswith("error: --grid.cube-edge-m value 0.3: scene_params.cube_edge_m")
  assert lines[0].endswith("use an edge <= 0.264 m") and "cells" not in p.stdout


@pytest.mark.parametrize(
  "args, match",
  [
    (("--grid.parameters", "tide"), "unknown parameter 'tide'"),
    (("--no-baseline",), "nothing to evaluate"),
    (("--json", "r.txt"), "--json must end in .json"),
    (("--grid.support-offset-m", "0.1", "-0.4"), "--grid.support-offset-m value -0.4: "),
  ],
)
def test_cli_bad_input_is_one_line(args, match, capsys):
  cmd = eval_cli.parse(
    eval_cli.commands(eval_cli.policy.Policy()), ["robustness", "--no-policy", *args]
  )
  assert eval_cli.robustness.run(cmd) == 2
  out, err = capsys.readouterr()
  assert len(err.strip().splitlines()) == 1 and match in err and "cells" not in out


def test_ctrl_c_keeps_the_cells_done_in_a_partial_file(tmp_path, monkeypatch, capsys):
  """Ctrl-C after one cell: its table is printed and its rows written to NAME.partial.json with
  "complete": false; --json, --md and --plot themselves are not written."""
  done = [r for r in ROWS if r["parameter"] == "default" and r["agent"] == "scripted"]

  def fake_run(spec, grid, agents, *, cache=None, on_cell=None, cells=None, progress=None):
    on_cell(cells[0], done, {"parameter": "default", "value": None, "wall_s": 1.0})
    raise KeyboardInterrupt

  monkeypatch.setattr(robustness, "run", fake_run)
  out = tmp_path / "r.json"
  argv = ["robustness", "--no-policy", "--grid.parameters", "cube_mass_kg"]
  argv += ["--json", str(out), "--md", str(tmp_path / "r.md"), "--plot", str(tmp_path / "plot")]
  args = eval_cli.parse(eval_cli.commands(eval_cli.policy.Policy()), argv)
  assert eval_cli.robustness.run(args) == 130
  std = capsys.readouterr()
  assert "5 cells (the default once + 4)" in std.out and "| default |" in std.out
  assert "interrupted: 1 of 5 cells done" in std.err and "r.partial.json" in std.err
  assert not out.exists() and not (tmp_path / "r.md").exists() and not (tmp_path / "plot").exists()
  data = json.loads((tmp_path / "r.partial.json").read_text())
  assert data["complete"] is False and (data["cells_done"], data["cells_total"]) == (1, 5)
  assert data["rows"] == done


@pytest.mark.slow
def test_tiny_robustness_run_end_to_end(tmp_path):
  """The scripted baseline, 2 episodes of 1 s at sea state 0, the cube mass at 0.5 and 1 kg (the
  default): 2 cells in one compiled rollout; JSON rows, markdown and figure written."""
  out = tmp_path / "r.json"
  p = _run(
    "robustness", "--no-policy", "--grid.parameters", "cube_mass_kg", "--grid.cube-mass-kg",
    "0.5", "1.0", "--sea-states", "0", "--episodes", "2", "--seconds", "1", "--batch", "2",
    "--json", str(out), "--md", str(tmp_path / "r.md"), "--plot", str(tmp_path / "plot"),
  )  # fmt: skip
  assert p.returncode == 0, p.stderr[-3000:]
  assert "2 cells (the default once + 1) x 1 sea states x 2 episodes" in p.stdout
  data = json.loads(out.read_text())
  assert data["complete"] is True and data["defaults"] == {"cube_mass_kg": 1.0}
  assert [(r["parameter"], r["value"], r["agent"], r["episodes"]) for r in data["rows"]] == [
    ("default", None, "scripted", 2),
    ("cube_mass_kg", 0.5, "scripted", 2),
  ]
  assert data["rows"][1]["scene_cube_mass_kg"] == 0.5
  assert [c["parameter"] for c in data["cells"]] == ["default", "cube_mass_kg"]
  assert "1 rollouts compiled for 2 cells" in p.stdout
  assert "| 0.5 |" in (tmp_path / "r.md").read_text()
  assert (tmp_path / "plot" / "robustness.png").stat().st_size > 0


@pytest.mark.slow
def test_wave_direction_rides_on_the_default_rollout():
  """rollout_config's rollout (direction 0 compiled, the turned waves passed in) gives the
  episodes that a rollout compiled with the direction in its config gives."""
  from dockgrasp_mjx.envs.grasp.env import DockGraspEnv

  base = _with_sim(BASE, waves=dataclasses.replace(BASE.sim.waves, mean_direction_rad=1.2))
  cfg = rollouts.sea_state_env(base, 2, "mbzirc", 1.0)
  reset_keys = registry.of(cfg).reset_keys
  keys, waves = rollouts.draw_episodes((cfg.sim.waves,), jax.random.PRNGKey(3)[None], 2, reset_keys)
  run = lambda c: rollouts.run_keys(
    DockGraspEnv(c), scripted.policy(), keys, {"wave": waves}, cfg.horizon, 2, None, None
  )
  a, b = run(cfg), run(rollouts.rollout_config(cfg))
  np.testing.assert_array_equal(a.distance, b.distance)
  np.testing.assert_array_equal(a.final_lift_m, b.final_lift_m)


@pytest.mark.slow
def test_grid_cells_run_the_episodes_of_their_own_configs():
  """All cells in one rollout (scene, current and waves passed in per episode) give each cell the
  episodes an evaluation of its own config runs: the same successes and grasp times, lifts and
  distances to float32 rounding of the model built inside the program."""
  grid = config.GridConfig(
    parameters=("cube_edge_m", "current_direction_rad"),
    cube_edge_m=(0.12,),
    current_direction_rad=(1.0,),
  )
  spec = ev.EvalSpec(env=BASE, sea_states=(1,), episodes=2, seconds=5.0, batch=6)
  agents = [ev.Agent("scripted", scripted.policy())]
  res = robustness.run(spec, grid, agents)
  cells = robustness.grid_cells(BASE, grid)
  assert [r["parameter"] for r in res.rows] == ["default", "cube_edge_m", "current_direction_rad"]
  for c, row in zip(cells[1:], res.rows[1:]):  # the scene cell and the current cell
    own = ev.evaluate(dataclasses.replace(spec, env=c.env), agents).rows[0]
    assert row["successes"] == own["successes"] and row["episodes"] == own["episodes"] == 2
    assert row["grasped_fraction"] == own["grasped_fraction"] > 0  # a grasp within 5 s
    for f in ("scene_cube_edge_m", "current_m_s", "current_direction_rad"):
      assert row.get(f) == own.get(f)
    np.testing.assert_allclose(row["final_lift_median_m"], own["final_lift_median_m"], atol=1e-4)
    assert row["time_to_grasp_median_s"] == pytest.approx(
      own["time_to_grasp_median_s"], nan_ok=True
    )


def test_docs_tables_hook_renders_a_complete_robustness_file_only(tmp_path):
  import importlib.util

  spec = importlib.util.spec_from_file_location("generate_tables", ROOT / "docs/generate_tables.py")
  gen = importlib.util.module_from_spec(spec)
  spec.loader.exec_module(gen)
  path = tmp_path / "robustness.json"
  path.write_text(json.dumps({"rows": ROWS, "defaults": DEFAULTS, "complete": True}))
  one = gen.robustness({"file": str(path), "parameter": "cube_mass_kg"})
  assert one == tables.robustness_table(ROWS, DEFAULTS, "cube_mass_kg").rstrip("\n")
  assert gen.robustness({"file": str(path)}).startswith("**cube mass (kg)**")
  path.write_text(json.dumps({"rows": ROWS, "defaults": DEFAULTS, "complete": False}))
  with pytest.raises(RuntimeError, match="not a complete"):
    gen.robustness({"file": str(path)})
