"""Evaluation: Wilson intervals, a tiny end-to-end evaluation, and the CLIs' one-line errors."""

import json
import os
import pathlib
import subprocess
import sys

import jax
import numpy as np
import pytest

from dockgrasp_mjx import config
from dockgrasp_mjx.evaluation import rollouts
from dockgrasp_mjx.task import scripted
from dockgrasp_mjx.task.env import DockGraspEnv

ROOT = pathlib.Path(__file__).resolve().parents[1]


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
  t = rollouts._first_time(flags, 0.1)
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
  table = rollouts.comparison_table(rows)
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
  """The default policy is trained on today's task (current workspace box, the paper's 30
  observations); the older GPU policy loads with the legacy box it was trained in."""
  sys.path.insert(0, str(ROOT))
  import eval as eval_cli  # noqa: E402  (the CLI module names the default)
  from dockgrasp_mjx.run import checkpoints
  from dockgrasp_mjx.task.env import ACTION_SIZE, OBS_SIZE

  assert eval_cli.SHIPPED_POLICY.name == "static_sac_cpu"
  nets, params, meta = checkpoints.load_policy(eval_cli.SHIPPED_POLICY, OBS_SIZE, ACTION_SIZE)
  env = checkpoints.env_config_from_dict(meta["env"])
  default = config.EnvConfig()
  assert (env.workspace_x, env.workspace_y, env.workspace_z_top_m) == (
    default.workspace_x,
    default.workspace_y,
    default.workspace_z_top_m,
  )
  assert tuple(meta["actor_hidden"]) == (128, 128, 128) and meta["env_steps"] == 371_200
  old = checkpoints.env_config_from_dict(
    checkpoints.load_policy(ROOT / "policies" / "static_sac", OBS_SIZE, ACTION_SIZE)[2]["env"]
  )
  assert old.workspace_x == checkpoints.LEGACY_WORKSPACE["workspace_x"]


def test_shipped_cpu_policy_keeps_its_sac_state_for_init_from():
  """policies/static_sac_cpu/checkpoints/epoch_000058 (networks, alpha, optimisers, normaliser; no
  replay) is the state whose actor was exported: `train.py --init-from policies/static_sac_cpu`
  fine-tunes the shipped policy itself."""
  import dataclasses

  from dockgrasp_mjx.run import checkpoints, loop, trainer

  path = ROOT / "policies" / "static_sac_cpu"
  cfg = dataclasses.replace(loop.load_run_config(path), replay_size=1024)
  template = trainer.Trainer(cfg).init(jax.random.PRNGKey(0))
  got, steps = checkpoints.restore_networks(path, template)
  assert steps == 371_200
  _, (actor, normalizer), _ = checkpoints.load_policy(path)
  for a, b in zip(
    jax.tree.leaves((got.sac.actor, got.sac.normalizer)),
    jax.tree.leaves((actor, normalizer)),
    strict=True,
  ):
    np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


def test_three_gpu_seeds_load_and_same_named_folders_get_distinct_columns():
  """policies/static_sac_gpu_3seeds holds three seeds of the paper's experiment (docs/results.md);
  folders named alike (two sweeps' member_00) become distinct table columns."""
  sys.path.insert(0, str(ROOT))
  import eval as eval_cli  # noqa: E402
  from dockgrasp_mjx.run import checkpoints
  from dockgrasp_mjx.task.env import ACTION_SIZE, OBS_SIZE

  seeds = sorted((ROOT / "policies" / "static_sac_gpu_3seeds").glob("seed_0?"))
  metas = [checkpoints.load_policy(p, OBS_SIZE, ACTION_SIZE)[2] for p in seeds]
  assert [m["sweep_member"]["seed"] for m in metas] == [0, 1, 2]
  assert all(m["env"]["sim"]["scene"] == "static" for m in metas)
  assert eval_cli.agent_names(seeds) == ["seed_00", "seed_01", "seed_02"]
  assert eval_cli.agent_names(
    [
      pathlib.Path("a/static/member_00"),
      pathlib.Path("a/waves/member_00"),
      pathlib.Path("a/waves/member_01/policy.msgpack"),
    ]
  ) == ["static/member_00", "waves/member_00", "waves/member_01"]
  assert eval_cli.agent_names([pathlib.Path("x/s/m"), pathlib.Path("y/s/m")]) == ["x/s/m", "y/s/m"]


@pytest.mark.parametrize(
  "folder, preset, sea_states",
  [
    ("wave_sac_cpu_3seeds", "cpu_waves_mbzirc_30s", [0, 1, 2]),
    ("wave_sac_spectral_cpu_3seeds", "cpu_waves_spectral_30s", [0, 1, 2, 3, 4]),
  ],
)
def test_three_wave_seeds_load_and_are_fine_tunes_of_the_shipped_policy(folder, preset, sea_states):
  """policies/wave_sac_*cpu_3seeds: the shipped static policy fine-tuned under waves and currents
  with three seeds (issue #7's ablation, docs/results.md)."""
  from dockgrasp_mjx.run import checkpoints
  from dockgrasp_mjx.task.env import ACTION_SIZE, OBS_SIZE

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
  env = dict(os.environ, XLA_FLAGS="--xla_cpu_use_fusion_emitters=false", JAX_PLATFORMS="cpu")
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
  (tmp_path / "policy.msgpack").write_bytes(b"")
  (tmp_path / "policy.json").write_text(
    json.dumps({"obs_size": 20, "action_size": 5, "actor_hidden": [8], "normalize_obs": False})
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
    (("scripted", "--buoyancy-samples", "0"), "buoyancy_samples must be an integer >= 1"),
    (("motion", "--sea-states", "0", "--seconds", "5"), "must exceed"),
  ],
)
def test_cli_bad_input(args, match):
  assert match in _error_line(_run("eval.py", *args))


