"""Tests of the jitted SAC trainer, checkpoints, exported policies, the run folder and the CLI.

One Trainer of the smoke preset (8 envs x 10 steps, 2 updates per step, 2 warm-up steps) is built
for the whole module, and its epoch is compiled once (~70 s on a 2-core CPU); every test then runs
epochs of ~0.2 s. The epoch donates its input state: anything read from a state is read before
it goes into the next epoch.
"""

import dataclasses
import json
import os
import pathlib
import subprocess
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from dockgrasp_mjx import config, presets
from dockgrasp_mjx.agents.sac import losses, trainer as trainer_lib
from dockgrasp_mjx.run import checkpoints, loop

REPO = pathlib.Path(__file__).resolve().parents[1]


def run_epochs(tr, ts, n):
  ms = []
  for _ in range(n):
    ts, m = tr.epoch(ts)
    ms.append(jax.device_get(m))
  return ts, ms


def host(tree):
  """A host copy (numpy) of a pytree: survives donation of the device arrays."""
  return jax.tree.map(lambda x: np.array(x, copy=True), jax.device_get(tree))


def assert_trees_equal(a, b):
  la, ta = jax.tree.flatten(a)
  lb, tb = jax.tree.flatten(b)
  assert ta == tb
  for x, y in zip(la, lb):
    np.testing.assert_array_equal(x, y)


def random_obs(tr, n=16, seed=0):
  return jax.random.normal(jax.random.PRNGKey(seed), (n, tr.obs_size)) * 0.5


# -------------------------------------------------------------------------------------------------
# The epoch


def test_epoch_advances_counters(tr, cfg):
  G = tr.G
  assert G == 1 and tr.n_per == cfg.num_envs and tr.b_per == cfg.sac.batch_size
  ts = tr.init(jax.random.PRNGKey(1))
  assert int(ts.env_steps) == 0 and int(ts.epoch) == 0 and int(ts.sac.grad_steps) == 0
  assert ts.replay.size.shape == (G,) and int(ts.replay.size[0]) == 0
  steps = cfg.num_envs * cfg.env.horizon  # 80
  # Learning starts after the warm-up steps: (horizon - warmup) * updates in the first epoch.
  grad_1 = (cfg.env.horizon - cfg.warmup_steps) * cfg.updates_per_step  # 16
  grad_2 = grad_1 + cfg.env.horizon * cfg.updates_per_step  # 36
  expect = [(steps, 1, grad_1), (2 * steps, 2, grad_2)]
  for env_steps, epoch, grad in expect:
    ts, m = tr.epoch(ts)
    assert int(ts.env_steps) == env_steps
    assert int(ts.epoch) == epoch
    assert int(ts.sac.grad_steps) == grad
    assert int(ts.replay.size[0]) == min(env_steps, tr.cap_per)
    assert int(ts.replay.position[0]) == env_steps % tr.cap_per
    assert float(ts.sac.normalizer.count) == env_steps  # every observation went into the stats
    m = jax.device_get(m)
    for k in (
      "critic_loss",
      "actor_loss",
      "alpha_loss",
      "alpha",
      "q_mean",
      "entropy",
      "reward",
      "episode_return",
      "train_success",
      "train_lift_m",
    ):
      assert k in m, k
      assert np.isfinite(m[k]), (k, m[k])
    assert m["critic_loss"] > 0 and m["alpha"] > 0  # learning happened (not the zero fill)
  # The stored transitions: actions in [-1, 1], discount and mask in {0, 1}, slots past the
  # write position untouched, and the stored obs are what the normaliser saw.
  d = jax.device_get(ts.replay.data)
  n = 2 * steps
  assert np.all(np.abs(d.action[0, :n]) <= 1.0)
  assert set(np.unique(d.discount[0, :n])) <= {0.0, 1.0}
  assert set(np.unique(d.mask[0, :n])) <= {0.0, 1.0}
  assert np.all(d.reward[0, n:] == 0) and np.all(d.mask[0, n:] == 0)  # untouched slots
  np.testing.assert_allclose(ts.sac.normalizer.mean, d.obs[0, :n].mean(0), rtol=1e-4, atol=1e-5)
  # Warm-up: the first 2 batched steps are uniform random actions (spread over [-1, 1]).
  warm = d.action[0, : cfg.warmup_steps * cfg.num_envs]
  assert warm.min() < -0.5 and warm.max() > 0.5


