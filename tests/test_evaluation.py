"""Evaluation: Wilson intervals, a tiny end-to-end evaluation, evaluate() over agents side by side,
the waves evaluation draws beside reset, the CLI (overrides, one-line errors, Ctrl-C)."""

import dataclasses
import functools
import json
import os
import pathlib
import subprocess
import sys

import jax
import numpy as np
import pytest

from dockgrasp_mjx import config, presets, signals
from dockgrasp_mjx.cli import eval as eval_cli
from dockgrasp_mjx.envs import registry
from dockgrasp_mjx.envs.grasp import scripted
from dockgrasp_mjx.envs.grasp.env import DockGraspEnv
from dockgrasp_mjx.evaluation import evaluate as ev, policies, rollouts, tables

ROOT = pathlib.Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def cache():
  """Compiled rollouts shared by this module's tests (conditions repeat between them)."""
  return rollouts.RolloutCache()


@functools.cache
def _shipped_actor():
  """The shipped policy: (its training EnvConfig, policy function, params); one policy function
  for every test, so that the module's cache serves them all."""
  from dockgrasp_mjx.envs.grasp.env import ACTION_SIZE, observation_size
  from dockgrasp_mjx.run import checkpoints

  path = ROOT / "policies" / "static_sac_cpu"
  base = config.from_dict(config.EnvConfig, checkpoints.policy_meta(path)["env"])
  nets, params, _ = checkpoints.load_policy(path, observation_size(base), ACTION_SIZE)
  return base, policies.actor_policy(nets), params


@pytest.mark.parametrize(
  "k, n, lo, hi",
  [
    (0, 10, 0.0, 0.27753),  # Wilson 95%: roots of (p_hat - p)^2 = z^2 p (1 - p) / n
    (5, 10, 0.23659, 0.76341),
    (10, 10, 0.72247, 1.0),
    (14, 15, 0.70184, 0.98813),  # the paper's 0.933 at sea state 0
    (800, 1000, 0.77408, 0.82362),
  ],
)
def test_wilson_interval_known_values(k, n, lo, hi):
  got = rollouts.wilson_interval(k, n)
  assert got[0] == pytest.approx(lo, abs=2e-5) and got[1] == pytest.approx(hi, abs=2e-5)


def test_wilson_needs_trials():
  with pytest.raises(ValueError, match="n >= 1"):
    rollouts.wilson_interval(0, 0)


def test_first_time_and_summary():
  flags = np.array([[0, 0, 1, 1], [0, 0, 0, 0], [1, 0, 0, 0]], bool)
  t = rollouts.first_time(flags, 0.1)
  np.testing.assert_allclose(t[[0, 2]], [0.3, 0.1])
  assert np.isnan(t[1])
  ep = rollouts.Episodes(
    success=np.array([True, False, True]),
    time_to_grasp_s=t,
    time_to_success_s=t,
    final_lift_m=np.array([0.3, 0.0, 0.25]),
    distance=np.zeros((3, 4)),
    dt=0.1,
  )
  s = rollouts.summarize(ep)
  assert s["successes"] == 2 and s["episodes"] == 3
  assert s["time_to_grasp_median_s"] == pytest.approx(0.2)
  assert s["grasped_fraction"] == pytest.approx(2 / 3)


def test_tiny_end_to_end_scripted_evaluation():
  """3 static episodes of 100 steps with the scripted controller: all succeed."""
  env = DockGraspEnv(config.EnvConfig())
  ep = rollouts.run_episodes(env, scripted.policy(), 3, 100, jax.random.PRNGKey(0), batch=2)
  assert ep.success.shape == (3,) and ep.distance.shape == (3, 100)
  assert ep.success.all(), ep.final_lift_m
  assert np.all(ep.final_lift_m >= 0.2)
  assert np.all(np.isfinite(ep.time_to_grasp_s)) and np.all(ep.time_to_grasp_s < 6.0)
  assert np.all(ep.time_to_success_s >= ep.time_to_grasp_s)
  rows = [
    dict(rollouts.summarize(ep), agent="scripted", scene="static", wave_model="none", sea_state=0)
  ]
  table = tables.comparison_table(rows)
  assert "1.000" in table and "static" in table
  with pytest.raises(ValueError, match="episodes must be >= 1"):
    rollouts.run_episodes(env, scripted.policy(), 0, 100, jax.random.PRNGKey(0))


