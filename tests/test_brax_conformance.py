"""DockGraspEnv under brax's own machinery (brax Env API conformance): a step keeps the metrics
and info keys that wrappers put into the state (its pytree structure, the carry of brax's
lax.scan), brax's training wrappers and EvalWrapper run through brax's `acting.Evaluator`, and
brax's PPO `train` runs to the end on the static scene.

Under brax's EpisodeWrapper, which keeps its step count in the env's own `info["steps"]`, the
count advances twice per step (benchmarks/brax_sac.py, BraxTaskAdapter); the assertions here hold
either way (eval/avg_episode_length is the wrapper's count at an episode's done step)."""

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from brax.envs.wrappers import training as brax_training
from brax.training import acting
from brax.training.agents.ppo import networks as ppo_networks, train as ppo

from dockgrasp_mjx import config
from dockgrasp_mjx.envs.grasp import env as env_lib, rewards

E = 6  # brax's episode_length (control steps); the env's own horizon (100) is not reached
# The env's own metric keys (reset and step return these and nothing else).
OWN_METRICS = {f"reward/{k}" for k in rewards.TERMS} | {"success", "distance", "lift_m", "grasped"}


@pytest.fixture(scope="module")
def env():
  return env_lib.DockGraspEnv(config.EnvConfig())


def constant_policy(action):
  """brax's eval_policy_fn: params -> policy(obs, key) -> (actions, extras); the same action for
  every env."""
  return lambda obs, key: (jnp.broadcast_to(action, obs.shape[:-1] + action.shape), {})


def test_step_keeps_the_keys_a_caller_put_into_metrics_and_info(env):
  a = jnp.array([0.5, -0.3, -1.0, 0.2, 1.0])

  @jax.jit
  def run(key):
    s0 = env.reset(key)
    # What wrappers add (EvalWrapper's metrics["reward"], a nested dict like EpisodeWrapper's
    # info["episode_metrics"], AutoResetWrapper's info["first_obs"]), and stale values under the
    # env's own keys, which the step must overwrite.
    x0 = s0.replace(
      metrics=dict(s0.metrics, reward=jnp.float32(3.5), success=jnp.float32(7.0), distance=-1.0),
      info=dict(
        s0.info,
        episode_metrics={"sum_reward": jnp.float32(2.0), "length": jnp.float32(4.0)},
        first_obs=s0.obs + 1.0,
        success=jnp.float32(9.0),
      ),
    )
    return s0, x0, env.step(x0, a)

  s0, x0, x1 = jax.device_get(run(jax.random.PRNGKey(0)))
  assert set(s0.metrics) == OWN_METRICS
  # Same tree, shapes and dtypes as the input state: a valid lax.scan carry.
  assert jax.tree_util.tree_structure(x1) == jax.tree_util.tree_structure(x0)
  shapes = lambda t: jax.tree.map(lambda v: (np.shape(v), np.asarray(v).dtype), t)
  assert shapes(x1.metrics) == shapes(x0.metrics) and shapes(x1.info) == shapes(x0.info)
  # The caller's keys come back unchanged ...
  assert float(x1.metrics["reward"]) == 3.5
  assert x1.info["episode_metrics"] == {"sum_reward": 2.0, "length": 4.0}
  np.testing.assert_array_equal(x1.info["first_obs"], np.asarray(s0.obs) + 1.0)
  # ... and the env's own keys hold this step's values, not the stale ones.
  m, sl = x1.metrics, env_lib.obs_slices()
  assert int(x1.info["steps"]) == 1 and float(x1.info["success"]) == 0.0
  assert float(x1.info["truncation"]) == 0.0 and float(x1.done) == 0.0
  assert float(m["success"]) == 0.0 and float(m["grasped"]) == 0.0
  distance = float(x1.obs[sl["distance"]][0])  # frame t of the new observation
  assert float(m["distance"]) == distance and 0.05 < distance < 1.0
  assert float(x1.obs[10 + sl["distance"].start]) == float(s0.obs[sl["distance"]][0])  # t-1
  cfg = env.cfg.reward
  reach = cfg.reach_scale * (1.0 - np.tanh(cfg.reach_sharpness * distance))
  np.testing.assert_allclose(m["reward/reach"], reach, rtol=1e-6)
  np.testing.assert_allclose(m["lift_m"], x1.obs[sl["p_cube"]][2] - env.rest_z(), atol=1e-6)
  np.testing.assert_allclose(x1.reward, sum(m[f"reward/{k}"] for k in rewards.TERMS), rtol=1e-6)
  assert float(x1.reward) > 0.0  # reach and orient are positive