def test_same_seed_same_params_different_seed_differs(tr):
  def two_epochs(seed):
    ts, _ = run_epochs(tr, tr.init(jax.random.PRNGKey(seed)), 2)
    return host((ts.sac.actor, ts.sac.critic, ts.sac.log_alpha, ts.replay.data.obs))

  a, b, c = two_epochs(5), two_epochs(5), two_epochs(6)
  assert_trees_equal(a, b)
  assert not np.array_equal(jax.tree.leaves(a[0])[0], jax.tree.leaves(c[0])[0])
  assert not np.array_equal(a[3], c[3])


# -------------------------------------------------------------------------------------------------
# Checkpoints and the exported policy


def test_checkpoint_roundtrip_and_policy_export(tr, cfg, tmp_path):
  ts, _ = run_epochs(tr, tr.init(jax.random.PRNGKey(2)), 1)
  obs = random_obs(tr)
  act = np.asarray(losses.policy_mode(tr.nets, ts.sac.actor, ts.sac.normalizer, obs))
  ref = host(ts)

  path = checkpoints.save(tmp_path, ts, with_replay=True)
  assert path == (tmp_path / "checkpoints" / "epoch_000001").resolve()
  assert checkpoints.latest_checkpoint(tmp_path) == path
  side = json.loads((path.parent / "epoch_000001.json").read_text())
  assert side == {"with_replay": True, "env_steps": 80}

  # Restore into a fresh state of another seed: everything comes back, bit for bit.
  got, had_replay = checkpoints.restore(path, tr.init(jax.random.PRNGKey(77)))
  assert had_replay
  assert_trees_equal(host(got), ref)
  act2 = np.asarray(losses.policy_mode(tr.nets, got.sac.actor, got.sac.normalizer, obs))
  np.testing.assert_array_equal(act2, act)
  assert np.abs(act).max() > 0  # the check compares real actions

  # The small exported policy gives the same deterministic actions.
  mp = checkpoints.export_policy(tmp_path, ts, cfg, {"note": "test"})
  assert mp == tmp_path / "policy.msgpack"
  nets, params, meta = checkpoints.load_policy(tmp_path)
  assert (meta["obs_size"], meta["action_size"]) == (tr.obs_size, tr.act_size)
  assert (meta["epoch"], meta["env_steps"], meta["grad_steps"]) == (1, 80, 16)
  assert meta["actor_hidden"] == list(cfg.sac.actor_hidden) and meta["note"] == "test"
  assert config.from_dict(config.EnvConfig, meta["env"]) == cfg.env
  act3 = np.asarray(losses.policy_mode(nets, params[0], params[1], obs))
  np.testing.assert_allclose(act3, act, rtol=0, atol=1e-7)
  # Also through the msgpack path itself.
  _, params_b, _ = checkpoints.load_policy(mp)
  assert_trees_equal(host(params_b), host(params))


def test_checkpoint_without_replay_keeps_template_buffer(tr, tmp_path):
  ts, _ = run_epochs(tr, tr.init(jax.random.PRNGKey(3)), 1)
  ref_sac = host(ts.sac)
  path = checkpoints.save(tmp_path, ts, with_replay=False)
  template = tr.init(jax.random.PRNGKey(4))
  empty = host(template.replay)
  got, had_replay = checkpoints.restore(path, template)
  assert not had_replay
  assert_trees_equal(host(got.sac), ref_sac)
  assert_trees_equal(host(got.replay), empty)
  assert int(got.epoch) == 1 and int(got.env_steps) == 80