def test_paper_numbers_stand_beside_the_papers_conditions_only():
  assert rollouts.paper_success("dock", "mbzirc", 1) == 0.87
  assert rollouts.paper_success("dock", "regular", 2) == 0.80
  assert rollouts.paper_success("dock", "spectral", 1) is None  # our seas, not the paper's
  assert rollouts.paper_success("dock", "mbzirc", 3) is None
  assert rollouts.paper_success("static", "mbzirc", 0) is None


def test_shipped_policies_load_with_their_task():
  """The default policy is the randomised one trained on from the static policy (today's
  workspace box, the paper's 30 observations); the older GPU policy loads with the legacy box it
  was trained in."""
  from dockgrasp_mjx.envs.grasp.env import ACTION_SIZE, OBS_SIZE
  from dockgrasp_mjx.run import checkpoints

  assert (
    eval_cli.policy.default_policy().name == "wave_sac_cpu_randomized"
  )  # the CLI names the default
  nets, params, meta = checkpoints.load_policy(
    eval_cli.policy.default_policy(), OBS_SIZE, ACTION_SIZE
  )
  env = config.from_dict(config.EnvConfig, meta["env"])
  default = config.EnvConfig()
  assert (env.workspace_x, env.workspace_y, env.workspace_z_top_m) == (
    default.workspace_x,
    default.workspace_y,
    default.workspace_z_top_m,
  )
  assert tuple(meta["actor_hidden"]) == (128, 128, 128) and meta["env_steps"] == 844_800
  assert "--init-from policies/static_sac_cpu" in meta["command"]
  assert env.sim.randomize.scene_ranges  # trained on randomised scenes
  old = config.from_dict(
    config.EnvConfig,
    checkpoints.load_policy(ROOT / "policies" / "static_sac", OBS_SIZE, ACTION_SIZE)[2]["env"],
  )
  assert old.workspace_x == config.LEGACY_WORKSPACE["workspace_x"]


def test_shipped_cpu_policy_keeps_its_sac_state_for_init_from():
  """policies/static_sac_cpu/checkpoints/epoch_000006 (networks, alpha, optimisers, normaliser; no
  replay) is the state whose actor was exported: `train.py --init-from policies/static_sac_cpu`
  fine-tunes the shipped policy itself."""
  from dockgrasp_mjx.agents.sac import trainer
  from dockgrasp_mjx.run import checkpoints

  path = ROOT / "policies" / "static_sac_cpu"
  cfg = dataclasses.replace(config.load_run(path)[0], replay_size=1024)
  template = trainer.Trainer(cfg).init(jax.random.PRNGKey(0))
  got, steps = checkpoints.restore_networks(path, template)
  assert steps == 153_600
  _, (actor, normalizer), _ = checkpoints.load_policy(path)
  for a, b in zip(
    jax.tree.leaves((got.sac.actor, got.sac.normalizer)),
    jax.tree.leaves((actor, normalizer)),
    strict=True,
  ):
    np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


def test_three_gpu_seeds_load_and_same_named_folders_get_distinct_columns():
  """policies/static_sac_gpu_3seeds holds three seeds of the paper's experiment (docs/paper_reproduction.md);
  folders named alike (two sweeps' member_00) become distinct table columns."""
  from dockgrasp_mjx.envs.grasp.env import ACTION_SIZE, OBS_SIZE
  from dockgrasp_mjx.run import checkpoints

  seeds = sorted((ROOT / "policies" / "static_sac_gpu_3seeds").glob("seed_0?"))
  metas = [checkpoints.load_policy(p, OBS_SIZE, ACTION_SIZE)[2] for p in seeds]
  assert [m["sweep_member"]["seed"] for m in metas] == [0, 1, 2]
  assert all(m["env"]["sim"]["scene"] == "static" for m in metas)
  assert eval_cli.policy.agent_names(seeds) == ["seed_00", "seed_01", "seed_02"]
  assert eval_cli.policy.agent_names(
    [
      pathlib.Path("a/static/member_00"),
      pathlib.Path("a/waves/member_00"),
      pathlib.Path("a/waves/member_01/policy.msgpack"),
    ]
  ) == ["static/member_00", "waves/member_00", "waves/member_01"]
  assert eval_cli.policy.agent_names([pathlib.Path("x/s/m"), pathlib.Path("y/s/m")]) == [
    "x/s/m",
    "y/s/m",
  ]