def test_brax_training_wrappers_and_evaluator_run(env):
  wrapped = brax_training.wrap(env, episode_length=E, action_repeat=1)
  evaluator = acting.Evaluator(
    wrapped,
    constant_policy,
    num_eval_envs=2,
    episode_length=E,
    action_repeat=1,
    key=jax.random.PRNGKey(1),
  )
  m = evaluator.run_evaluation(jnp.array([0.5, -0.3, -1.0, 0.2, 1.0]), training_metrics={})
  names = OWN_METRICS | {"reward"}  # EvalWrapper's metrics["reward"] survived every step
  episode = {k for k in m if k.startswith("eval/episode_")}
  assert episode == {f"eval/episode_{n}{s}" for n in names for s in ("", "_std")}
  assert all(np.all(np.isfinite(v)) for v in m.values())
  assert float(m["eval/avg_episode_length"]) == E
  # The EvalWrapper's per-episode reward sum is the sum of the env's reward terms.
  terms = sum(float(m[f"eval/episode_reward/{k}"]) for k in rewards.TERMS)
  np.testing.assert_allclose(float(m["eval/episode_reward"]), terms, rtol=1e-5)
  cfg = env.cfg.reward
  assert 0.0 < float(m["eval/episode_reward/reach"]) <= E * cfg.reach_scale
  assert 0.0 < float(m["eval/episode_reward/orient"]) <= E * cfg.orient_scale


def _device_put_replicated(x, devices):
  """Stand-in for `jax.device_put_replicated` (removed in jax 0.10; brax 0.14.2's PPO places its
  initial training state with it): each leaf stacked len(devices) times along a new leading
  axis, one slice per device, sharded on a mesh of PPO's pmap axis name as jax's pmap builds it
  (benchmarks/brax_sac.py, install_jax_shims, says why the name matters)."""
  devices = list(devices)
  mesh = jax.sharding.Mesh(np.array(devices), (ppo._PMAP_AXIS_NAME,))
  sharding = jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec(ppo._PMAP_AXIS_NAME))

  def one(a):
    a = jnp.asarray(a)
    return jax.device_put(jnp.broadcast_to(a, (len(devices),) + a.shape), sharding)

  return jax.tree.map(one, x)


def test_brax_ppo_train_runs_to_the_end(env, monkeypatch):
  if not hasattr(jax, "device_put_replicated"):
    monkeypatch.setattr(jax, "device_put_replicated", _device_put_replicated, raising=False)
  progress = []
  network_factory = functools.partial(
    ppo_networks.make_ppo_networks, policy_hidden_layer_sizes=(8,), value_hidden_layer_sizes=(8,)
  )
  make_policy, params, metrics = ppo.train(
    env,
    num_timesteps=200,
    num_envs=4,
    episode_length=E,
    unroll_length=5,
    batch_size=4,
    num_minibatches=1,
    num_updates_per_batch=1,
    # One evaluation, after training (the same Evaluator code as with more). With num_evals=2
    # brax also evaluates before training: that first call's state is its single-device reset
    # state, the second's the first's output, which carries the mesh sharding of PPO's params,
    # so its jitted evaluation compiles twice (~20 s more on 2 CPU cores).
    num_evals=1,
    num_eval_envs=2,
    network_factory=network_factory,
    seed=0,
    progress_fn=lambda step, m: progress.append((step, m)),
  )
  # The evaluation after the 200 env steps (one epoch of 10 training steps of 4 envs x 5 steps).
  assert [step for step, _ in progress] == [200]
  assert metrics is progress[-1][1]
  assert float(metrics["eval/avg_episode_length"]) == E
  assert "training/total_loss" in metrics and "eval/episode_reward" in metrics
  assert all(np.all(np.isfinite(v)) for v in metrics.values())
  obs = jnp.full(env.observation_size, 0.1)
  action, _ = make_policy(params, deterministic=True)(obs, jax.random.PRNGKey(3))
  assert action.shape == (env_lib.ACTION_SIZE,) and np.all(np.abs(np.asarray(action)) <= 1.0)