def test_init_from_takes_the_networks_only_and_names_size_mismatches(tr, tmp_path):
  """checkpoints.restore_networks (train.py --init-from): the source's whole SAC state, bit for bit,
  in a template whose counters, key and (empty) replay stay; networks of other sizes -> one error
  naming the size flags; a folder without checkpoints -> FileNotFoundError."""
  src = tr.init(jax.random.PRNGKey(11))
  src = src.replace(env_steps=src.env_steps + 4321, epoch=src.epoch + 7)
  checkpoints.save(tmp_path / "src", src, with_replay=True)
  template = tr.init(jax.random.PRNGKey(12))
  got, n = checkpoints.restore_networks(tmp_path / "src", template)
  assert n == 4321
  assert_trees_equal(host(got.sac), host(src.sac))
  assert_trees_equal(host(got.replay), host(template.replay))
  assert int(got.env_steps) == int(template.env_steps) and int(got.epoch) == int(template.epoch)
  np.testing.assert_array_equal(np.asarray(got.key), np.asarray(template.key))
  assert (
    max(
      np.abs(np.asarray(a) - np.asarray(b)).max()
      for a, b in zip(jax.tree.leaves(src.sac.actor), jax.tree.leaves(template.sac.actor))
    )
    > 0
  )  # seeds differ
  wider = template.replace(
    sac=template.sac.replace(
      actor=jax.tree.map(
        lambda a: jnp.zeros(a.shape[:-1] + (a.shape[-1] + 1,), a.dtype), template.sac.actor
      )
    )
  )
  with pytest.raises(ValueError, match=r"do not fit this config .*--sac.actor-hidden"):
    checkpoints.restore_networks(tmp_path / "src", wider)
  (tmp_path / "empty").mkdir()
  (tmp_path / "empty" / "config.json").write_text("{}")
  with pytest.raises(FileNotFoundError, match="has no checkpoint to start from"):
    checkpoints.restore_networks(tmp_path / "empty", template)


def test_init_from_widens_to_the_hull_imu_observation(tr, cfg, tmp_path):
  """--init-from a run with the paper's observation into one with the hull's velocity and up
  axis (env.obs_hull_velocity / obs_hull_attitude, 57 numbers): the widened actor and critics
  give the source's outputs for any values of the new entries, the normaliser keeps the
  source's statistics at the old entries (mean 0, variance WIDENED_OBS_VARIANCE at the new),
  new weight rows and their optimiser moments are zero; the reverse (fewer fields) is refused."""
  from dockgrasp_mjx.envs.grasp import env as env_lib

  src = tr.init(jax.random.PRNGKey(21))
  src, _ = run_epochs(tr, src, 1)  # a normaliser with statistics, optimisers with moments
  run = tmp_path / "src"
  checkpoints.save(run, src, with_replay=False)
  (run / "config.json").write_text(json.dumps({"config": dataclasses.asdict(cfg)}))
  wide_env = dataclasses.replace(cfg.env, obs_hull_velocity=True, obs_hull_attitude=True)
  wide = trainer_lib.Trainer(dataclasses.replace(cfg, env=wide_env))
  assert wide.obs_size == 57 and tr.obs_size == 30
  index = env_lib.observation_index(cfg.env, wide_env)
  np.testing.assert_array_equal(index[:10], np.arange(10))  # frame t: the paper's 10 first
  np.testing.assert_array_equal(index[10:20], np.arange(19, 29))  # frame t-1 starts at 19
  got, _ = checkpoints.restore_networks(run, wide.init(jax.random.PRNGKey(22)), wide_env)
  s, g = host(src.sac), host(got.sac)
  x = np.asarray(random_obs(wide, 32, seed=5)) * 4.0  # the new entries anything
  a = np.asarray(jax.random.uniform(jax.random.PRNGKey(6), (32, 5), minval=-1, maxval=1))
  mean_s = tr.nets.actor.apply(s.actor, s.normalizer(jnp.asarray(x[:, index])))[0]
  mean_g = wide.nets.actor.apply(g.actor, g.normalizer(jnp.asarray(x)))[0]
  np.testing.assert_allclose(mean_g, mean_s, rtol=1e-5, atol=1e-5)
  q_s = tr.nets.q(s.critic, s.normalizer(jnp.asarray(x[:, index])), a)
  q_g = wide.nets.q(g.critic, g.normalizer(jnp.asarray(x)), a)
  np.testing.assert_allclose(q_g, q_s, rtol=1e-5, atol=1e-5)
  new = np.setdiff1d(np.arange(57), index)
  np.testing.assert_array_equal(g.normalizer.mean[index], s.normalizer.mean)
  np.testing.assert_array_equal(g.normalizer.m2[index], s.normalizer.m2)
  np.testing.assert_array_equal(g.normalizer.mean[new], 0.0)
  n = float(s.normalizer.count)
  np.testing.assert_allclose(g.normalizer.m2[new] / (n - 1), checkpoints.WIDENED_OBS_VARIANCE)
  first = lambda tree: [  # noqa: E731 - the first kernels: (57, h) actor, (62, h) critics
    v for v in jax.tree.leaves(tree) if np.ndim(v) == 2 and np.shape(v)[0] in (57, 62)
  ]
  kernels = first(g.actor) + first(g.critic) + first(g.actor_opt) + first(g.critic_opt)
  assert len(kernels) >= 2 + 2 * 3  # actor, 2 critics; Adam's mu and nu of each
  for k in kernels:
    np.testing.assert_array_equal(k[new], 0.0)
  with pytest.raises(ValueError, match="lacks hull_lin_vel, hull_ang_vel, hull_up"):
    env_lib.observation_index(wide_env, cfg.env)