def test_three_cpu_preset_seeds_load_with_the_cpu_recipe():
  """policies/static_sac_cpu_3seeds: the `cpu` preset's three seeds (docs/training.md), trained
  in the static scene by `dockgrasp train --preset cpu --seed N`."""
  from dockgrasp_mjx.envs.grasp.env import ACTION_SIZE, OBS_SIZE
  from dockgrasp_mjx.run import checkpoints

  seeds = sorted((ROOT / "policies" / "static_sac_cpu_3seeds").glob("seed_0?"))
  assert [p.name for p in seeds] == ["seed_00", "seed_01", "seed_02"]
  for i, p in enumerate(seeds):
    _, _, meta = checkpoints.load_policy(p, OBS_SIZE, ACTION_SIZE)
    assert meta["env"]["sim"]["scene"] == "static" and meta["actor_hidden"] == [128, 128, 128]
    assert f"--preset cpu --seed {i} " in meta["command"]
    assert meta["train_summary"]["status"] == "target"


@pytest.mark.parametrize(
  "folder, preset, sea_states",
  [
    ("wave_sac_cpu_3seeds", "cpu_waves_mbzirc_30s", [0, 1, 2]),
    ("wave_sac_spectral_cpu_3seeds", "cpu_waves_spectral_30s", [0, 1, 2, 3, 4]),
  ],
)
def test_three_wave_seeds_load_and_are_fine_tunes_of_the_shipped_policy(folder, preset, sea_states):
  """policies/wave_sac_*cpu_3seeds: the shipped static policy fine-tuned under waves and currents
  with three seeds (issue #7's ablation, docs/waves_and_currents.md)."""
  from dockgrasp_mjx.envs.grasp.env import ACTION_SIZE, OBS_SIZE
  from dockgrasp_mjx.run import checkpoints

  seeds = sorted((ROOT / "policies" / folder).glob("seed_0?"))
  loaded = [checkpoints.load_policy(p, OBS_SIZE, ACTION_SIZE) for p in seeds]
  metas = [m for _, _, m in loaded]
  assert len(metas) == 3
  for i, m in enumerate(metas):
    assert f"--preset {preset} --seed {i} --init-from policies/static_sac_cpu" in m["command"]
    assert m["env"]["sim"]["scene"] == "dock" and m["env"]["horizon"] == 300
    assert m["env"]["sim"]["randomize"]["sea_states"] == sea_states
    assert m["env"]["sim"]["waves"]["model"] in preset  # mbzirc / spectral
  first = [np.asarray(x) for x in jax.tree.leaves(loaded[0][1])]
  second = [np.asarray(x) for x in jax.tree.leaves(loaded[1][1])]
  assert any(not np.array_equal(a, b) for a, b in zip(first, second))  # distinct seeds


def test_sea_state_env_validates():
  base = config.EnvConfig()
  cfg = rollouts.sea_state_env(base, 2, "mbzirc", 30.0)
  assert cfg.horizon == 300 and cfg.sim.scene == "dock" and cfg.sim.waves.sea_state == 2
  with pytest.raises(ValueError, match="valid codes: 0, 1, 2"):
    rollouts.sea_state_env(base, 3, "mbzirc", 30.0)


def _run(*args):
  env = dict(os.environ, JAX_PLATFORMS="cpu")
  return subprocess.run(
    [sys.executable, *args], cwd=ROOT, capture_output=True, text=True, env=env, timeout=300
  )


def _error_line(p):
  lines = [ln for ln in p.stderr.splitlines() if ln.startswith("error:")]
  assert p.returncode == 2, p.stderr[-2000:]
  assert len(lines) == 1, p.stderr[-2000:]
  return lines[0]


def test_cli_missing_checkpoint(tmp_path):
  line = _error_line(
    _run("eval.py", "policy", "--checkpoint", str(tmp_path / "nope"), "--episodes", "1")
  )
  assert "no exported policy" in line and "--checkpoint" in line


def test_cli_mismatched_policy(tmp_path):
  (tmp_path / "policy.msgpack").write_bytes(b"\x80")  # not read: the sizes are checked first
  (tmp_path / "policy.json").write_text(
    json.dumps(
      {
        "obs_size": 20,
        "action_size": 5,
        "actor_hidden": [8],
        "normalize_obs": False,
        "env": dataclasses.asdict(config.EnvConfig()),
      }
    )
  )
  line = _error_line(_run("eval.py", "policy", "--checkpoint", str(tmp_path), "--episodes", "1"))
  assert "observation/action size 20/5" in line and "30/5" in line


