"""Behaviour cloning (agents/bc/): its loss by hand, a probe it must fit, and the same loop,
checkpoints, sweep and export paths as SAC, including SAC started from its policy."""

import dataclasses
import json

import jax
import jax.numpy as jnp
import numpy as np
import optax
import pytest

from dockgrasp_mjx import cli, config, presets
from dockgrasp_mjx.agents import registry as agents
from dockgrasp_mjx.agents.sac import losses, replay as replay_lib
from dockgrasp_mjx.run import checkpoints


@pytest.fixture(scope="module")
def smoke_bc():
  cfg = presets.train_preset("smoke")
  return dataclasses.replace(cfg, agent="bc")


@pytest.fixture(scope="module")
def trainer(smoke_bc):
  return agents.of(smoke_bc).trainer(smoke_bc)


def _batch(obs, action, mask):
  z = jnp.zeros(obs.shape[0])
  return replay_lib.Transition(
    obs=obs, action=action, reward=z, discount=z, next_obs=obs, mask=jnp.asarray(mask, jnp.float32)
  )


def test_loss_is_the_masked_squared_error_of_the_actor_mode(trainer):
  ts = trainer.init(jax.random.PRNGKey(0))
  obs = jax.random.normal(jax.random.PRNGKey(1), (4, trainer.obs_size))
  act = jnp.asarray(np.linspace(-0.9, 0.9, 4 * trainer.act_size).reshape(4, -1), jnp.float32)
  mode = np.asarray(losses.policy_mode(trainer.nets, ts.bc.actor, ts.bc.normalizer, obs))
  err = ((mode - np.asarray(act)) ** 2).sum(-1)
  got = float(trainer.loss(ts.bc.actor, ts.bc.normalizer, _batch(obs, act, [1, 1, 0, 1])))
  assert got == pytest.approx((err[0] + err[1] + err[3]) / 3, rel=1e-5)


def test_fits_a_reachable_target_on_a_probe(trainer):
  """Labels the actor can represent exactly (tanh of a linear map of the observation): the
  loss the epoch's update minimises goes from its initial value to ~0."""
  ts = trainer.init(jax.random.PRNGKey(0))
  obs = jax.random.normal(jax.random.PRNGKey(2), (256, trainer.obs_size))
  w = 0.3 * jax.random.normal(jax.random.PRNGKey(3), (trainer.obs_size, trainer.act_size))
  batch = _batch(obs, jnp.tanh(obs @ w), np.ones(256))
  actor, opt, norm = ts.bc.actor, ts.bc.opt, ts.bc.normalizer

  @jax.jit
  def step(actor, opt):
    loss, g = jax.value_and_grad(trainer.loss)(actor, norm, batch)
    upd, opt = trainer.optimizer.update(g, opt, actor)
    return optax.apply_updates(actor, upd), opt, loss

  first = None
  for _ in range(600):
    actor, opt, loss = step(actor, opt)
    first = float(loss) if first is None else first
  assert first > 0.3 and float(loss) < 0.02 * first


def test_train_checkpoint_export_and_sac_from_its_policy(tmp_path):
  run = tmp_path / "bc"
  args = ["train", "--preset", "smoke", "--agent", "bc", "--final-eval-episodes", "0"]
  assert cli.main(args + ["--out", str(run)]) == 0
  saved = json.loads((run / "config.json").read_text())["config"]
  assert saved["agent"] == "bc" and saved["env"]["name"] == "grasp"
  summary = json.loads((run / "summary.json").read_text())
  assert summary["status"] == "budget" and summary["grad_steps"] > 0
  rows = [json.loads(line) for line in (run / "metrics.jsonl").read_text().splitlines()]
  assert all(np.isfinite(r["bc_loss"]) for r in rows)
  _, (actor, normalizer), meta = checkpoints.load_policy(run)
  assert meta["env_steps"] == summary["env_steps"]
  # the checkpoint restores the learner whose policy was exported (what --resume reads)
  cfg = config.load_run(run)[0]
  tr = agents.of(cfg).trainer(cfg)
  ts, _, _ = checkpoints.restore_latest(run, tr.init(jax.random.PRNGKey(1)))
  assert int(ts.env_steps) == summary["env_steps"] and int(ts.grad_steps()) == summary["grad_steps"]
  for a, b in zip(jax.tree.leaves(ts.policy_params()), jax.tree.leaves((actor, normalizer))):
    np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
  # SAC started from the behaviour-cloned policy: its actor and normaliser are the exported ones
  sac_cfg = presets.train_preset("smoke")
  assert checkpoints.source_agent(run) == "bc" != sac_cfg.agent
  sac = agents.of(sac_cfg).trainer(sac_cfg)
  got, steps = checkpoints.start_from_policy(run, sac.init(jax.random.PRNGKey(0)), sac_cfg.env)
  assert steps == summary["env_steps"]
  for a, b in zip(jax.tree.leaves(got.policy_params()), jax.tree.leaves((actor, normalizer))):
    np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


def test_sweep_of_two_seeds(tmp_path):
  out = tmp_path / "sweep"
  args = ["sweep", "--preset", "smoke", "--agent", "bc", "--final-eval-episodes", "0"]
  args += ["--sweep.seeds", "0", "1", "--out"]
  assert cli.main(args + [str(out)]) == 0
  a = checkpoints.load_policy(out / "member_00")[1][0]
  b = checkpoints.load_policy(out / "member_01")[1][0]
  diff = [
    float(np.abs(np.asarray(x) - np.asarray(y)).max())
    for x, y in zip(*map(jax.tree.leaves, (a, b)))
  ]
  assert max(diff) > 0  # different seeds, different actors


def test_config_checks():
  with pytest.raises(ValueError, match="bc.action_noise must be >= 0"):
    config.BCConfig(action_noise=-0.1).validate()
  with pytest.raises(ValueError, match="bc.learning_rate must be > 0"):
    config.BCConfig(batch_size=0).validate()