def test_checkpoint_keeps_newest_and_rejects_incomplete(tr, tmp_path):
  ts = tr.init(jax.random.PRNGKey(8))
  for _ in range(4):
    ts, _ = tr.epoch(ts)
    checkpoints.save(tmp_path, ts, with_replay=False, keep=2)
  names = [p.name for p in checkpoints.list_checkpoints(tmp_path)]
  assert names == ["epoch_000003", "epoch_000004"]
  assert not (tmp_path / "checkpoints" / "epoch_000001.json").exists()
  last = checkpoints.latest_checkpoint(tmp_path)
  (last.parent / (last.name + ".json")).unlink()  # as if the run died before the sidecar
  with pytest.raises(FileNotFoundError, match="incomplete"):
    checkpoints.restore(last, ts)
  with pytest.raises(FileNotFoundError, match="no checkpoint"):
    checkpoints.restore(tmp_path / "checkpoints" / "epoch_000009", ts)
  assert checkpoints.latest_checkpoint(tmp_path / "nothing") is None
  with pytest.raises(FileNotFoundError, match="no exported policy"):
    checkpoints.load_policy(tmp_path)


def test_resume_equivalence(tr, tmp_path):
  key = jax.random.PRNGKey(11)
  straight, _ = run_epochs(tr, tr.init(key), 3)
  straight = host(straight)

  ts, _ = run_epochs(tr, tr.init(key), 1)
  path = checkpoints.save(tmp_path, ts, with_replay=True)
  del ts
  resumed, had_replay = checkpoints.restore(path, tr.init(jax.random.PRNGKey(999)))
  assert had_replay
  resumed = tr.place(resumed)
  resumed, _ = run_epochs(tr, resumed, 2)
  resumed = host(resumed)
  assert int(resumed.epoch) == 3 and int(resumed.env_steps) == 240
  assert_trees_equal(resumed.sac, straight.sac)
  assert_trees_equal(resumed.replay, straight.replay)
  np.testing.assert_array_equal(resumed.key, straight.key)


# -------------------------------------------------------------------------------------------------
# Run folder and config round trip


def test_train_config_round_trips_through_json(cfg):
  waves = presets.train_preset("smoke", "waves_spectral")
  weighted = dataclasses.replace(
    waves.env.sim.randomize, sea_state_weights=(1.0, 2.0, 1.0, 1.0, 0.5)
  )
  for c in (
    cfg,
    presets.train_preset("cpu"),
    dataclasses.replace(cfg, num_groups=2, final_eval_sea_states=(1,)),
    waves,
    dataclasses.replace(
      waves,
      env=dataclasses.replace(
        waves.env,
        obs_hull_velocity=True,
        sim=dataclasses.replace(waves.env.sim, randomize=weighted),
      ),
    ),
  ):
    d = json.loads(json.dumps(dataclasses.asdict(c)))
    assert config.from_dict(config.TrainConfig, d) == c


# -------------------------------------------------------------------------------------------------
# The CLI end to end


def _cli(*args, timeout=1200):
  env = dict(os.environ, JAX_PLATFORMS="cpu", MPLBACKEND="Agg")
  return subprocess.run(
    [sys.executable, "train.py", *args],
    cwd=REPO,
    env=env,
    capture_output=True,
    text=True,
    timeout=timeout,
  )