@pytest.mark.parametrize(
  "args, match",
  [
    (("policy", "--sea-states", "7"), "valid codes"),
    (("policy", "--wave-model", "tsunami"), "valid: mbzirc, regular, spectral"),
    (("policy", "--episodes", "0"), "--episodes must be >= 1"),
    (("scripted", "--sea-states", "5"), "valid codes"),
    (("scripted", "--hull.buoyancy-samples", "0"), "buoyancy_samples must be an integer >= 1"),
    (("motion", "--sea-states", "0", "--seconds", "5"), "must exceed"),
  ],
)
def test_cli_bad_input(args, match):
  assert match in _error_line(_run("eval.py", *args))


@pytest.mark.slow
def test_sea_states_in_one_rollout_match_separate_rollouts():
  """run_sea_states (waves drawn per sea state and passed in, one compiled rollout that scans a
  vmapped step) = each episode reset and scanned alone (vmap over a per-episode scan of env.step,
  the waves drawn by reset: the form make_rollout replaced)."""
  base = config.EnvConfig()
  keys = {1: jax.random.PRNGKey(11), 2: jax.random.PRNGKey(12)}
  policy = scripted.policy()
  spec = ev.EvalSpec(env=base, sea_states=(1, 2), wave_model="mbzirc", episodes=3, seconds=1.0)
  eps = rollouts.run_sea_states(dataclasses.replace(spec, batch=4), policy, keys)
  # Sea state 2 (the second block of the batch; one separate compile keeps the test short).
  cfg = rollouts.sea_state_env(base, 2, "mbzirc", 1.0)
  env = DockGraspEnv(cfg)

  def one(k):
    def body(state, _):
      state = env.step(state, policy(None, env, state))
      return state, (state.metrics["success"], state.metrics["distance"])

    return jax.lax.scan(body, env.reset(k), None, length=cfg.horizon)[1]

  succ, dist = jax.device_get(jax.jit(jax.vmap(one))(jax.random.split(keys[2], 3)))
  np.testing.assert_allclose(eps[2].distance, dist, rtol=0, atol=1e-6)
  np.testing.assert_array_equal(eps[2].success, succ[:, -1] > 0.5)
  assert eps[1].distance.shape == (3, cfg.horizon)
  assert not np.allclose(eps[1].distance, eps[2].distance, atol=1e-3)


@pytest.mark.slow
def test_grasps_do_not_launch_the_cube():
  """Regression: with 4 constraint-solver iterations (the scenes' option before) the stiff pad
  contacts were left unconverged while the policy closed on a slightly tilted cube, and the
  solver kicked the 1 kg cube out of the fingers at 2-7 m/s (static success 0.90 -> 0.98 on 192
  episodes with 8 iterations, docs/solver.md). A lifted cube moves at ~0.2 m/s; with 4
  iterations 10 of 192 grasps exceeded 1 m/s, with 8 none exceeded 0.3 m/s. Checked: with
  `env.sim.mx.opt.iterations` set back to 4, 6 of these 64 episodes exceed 0.6 m/s.

  The shipped policy's max cube speed over the grasp (first 4.5 s) of the 64 static-scene
  episodes of `eval.py policy --static`."""
  import jax.numpy as jnp

  base, policy, params = _shipped_actor()
  env = DockGraspEnv(rollouts.sea_state_env(base, 0, "mbzirc", 10.0, scene="static"))
  dof = env.scene.cube_dof

  def one(key):
    def body(state, _):
      state = env.step(state, policy(params, env, state))
      return state, jnp.linalg.norm(state.pipeline_state.data.qvel[dof : dof + 3])

    return jax.lax.scan(body, env.reset(key), None, length=45)[1].max()

  keys = jax.random.split(jax.random.fold_in(jax.random.PRNGKey(0), 100), 64)
  speeds = np.asarray(jax.jit(jax.vmap(one))(keys))
  assert np.all(speeds < 0.6), np.sort(speeds)[-5:]


