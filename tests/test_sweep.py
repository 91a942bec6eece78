"""Sweeps: the members axis of the one training loop (run/loop.py, run/sweep.py)."""

import dataclasses
import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from test_trainer import assert_trees_equal, host, random_obs, run_epochs

from dockgrasp_mjx import config
from dockgrasp_mjx.agents.sac import losses
from dockgrasp_mjx.run import checkpoints, loop


def test_sweep_is_the_one_loop_with_a_members_axis(tr, cfg, tmp_path):
  """A vmapped 3-member CPU sweep (seeds 0, 1, 2) trains two epochs through the same host loop as
  a single run: every member gets metrics.jsonl, TensorBoard, its policy and SAC state; member 0
  is the plain seed-0 run; the members differ (resume: the slow test below).

  This is also the check that the CPU sweep does not hang: its first epoch includes the vmapped
  epoch's compile (minutes on 2 cores) and the warm-up's gradient steps, which under vmap run in
  every epoch (a batched lax.cond computes both branches); the loop now compiles ahead of time
  and says so before the first epoch."""
  from dockgrasp_mjx.run import sweep

  out = tmp_path / "sweep"
  two = dataclasses.replace(cfg, max_env_steps=2 * cfg.epoch_env_steps, final_eval_episodes=0)
  s = loop.train(two, out, sweep=config.SweepConfig(seeds=(0, 1, 2)), progress=False)
  assert s["status"] == "budget" and s["epochs"] == 2 and len(s["members"]) == 3
  assert [m["seed"] for m in s["members"]] == [0, 1, 2]
  saved = json.loads((out / "config.json").read_text())
  assert saved["sweep"]["seeds"] == [0, 1, 2]
  assert checkpoints.latest_checkpoint(out).name == "epoch_000002"  # the stacked state
  for i in range(3):
    d = sweep.member_dir(out, i)
    rows = [json.loads(line) for line in (d / "metrics.jsonl").read_text().splitlines()]
    assert [r["epoch"] for r in rows] == [1, 2]
    assert all(np.isfinite(r["critic_loss"]) for r in rows)
    assert (d / "tb").is_dir() and (d / "learning_curve.png").is_file()
    assert checkpoints.latest_checkpoint(d).name == "epoch_000002"
    meta = checkpoints.policy_meta(d)
    assert meta["sweep_member"]["seed"] == i and meta["epoch"] == 2
  for name in ("members.csv", "summary.md", "summary.csv", "summary.json"):
    assert (out / name).is_file(), name

  plain, _ = run_epochs(tr, tr.init(jax.random.PRNGKey(0)), 2)
  obs = random_obs(tr)
  ref = np.asarray(losses.policy_mode(tr.nets, plain.sac.actor, plain.sac.normalizer, obs))
  acts = []
  for i in range(3):
    nets, params, _ = checkpoints.load_policy(sweep.member_dir(out, i))
    acts.append(np.asarray(losses.policy_mode(nets, params[0], params[1], obs)))
  # vmapped vs plain arithmetic, carried through two epochs of contacts (seen: 3.2e-4)
  np.testing.assert_allclose(acts[0], ref, rtol=0, atol=1e-3)
  assert np.abs(acts[0] - acts[1]).max() > 1e-2 and np.abs(acts[1] - acts[2]).max() > 1e-2

  with pytest.raises(FileExistsError, match="--force"):
    loop.train(two, out, sweep=config.SweepConfig(seeds=(0, 1, 2)), progress=False)


def test_sweep_members_start_from_their_own_sources_and_keep_the_sweeps_settings(tr, tmp_path):
  """--init-from a sweep folder: member i gets member_NN's networks, temperature and normaliser,
  but this sweep's learning rate, gamma and its own fresh key; one run folder serves all members;
  a member-count mismatch or a missing folder is an error naming the fix."""
  from dockgrasp_mjx.run import sweep

  srcs = []
  for i, seed in enumerate((5, 6)):
    src = tr.init(jax.random.PRNGKey(seed))
    src = src.replace(sac=src.sac.replace(log_alpha=src.sac.log_alpha + 0.25 * (i + 1)))
    checkpoints.save(tmp_path / "src" / f"member_{i:02d}", src, with_replay=False)
    srcs.append(host(src))
  keys = jnp.stack([jax.random.PRNGKey(0), jax.random.PRNGKey(1)])
  fresh = jax.jit(jax.vmap(tr.init_state))(keys, jnp.array([1e-3, 2e-3], jnp.float32))
  fresh = fresh.replace(
    sac=fresh.sac.replace(hyper=fresh.sac.hyper.replace(gamma=jnp.array([0.9, 0.95], jnp.float32)))
  )
  ts, used = sweep.start_members_from(tmp_path / "src", fresh, 2)
  assert [p.name for p in used] == ["member_00", "member_01"]
  for i in range(2):
    got = host(jax.tree.map(lambda a, i=i: a[i], ts))
    for part in ("actor", "critic", "target", "log_alpha", "normalizer"):
      assert_trees_equal(getattr(got.sac, part), getattr(srcs[i].sac, part))
    assert float(got.sac.actor_opt.hyperparams["learning_rate"]) == np.float32((1e-3, 2e-3)[i])
    assert float(got.sac.critic_opt.hyperparams["learning_rate"]) == np.float32((1e-3, 2e-3)[i])
    assert float(got.sac.hyper.gamma) == np.float32((0.9, 0.95)[i])
    np.testing.assert_array_equal(got.key, np.asarray(fresh.key[i]))
  assert not np.array_equal(np.asarray(ts.sac.log_alpha[0]), np.asarray(ts.sac.log_alpha[1]))

  one = tmp_path / "src" / "member_01"
  assert sweep.member_sources(one, 3) == [one] * 3
  with pytest.raises(ValueError, match="has 2 members, this sweep has 3"):
    sweep.member_sources(tmp_path / "src", 3)
  with pytest.raises(FileNotFoundError, match="does not exist"):
    sweep.member_sources(tmp_path / "nope", 2)


@pytest.mark.slow
def test_a_resumed_sweep_trains_on_from_its_checkpoint(cfg, tmp_path):
  """A 3-member sweep of two epochs, resumed with a larger budget, trains its third epoch; every
  member's metrics.jsonl goes on."""
  from dockgrasp_mjx.run import sweep

  out = tmp_path / "sweep"
  two = dataclasses.replace(cfg, max_env_steps=2 * cfg.epoch_env_steps, final_eval_episodes=0)
  loop.train(two, out, sweep=config.SweepConfig(seeds=(0, 1, 2)), progress=False)
  s = loop.train(
    two, out, resume=True, progress=False, resume_limits={"max_env_steps": 3 * cfg.epoch_env_steps}
  )
  assert s["status"] == "budget" and s["epochs"] == 3
  for i in range(3):
    rows = sweep.member_dir(out, i) / "metrics.jsonl"
    assert [json.loads(x)["epoch"] for x in rows.read_text().splitlines()] == [1, 2, 3]