@pytest.mark.slow
def test_smoke_cli_end_to_end(tmp_path):
  run = tmp_path / "run"
  r = _cli("--preset", "smoke", "--out", str(run))
  assert r.returncode == 0, r.stderr[-3000:]
  for name in (
    "config.json",
    "metrics.jsonl",
    "policy.msgpack",
    "policy.json",
    "summary.json",
    "learning_curve.png",
  ):
    assert (run / name).is_file(), name
  ckpts = [p.name for p in checkpoints.list_checkpoints(run)]
  assert ckpts == ["epoch_000001", "epoch_000002", "epoch_000003"]
  summary = json.loads((run / "summary.json").read_text())
  assert summary["status"] in ("budget", "target")
  assert summary["env_steps"] == 240 and summary["epochs"] == 3 and summary["grad_steps"] == 56
  assert [row["sea_state"] for row in summary["final_eval"]] == [0, 1, 2]
  rows = [json.loads(line) for line in (run / "metrics.jsonl").read_text().splitlines()]
  assert [row["epoch"] for row in rows] == [1, 2, 3]
  assert [row["env_steps"] for row in rows] == [80, 160, 240]
  saved = json.loads((run / "config.json").read_text())
  # The run records the group count it ran with (one per device; one device in the tests).
  want = dataclasses.replace(presets.train_preset("smoke"), num_groups=1)
  assert config.from_dict(config.TrainConfig, saved["config"]) == want
  assert "--preset smoke" in saved["command"]
  policy_1 = (run / "policy.msgpack").read_bytes()

  # A second run into the same folder without --force is refused.
  r2 = _cli("--preset", "smoke", "--out", str(run))
  assert r2.returncode == 2
  assert "--force" in r2.stderr
  assert (run / "policy.msgpack").read_bytes() == policy_1  # untouched

  # Resume from epoch 2 (the epoch-3 checkpoint removed, as if the run stopped after epoch 2):
  # the continued run reproduces the uninterrupted one's final policy bit for bit.
  import shutil

  shutil.rmtree(run / "checkpoints" / "epoch_000003")
  (run / "checkpoints" / "epoch_000003.json").unlink()
  r3 = _cli("--resume", str(run))
  assert r3.returncode == 0, r3.stderr[-3000:]
  assert "resumed" in r3.stdout and "160 env steps" in r3.stdout
  assert [p.name for p in checkpoints.list_checkpoints(run)][-1] == "epoch_000003"
  rows = [json.loads(line) for line in (run / "metrics.jsonl").read_text().splitlines()]
  assert [row["epoch"] for row in rows] == [1, 2, 3, 3]
  for k in ("critic_loss", "actor_loss", "alpha", "reward", "eval_success"):
    assert rows[3][k] == rows[2][k], k
  assert (run / "policy.msgpack").read_bytes() == policy_1