@pytest.mark.slow
def test_policies_side_by_side_match_one_at_a_time(cache):
  """condition_rows_many (two actors of one shape stacked, P x B envs per batch) = condition_rows
  of each alone on the same episodes: the shipped actor and a copy with its weights scaled by 0.8
  (a different policy), 2 sea states x 3 episodes, batches padded differently."""
  base, policy, params = _shipped_actor()
  actor, normalizer = params
  both = [params, (jax.tree.map(lambda a: 0.8 * a, actor), normalizer)]
  spec = ev.EvalSpec(env=base, sea_states=(1, 2), episodes=3, seconds=1.0, seed=4, batch=4)
  many = rollouts.condition_rows_many(
    spec, policy, both, extras=[{"agent": "a"}, {"agent": "b"}], cache=cache
  )
  for (rows_m, eps_m), prm, name in zip(many, both, "ab"):
    rows_1, eps_1 = rollouts.condition_rows(
      spec, policy, params=prm, extra={"agent": name}, cache=cache
    )
    for ss in (1, 2):
      np.testing.assert_allclose(eps_m[ss].distance, eps_1[ss].distance, rtol=0, atol=1e-5)
      np.testing.assert_array_equal(eps_m[ss].success, eps_1[ss].success)
      np.testing.assert_allclose(eps_m[ss].final_lift_m, eps_1[ss].final_lift_m, atol=1e-5)
    assert [r["agent"] for r in rows_m] == [name, name]
    assert all(r["policies_in_batch"] == 2 for r in rows_m)
  assert not np.allclose(many[0][1][2].distance, many[1][1][2].distance, atol=1e-4)
  with pytest.raises(ValueError, match="2 policies but 1 extras"):
    rollouts.condition_rows_many(spec, policy, both, extras=[{}], cache=cache)


def test_default_batch_shares_the_envs_between_policies():
  assert rollouts.default_batch(3000, 4096) == 3000
  assert rollouts.default_batch(3000, 4096, policies=3) == 1000  # 3 batches, not 1365 x 3
  assert rollouts.default_batch(3000, 16384, policies=6) == 1500
  assert rollouts.default_batch(100, 64) == 50  # two even batches, not 64 + 36 (padded)
  assert rollouts.default_batch(5, 4, policies=8) == 1  # at least one episode
  with pytest.raises(ValueError, match="batch must be >= 1"):
    rollouts.default_batch(5, 0)


@pytest.mark.slow
def test_evaluate_runs_agents_side_by_side_as_each_alone(cache):
  """evaluate() with two trained agents of one shape (one batch of 2 x B envs) and the scripted
  controller = evaluate() of each agent alone on the same spec: the same rows (bitwise, wall
  times aside) and dock episodes; on_condition reports every row as its condition finishes."""
  base, policy, params = _shipped_actor()
  actor, normalizer = params
  a = ev.Agent("a", policy, params)
  b = ev.Agent("b", policy, (jax.tree.map(lambda x: 0.8 * x, actor), normalizer), {"member": 1})
  s = ev.Agent("scripted", scripted.policy())
  spec = ev.EvalSpec(env=base, sea_states=(1, 2), episodes=3, seconds=1.0, seed=4, batch=4)
  seen, done = [], []
  together = ev.evaluate(spec, [a, b, s], seen.append, cache=cache, on_condition=done.extend)
  assert [(r["agent"], r["sea_state"]) for r in together.rows] == [
    (n, ss) for n in ("a", "b", "scripted") for ss in (1, 2)
  ]
  assert sum(seen) == 3 * 2 * 3
  assert sorted(map(id, done)) == sorted(map(id, together.rows))
  assert together.rows[2]["member"] == 1 and "member" not in together.rows[0]
  assert all(r["policies_in_batch"] == 2 for r in together.rows[:4])
  for agent in (a, b, s):
    compiled = len(cache)
    alone = ev.evaluate(spec, [agent], cache=cache)
    if agent is s:  # alone in both: its compiled rollouts served again
      assert len(cache) == compiled
    mine = [r for r in together.rows if r["agent"] == agent.name]
    for r1, r2 in zip(alone.rows, mine, strict=True):
      skip = {"wall_s_all_sea_states", "policies_in_batch"}
      assert {k: v for k, v in r1.items() if k not in skip} == {
        k: v for k, v in r2.items() if k not in skip
      }
    for ss in (1, 2):
      e1, e2 = alone.episodes[agent.name][ss], together.episodes[agent.name][ss]
      np.testing.assert_array_equal(e1.distance, e2.distance)
      np.testing.assert_array_equal(e1.success, e2.success)
  with pytest.raises(ValueError, match="names must be distinct"):
    ev.evaluate(spec, [a, a])
  with pytest.raises(ValueError, match="valid codes"):
    dataclasses.replace(spec, sea_states=(3,)).validate()