def test_sea_states_in_one_rollout_match_separate_rollouts():
  """run_sea_states (waves drawn per sea state and passed in, one compiled rollout that scans a
  vmapped step) = each episode reset and scanned alone (vmap over a per-episode scan of env.step,
  the waves drawn by reset: the form make_rollout replaced)."""
  base = config.EnvConfig()
  keys = {1: jax.random.PRNGKey(11), 2: jax.random.PRNGKey(12)}
  policy = scripted.policy()
  eps = rollouts.run_sea_states(base, policy, (1, 2), "mbzirc", 3, 1.0, keys, batch=4)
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


def test_grasps_do_not_launch_the_cube():
  """Regression: with 4 constraint-solver iterations (the scenes' option before) the stiff pad
  contacts were left unconverged while the policy closed on a slightly tilted cube, and the
  solver kicked the 1 kg cube out of the fingers at 2-7 m/s (static success 0.90 -> 0.98 on 192
  episodes with 8 iterations, docs/results.md). A lifted cube moves at ~0.2 m/s; with 4
  iterations 10 of 192 grasps exceeded 1 m/s, with 8 none exceeded 0.3 m/s. Checked: with
  `env.sim.mx.opt.iterations` set back to 4, 6 of these 64 episodes exceed 0.6 m/s.

  The shipped policy's max cube speed over the grasp (first 4.5 s) of the 64 static-scene
  episodes of `eval.py policy --static`."""
  import jax.numpy as jnp

  from dockgrasp_mjx.run import checkpoints, trainer
  from dockgrasp_mjx.task.env import ACTION_SIZE, observation_size

  path = ROOT / "policies" / "static_sac_cpu"
  base = checkpoints.env_config_from_dict(checkpoints.policy_meta(path)["env"])
  nets, params, _ = checkpoints.load_policy(path, observation_size(base), ACTION_SIZE)
  policy = trainer.actor_policy(nets)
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


def test_policies_side_by_side_match_one_at_a_time():
  """condition_rows_many (two actors of one shape stacked, P x B envs per batch) = condition_rows
  of each alone on the same episodes: the shipped actor and a copy with its weights scaled by 0.8
  (a different policy), 2 sea states x 3 episodes, batches padded differently."""
  from dockgrasp_mjx.run import checkpoints, trainer
  from dockgrasp_mjx.task.env import ACTION_SIZE, observation_size

  path = ROOT / "policies" / "static_sac_cpu"
  base = checkpoints.env_config_from_dict(checkpoints.policy_meta(path)["env"])
  nets, params, _ = checkpoints.load_policy(path, observation_size(base), ACTION_SIZE)
  policy = trainer.actor_policy(nets)
  actor, normalizer = params
  both = [params, (jax.tree.map(lambda a: 0.8 * a, actor), normalizer)]
  kw = dict(
    sea_states=(1, 2), wave_model="mbzirc", episodes=3, seconds=1.0, key=jax.random.PRNGKey(4)
  )
  many = rollouts.condition_rows_many(
    base, policy, both, batch=4, extras=[{"agent": "a"}, {"agent": "b"}], **kw
  )
  for (rows_m, eps_m), prm, name in zip(many, both, "ab"):
    rows_1, eps_1 = rollouts.condition_rows(
      base, policy, batch=4, params=prm, extra={"agent": name}, **kw
    )
    for ss in (1, 2):
      np.testing.assert_allclose(eps_m[ss].distance, eps_1[ss].distance, rtol=0, atol=1e-5)
      np.testing.assert_array_equal(eps_m[ss].success, eps_1[ss].success)
      np.testing.assert_allclose(eps_m[ss].final_lift_m, eps_1[ss].final_lift_m, atol=1e-5)
    assert [r["agent"] for r in rows_m] == [name, name]
    assert all(r["policies_in_batch"] == 2 for r in rows_m)
  assert not np.allclose(many[0][1][2].distance, many[1][1][2].distance, atol=1e-4)
  with pytest.raises(ValueError, match="2 policies but 1 extras"):
    rollouts.condition_rows_many(base, policy, both, extras=[{}], **kw)


def test_default_batch_shares_the_envs_between_policies():
  assert rollouts.default_batch(3000, 4096) == 3000
  assert rollouts.default_batch(3000, 4096, policies=3) == 1000  # 3 batches, not 1365 x 3
  assert rollouts.default_batch(3000, 16384, policies=6) == 1500
  assert rollouts.default_batch(100, 64) == 50  # two even batches, not 64 + 36 (padded)
  assert rollouts.default_batch(5, 4, policies=8) == 1  # at least one episode
  with pytest.raises(ValueError, match="batch must be >= 1"):
    rollouts.default_batch(5, 0)