@pytest.mark.slow
def test_ctrl_c_stops_after_the_epoch_and_nan_keeps_the_last_good_checkpoint(
  tr, cfg, tmp_path, monkeypatch
):
  """A SIGINT during epoch 2 -> the loop saves epoch 2, exports the policy and returns
  'interrupted'; resumed, a NaN critic loss at epoch 4 stops the run naming epoch 3's checkpoint,
  which stays the newest. (Both runs step with the module's compiled epoch, same config; faults
  are injected after it.)"""
  import signal
  import types

  faults = {}

  def run(ts):
    ts, m = tr.epoch(ts)
    fault = faults.get(int(ts.epoch))
    if fault == "sigint":
      os.kill(os.getpid(), signal.SIGINT)
    if fault == "nan":
      m = dict(m, critic_loss=jnp.asarray(jnp.nan))
    return ts, m

  class Faulty(trainer_lib.Trainer):
    def __init__(self, c, devices=None, members=None):
      super().__init__(c, devices, members)
      self.epoch = types.SimpleNamespace(
        lower=lambda ts: types.SimpleNamespace(compile=lambda: run)
      )

  monkeypatch.setattr(loop.trainer_lib, "Trainer", Faulty)
  c = dataclasses.replace(
    cfg,
    max_env_steps=10 * cfg.epoch_env_steps,
    target_success=2.0,
    final_eval_episodes=0,
    eval_every=100,
  )
  out = tmp_path / "run"
  faults[2] = "sigint"
  before = signal.getsignal(signal.SIGINT)  # SIG_IGN when pytest runs as a background job
  s = loop.train(c, out, progress=False)
  assert (s["status"], s["env_steps"], s["epochs"]) == ("interrupted", 2 * c.epoch_env_steps, 2)
  assert checkpoints.latest_checkpoint(out).name == "epoch_000002"
  assert (out / "policy.msgpack").exists()
  assert signal.getsignal(signal.SIGINT) is before  # the previous handler is restored

  faults.clear()
  faults[4] = "nan"
  with pytest.raises(
    loop.TrainingDiverged, match=r"non-finite critic_loss at epoch 4.*epoch_000003"
  ):
    loop.train(c, out, resume=True, progress=False)
  assert checkpoints.latest_checkpoint(out).name == "epoch_000003"

  # A wall-clock budget stops after the epoch that passes it.
  faults.clear()
  s = loop.train(dataclasses.replace(c, max_wall_s=1e-6), tmp_path / "wall", progress=False)
  assert s["status"] == "wall" and s["epochs"] == 1

  # Resuming with new limits trains that run longer and records them; other settings stay.
  s = loop.train(
    c,
    tmp_path / "wall",
    resume=True,
    progress=False,
    resume_limits={"max_wall_s": 0.0, "max_env_steps": 3 * c.epoch_env_steps},
  )
  assert s["status"] == "budget" and s["epochs"] == 3
  body = json.loads((tmp_path / "wall" / "config.json").read_text())
  assert body["config"]["max_env_steps"] == 3 * c.epoch_env_steps
  assert body["config"]["max_wall_s"] == 0.0 and body["config"]["num_envs"] == c.num_envs
  assert body["resumed_with"][0]["limits"]["max_env_steps"] == 3 * c.epoch_env_steps
  with pytest.raises(ValueError, match="only max_env_steps, max_wall_s, target_success may change"):
    loop.train(c, tmp_path / "wall", resume=True, progress=False, resume_limits={"num_envs": 4})


def test_learning_curve_wall_clock_adds_resumed_segments():
  from dockgrasp_mjx.run import reporting

  rows = [{"wall_s": 10.0}, {"wall_s": 20.0}, {"wall_s": 5.0}, {"wall_s": 8.0}, {"wall_s": 1.0}]
  assert reporting.run_wall_clock(rows) == [10.0, 20.0, 25.0, 28.0, 29.0]
  assert reporting.run_wall_clock([]) == []


@pytest.mark.slow
def test_n_step_replay_holds_the_discounted_sums_of_the_one_step_rewards(cfg):
  """No gradient steps, so the n = 1 and n = 3 runs of one seed take the same actions: the
  n = 3 buffer (after the two masked starts of the window) holds, for every start t of the
  epoch, sum_i gamma^i r_(t+i) over the steps left in the episode, in the same order."""
  base = dataclasses.replace(cfg, updates_per_step=0)
  gamma = base.sac.gamma
  bufs = {}
  for n in (1, 3):
    c = dataclasses.replace(base, sac=dataclasses.replace(base.sac, n_step=n))
    t = trainer_lib.Trainer(c)
    ts, _ = t.epoch(t.init(jax.random.PRNGKey(0)))
    bufs[n] = host(ts.replay.data)
  T, E = cfg.env.horizon, cfg.num_envs
  r1 = bufs[1].reward[0, : T * E].reshape(T, E)
  assert np.all(bufs[3].mask[0, : 2 * E] == 0)  # the window's empty starts
  r3 = bufs[3].reward[0, 2 * E : 2 * E + T * E].reshape(T, E)
  want = np.stack([sum(gamma**i * r1[t + i] for i in range(min(3, T - t))) for t in range(T)])
  np.testing.assert_allclose(r3, want, rtol=1e-5, atol=1e-6)
  d3 = bufs[3].discount[0, 2 * E : 2 * E + T * E].reshape(T, E)
  want_d = np.array([gamma ** (min(3, T - t) - 1) for t in range(T)])
  np.testing.assert_allclose(d3, np.broadcast_to(want_d[:, None], (T, E)), rtol=1e-6)
  # (two programs: their physics agree but for the last bits)
  np.testing.assert_allclose(
    bufs[3].obs[0, 2 * E : 2 * E + T * E], bufs[1].obs[0, : T * E], rtol=0, atol=1e-4
  )