def test_stacked_agents_are_the_members():
  params = {"w": np.arange(6.0).reshape(3, 2)}
  agents = ev.stacked_agents(["m0", "m1", "m2"], None, params, [{"seed": i} for i in range(3)])
  assert [a.name for a in agents] == ["m0", "m1", "m2"] and agents[2].info == {"seed": 2}
  np.testing.assert_array_equal(agents[1].params["w"], [2.0, 3.0])
  with pytest.raises(ValueError, match="stack 3 members but 2 names"):
    ev.stacked_agents(["m0", "m1"], None, params)


def test_evaluation_draws_the_waves_that_reset_draws():
  """env.reset_keys owns reset's split: the waves evaluation draws beside reset (and passes into
  one rollout for all sea states) are those reset itself draws from each episode key (the keys
  bitwise; the waves to float32 rounding: the two programs are compiled apart, and XLA may fuse
  the draws' arithmetic differently in each)."""
  base = config.EnvConfig()
  base = dataclasses.replace(
    base, sim=dataclasses.replace(base.sim, waves=config.WaveConfig(random_direction=True))
  )
  cfg = rollouts.sea_state_env(base, 3, "spectral", 1.0)
  key = jax.random.PRNGKey(5)
  ep_keys, waves = rollouts.draw_episodes(
    (cfg.sim.waves,), key[None], 4, registry.of(cfg).reset_keys
  )
  states = jax.jit(jax.vmap(DockGraspEnv(cfg).reset))(ep_keys)
  np.testing.assert_array_equal(ep_keys, jax.random.split(key, 4))
  for x, y in zip(jax.tree.leaves(states.pipeline_state.wave), jax.tree.leaves(waves), strict=True):
    np.testing.assert_allclose(np.asarray(x), np.asarray(y), rtol=1e-6, atol=1e-7)
  assert np.unique(np.asarray(jax.tree.leaves(waves)[0]), axis=0).shape[0] == 4  # all differ


def _table_rows():
  def row(agent, scene, ss, successes, grasp_s, lift_m):
    n = 64
    return {
      "agent": agent,
      "scene": scene,
      "wave_model": "none" if scene == "static" else "mbzirc",
      "sea_state": ss,
      "seconds": 30.0,
      "episodes": n,
      "successes": successes,
      "success_rate": successes / n,
      "success_ci95": list(rollouts.wilson_interval(successes, n)),
      "time_to_grasp_median_s": grasp_s,
      "time_to_grasp_iqr_s": [grasp_s - 0.3, grasp_s + 0.4],
      "success_within_rate": successes / n,
      "final_lift_median_m": lift_m,
    }

  nan = float("nan")
  return [
    row("static_sac_cpu", "static", 0, 63, 3.1, 0.31),
    row("static_sac_cpu", "dock", 0, 0, nan, -0.00001),  # never grasped, cube just below rest
    row("scripted", "static", 0, 64, 2.9, 0.30),
    row("scripted", "dock", 0, 60, 3.3, 0.29),
  ]


def test_console_table_is_plain_aligned_text_with_a_legend():
  rows = _table_rows()
  short = tables.console_table([dict(r, agent=r["agent"][:8]) for r in rows]).splitlines()
  assert max(map(len, short[:-1])) <= 80  # agent names of up to 8 characters: 80 columns
  text = tables.console_table(rows)
  lines = text.splitlines()
  assert max(map(len, lines)) <= 120
  assert "nan" not in text and "-0.000" not in text and "|" not in text
  assert lines[-1].startswith("at the end: grasped and >= 20 cm above the support")
  assert "within: at some step (the paper's criterion)" in lines[-1]
  assert "64 episodes per condition and agent" in text
  never = next(ln for ln in lines if ln.startswith("mbzirc 0"))
  assert never.split()[3:6] == ["0.000", "[0.000,", "0.057]"] and " - " in never
  assert never.rstrip().endswith("0.933")  # the paper's rate beside its condition
  cols = [ln.index("[") for ln in lines[2:6]]  # the CI column starts at one place on each line
  assert len(set(cols)) == 1
  md = tables.comparison_table(rows)
  assert "nan" not in md and "-0.000" not in md and "| - |" in md


def test_number_formatting_for_tables():
  assert tables.num(float("nan")) == "-" and tables.num(None) == "-"
  assert tables.num(-0.0001) == "0.000" and tables.num(-0.01, 1) == "0.0"
  assert tables.num(0.12345) == "0.123" and tables.num(2.25, 1) == "2.2"


