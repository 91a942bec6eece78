"""One vs two XLA devices: the same training run and the same evaluation episodes."""

import os
import pathlib
import subprocess
import sys
import textwrap

import numpy as np
import pytest

REPO = pathlib.Path(__file__).resolve().parents[1]


# -------------------------------------------------------------------------------------------------
# One vs two devices (subprocess with two host devices)
#
# num_groups = 2 on one device and on two (the epoch a shard_map over the devices, the draws of all
# groups made on every device and sliced, the gradient shares summed): the smoke preset, with
# observation normalisation, whose input gains (20-1000 per dim) feed any difference back through
# the policy and the contact dynamics.

TWO_DEVICE_SCRIPT = textwrap.dedent("""
    import dataclasses, sys
    import jax, numpy as np
    from dockgrasp_mjx import presets
    from dockgrasp_mjx.agents.sac import trainer
    assert len(jax.devices()) == 2, jax.devices()
    cfg = dataclasses.replace(presets.train_preset("smoke"), num_groups=2)
    for name, devs in (("one", jax.devices()[:1]), ("two", jax.devices())):
      tr = trainer.Trainer(cfg, devices=devs)
      ts = tr.init(jax.random.PRNGKey(0))
      for _ in range(2):
        ts, m = tr.epoch(ts)
      if name == "two":
        assert ts.replay.data.obs.sharding.num_devices == 2
      leaves = jax.tree.leaves(jax.device_get(ts.sac.actor))
      # The evaluation rollout over the same devices, 7 episodes (padded to 8 on two).
      from dockgrasp_mjx.evaluation import rollouts
      from dockgrasp_mjx.evaluation.policies import actor_policy
      roll = rollouts.make_rollout(tr.env, actor_policy(tr.nets), 10, devices=devs)
      out = roll((ts.sac.actor, ts.sac.normalizer), jax.random.split(jax.random.PRNGKey(3), 7), None)
      np.savez(sys.argv[1] + f"/{name}.npz", *leaves, lift=np.asarray(out[2]),
               dist=np.asarray(out[3]),
               grad_steps=int(ts.sac.grad_steps), obs=np.asarray(ts.replay.data.obs),
               action=np.asarray(ts.replay.data.action), count=float(ts.sac.normalizer.count),
               critic_loss=float(m["critic_loss"]), train_success=float(m["train_success"]))
""")


@pytest.fixture(scope="module")
def two_device_runs(tmp_path_factory):
  out = tmp_path_factory.mktemp("devices")
  env = dict(
    os.environ,
    JAX_PLATFORMS="cpu",
    XLA_FLAGS=os.environ["XLA_FLAGS"] + " --xla_force_host_platform_device_count=2",
  )
  r = subprocess.run(
    [sys.executable, "-c", TWO_DEVICE_SCRIPT, str(out)],
    env=env,
    cwd=REPO,
    capture_output=True,
    text=True,
    timeout=1200,
  )
  assert r.returncode == 0, r.stderr[-3000:]
  return {n: np.load(out / f"{n}.npz") for n in ("one", "two")}


def test_one_and_two_devices_same_streams_and_the_same_run(two_device_runs):
  one, two = two_device_runs["one"], two_device_runs["two"]
  assert int(one["grad_steps"]) == int(two["grad_steps"]) == 36
  assert one["obs"].shape == two["obs"].shape == (2, 1000, 30)
  # The per-group draws do not depend on the devices: the reset observations and the uniform
  # warm-up actions (first 2 steps x 4 envs of each group) are bitwise equal.
  np.testing.assert_array_equal(one["obs"][:, :4], two["obs"][:, :4])
  np.testing.assert_array_equal(one["action"][:, :8], two["action"][:, :8])
  assert float(one["count"]) == float(two["count"]) == 2 * 10 * 8  # normaliser: all groups
  keys = [k for k in one.files if k.startswith("arr_")]
  assert len(keys) == 6  # 3 Dense layers x (kernel, bias)
  diff = max(float(np.abs(one[k] - two[k]).max()) for k in keys)
  # seen: 8.9e-8 on the model before 0.11, 3.5e-5 on the cold-started elliptic contact of 0.11,
  # whose solver carries the devices' rounding further through the contacts
  print(f"one vs two devices: max |actor param difference| = {diff:.3g}")
  for k in keys:
    np.testing.assert_allclose(one[k], two[k], rtol=1e-4, atol=1e-4, err_msg=k)
  # Float32 rounding of the summed gradient shares, carried through two epochs of contacts
  # (seen: 1.2e-5 at most, in 3 of 60,000 entries).
  np.testing.assert_allclose(one["obs"], two["obs"], rtol=0, atol=3e-5)
  np.testing.assert_allclose(one["critic_loss"], two["critic_loss"], rtol=1e-5)
  assert one["train_success"] == two["train_success"]
  # Evaluation: the episodes are independent, so the devices change nothing but the last bits.
  assert one["lift"].shape == two["lift"].shape == (7, 10)
  np.testing.assert_allclose(one["lift"], two["lift"], rtol=0, atol=1e-5)
  np.testing.assert_allclose(one["dist"], two["dist"], rtol=0, atol=1e-5)
  assert (one["lift"][:, -1] > 0.05).sum() == (two["lift"][:, -1] > 0.05).sum()