def test_cli_overrides_reach_the_env_config():
  """`eval policy`'s overrides are the env's own dataclasses, their defaults the policy's training
  config: what is given reaches the EnvConfig, what is left out keeps the training value."""
  train = config.from_dict(
    config.EnvConfig,
    json.loads((ROOT / "policies" / "static_sac_cpu" / "policy.json").read_text())["env"],
  )
  train = dataclasses.replace(
    train,
    sim=dataclasses.replace(
      train.sim,
      hull=dataclasses.replace(train.sim.hull, buoyancy_samples=24, keep_damping_xy=1500.0),
      waves=dataclasses.replace(train.sim.waves, n_spectral=48),
    ),
  )
  argv = [
    "policy",
    "--hull.current-speed",
    "0.5",
    "--hull.current-direction-drift-rad=0.3",
    "--hull.current-random-direction",
  ] + ["--solver.iterations", "4", "--waves.spectrum", "jonswap", "--speed-scale", "1.5"]
  args = eval_cli.parse(eval_cli.commands(eval_cli.policy.policy_default(train)), argv)
  env = args.overrides.apply(train)
  hull = env.sim.hull
  assert (hull.current_speed, hull.current_direction_drift_rad, hull.current_random_direction) == (
    0.5,
    0.3,
    True,
  )
  # The training config's damping; the buoyancy points are the evaluated wave model's unless given.
  assert (hull.buoyancy_samples, hull.keep_damping_xy) == (None, 1500.0)
  assert (hull.samples("mbzirc"), hull.samples("spectral")) == (2, 48)
  given = eval_cli.parse(
    eval_cli.commands(eval_cli.policy.policy_default(train)),
    argv + ["--hull.buoyancy-samples", "24"],
  )
  assert given.overrides.apply(train).sim.hull.buoyancy_samples == 24
  assert env.sim.solver == config.SolverConfig(iterations=4)
  assert (env.sim.waves.spectrum, env.sim.waves.n_spectral) == ("jonswap", 48)
  assert env.speed_scale == 1.5 and env.workspace_x == train.workspace_x
  # Nothing given: the training config itself.
  args = eval_cli.parse(eval_cli.commands(eval_cli.policy.policy_default(train)), ["policy"])
  as_trained = dataclasses.replace(
    train,
    sim=dataclasses.replace(
      train.sim, hull=dataclasses.replace(train.sim.hull, buoyancy_samples=None)
    ),
  )
  assert args.overrides.apply(train) == as_trained
  env = given.overrides.apply(train)
  row = ev.condition_fields(env)
  assert row["solver_iterations"] == 4 and row["speed_scale"] == 1.5 and row["current_m_s"] == 0.5
  assert tables.condition_label({"wave_model": "mbzirc", "sea_state": 1, **row}) == (
    "mbzirc 1 + 0.5 m/s current (24 buoyancy points per hull) (speed scale 1.5) (solver "
    "iterations 4)"
  )


def test_a_policy_trained_with_random_wave_directions_is_evaluated_at_a_fixed_one():
  train = presets.train_preset("smoke", "waves_mbzirc_randomized").env
  assert train.sim.waves.random_direction
  policy = eval_cli.policy.policy_default(train)
  robust = eval_cli.policy.policy_default(train, eval_cli.robustness.Robustness)
  for command in ("policy", "robustness"):
    args = eval_cli.parse(eval_cli.commands(policy, robust), [command])
    assert not args.overrides.apply(train).sim.waves.random_direction
  given = eval_cli.parse(
    eval_cli.commands(eval_cli.policy.policy_default(train)), ["policy", "--waves.random-direction"]
  )
  assert given.overrides.apply(train).sim.waves.random_direction


def test_parse_errors_are_one_line(capsys):
  with pytest.raises(SystemExit) as e:
    eval_cli.parse(eval_cli.commands(eval_cli.policy.Policy()), ["policy", "--episode", "3"])
  assert e.value.code == 2
  err = capsys.readouterr().err.strip().splitlines()
  assert err == [
    "error: Unrecognized options: --episode, 3; perhaps you meant --episodes; "
    "see `dockgrasp eval policy --help`"
  ]


def test_run_interruptibly_stops_a_blocked_worker_at_once():
  """Ctrl-C reaches the main thread while the worker sits in a long call that holds no GIL (as
  XLA's compiled calls do)."""
  import gc
  import signal
  import threading
  import time

  # No garbage collection meanwhile: jax's gc callback would otherwise be the Python code that the
  # signal interrupts (an "exception ignored" warning instead of the KeyboardInterrupt).
  gc.disable()
  # Python's own SIGINT handler, whatever an earlier test of this process left installed.
  previous = signal.signal(signal.SIGINT, signal.default_int_handler)
  try:
    threading.Timer(0.3, lambda: os.kill(os.getpid(), signal.SIGINT)).start()
    t0 = time.time()
    with pytest.raises(KeyboardInterrupt):
      signals.run_interruptibly(lambda: time.sleep(3))
  finally:
    gc.enable()
    signal.signal(signal.SIGINT, previous)
  assert time.time() - t0 < 1.5
  assert signals.workers_running()  # abandoned, still asleep: hard_exit would exit at once
  while signals.workers_running():  # (as it would in a later test of this process)
    time.sleep(0.05)
  assert signals.run_interruptibly(lambda: 7) == 7
  with pytest.raises(ValueError, match="boom"):
    signals.run_interruptibly(lambda: (_ for _ in ()).throw(ValueError("boom")))


def test_interrupted_prints_the_conditions_done(capsys):
  rows = _table_rows()
  assert (
    eval_cli.outputs.interrupted([rows[3], rows[0]], 6, ["static_sac_cpu", "scripted"], 0.2) == 130
  )
  out, err = capsys.readouterr()
  assert out.index("static_sac_cpu") < out.index("scripted")  # agent order
  assert "interrupted: 2 of 6 conditions" in err and "nothing written" in err


def test_an_interrupted_evaluation_keeps_the_conditions_done_in_a_partial_json(
  tmp_path, monkeypatch, capsys
):
  """Ctrl-C (or SIGTERM) after one of two conditions: that row goes to NAME.partial.json with
  "complete": false, --json itself is not written, exit 130."""
  rows = _table_rows()[:1]

  def stopped(spec, agents, progress, on_condition=None):
    on_condition(rows)
    raise KeyboardInterrupt("SIGTERM")

  monkeypatch.setattr(ev, "evaluate", stopped)
  out = tmp_path / "r.json"
  argv = ["scripted", "--episodes", "2", "--sea-states", "0", "--no-static", "--json", str(out)]
  assert eval_cli.main(argv) == 130
  err = capsys.readouterr().err
  partial = tmp_path / "r.partial.json"
  assert not out.exists() and partial.is_file(), err
  body = json.loads(partial.read_text())
  assert body["complete"] is False and body["rows"] == rows
  assert body["conditions_done"] == 1 and body["conditions_total"] == 1
  assert f"wrote them to {partial}" in err
  assert [p.name for p in tmp_path.iterdir()] == ["r.partial.json"]  # no temporary file left


@pytest.mark.parametrize("signame", ["SIGINT", "SIGTERM"])
def test_cli_ctrl_c_exits_promptly_with_130(signame):
  """SIGINT or SIGTERM to `eval.py scripted` while it traces and compiles (no condition done
  yet): it stops within ~2 s, says so and exits with 130."""
  import signal
  import time

  env = dict(os.environ, JAX_PLATFORMS="cpu")
  p = subprocess.Popen(
    [sys.executable, "eval.py", "scripted", "--episodes", "2", "--sea-states", "0", "--no-static"],
    cwd=ROOT,
    stderr=subprocess.PIPE,
    stdout=subprocess.PIPE,
    text=True,
    env=dict(env, JAX_ENABLE_COMPILATION_CACHE="false"),
  )
  buf = ""
  while "episodes:" not in buf:  # tqdm's bar: the evaluation has started
    ch = p.stderr.read(1)
    assert ch, buf
    buf += ch
  time.sleep(2.0)
  t0 = time.time()
  p.send_signal(getattr(signal, signame))
  out, err = p.communicate(timeout=60)
  assert time.time() - t0 < 3.0
  assert p.returncode == 130, (out, err)
  assert "interrupted: 0 of 1 conditions" in err


def test_condition_labels_name_solver_options_of_any_type():
  row = {"wave_model": "mbzirc", "sea_state": 0, "solver_cone": "elliptic"}
  row |= {"solver_grip_solimp": [0.99, 0.999, 0.001], "solver_iterations": 30}
  assert tables.condition_label(row) == (
    "mbzirc 0 (solver cone elliptic) (solver grip solimp 0.99 0.999 0.001) (solver iterations 30)"
  )
