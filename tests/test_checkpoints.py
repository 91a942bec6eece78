"""Damaged checkpoints and exported policies: resume falls back to the newest checkpoint that
loads, with one line per damaged one; a damaged policy gives one ValueError naming the file.

The state is a real TrainerState of small networks (32 x 32) and a 64-slot replay buffer, built
without the environment (no MJX compile): the tests take seconds each.
"""

import gc
import json
import logging
import os
import pathlib
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from dockgrasp_mjx import config
from dockgrasp_mjx.agents.sac import losses, replay as replay_lib, trainer
from dockgrasp_mjx.envs.grasp.env import ACTION_SIZE, observation_size
from dockgrasp_mjx.run import checkpoints

CFG = config.TrainConfig(sac=config.SACConfig(actor_hidden=(32, 32), critic_hidden=(32, 32)))
OBS = observation_size(CFG.env)
CAPACITY = 64


def make_state(seed: int, epoch: int) -> trainer.TrainerState:
  """A TrainerState whose networks and replay contents differ from seed to seed."""
  k_sac, k_run, k_obs = jax.random.split(jax.random.PRNGKey(seed), 3)
  nets = losses.make_nets(CFG.sac, ACTION_SIZE)
  sac = losses.init(nets, CFG.sac, k_sac, OBS, ACTION_SIZE)
  rep = replay_lib.init(CAPACITY, OBS, ACTION_SIZE)
  rep = rep.replace(data=rep.data.replace(obs=jax.random.normal(k_obs, rep.data.obs.shape)))
  rep = jax.tree.map(lambda x: x[None], rep)  # one group
  return trainer.TrainerState(
    sac=sac,
    replay=rep,
    key=k_run,
    env_steps=jnp.int32(100 * epoch),
    epoch=jnp.int32(epoch),
  )


def host(tree):
  return jax.tree.map(lambda x: np.array(x, copy=True), jax.device_get(tree))


def assert_trees_equal(a, b):
  la, ta = jax.tree.flatten(host(a))
  lb, tb = jax.tree.flatten(host(b))
  assert ta == tb
  for x, y in zip(la, lb):
    np.testing.assert_array_equal(x, y)


def truncate_data(ckpt: pathlib.Path) -> None:
  """Cuts every array-data file of an orbax checkpoint to half its length (a write that died)."""
  files = [
    pathlib.Path(r) / f for r, _, fs in os.walk(ckpt) for f in fs if pathlib.Path(r).name == "d"
  ]
  assert files
  for f in files:
    b = f.read_bytes()
    f.write_bytes(b[: len(b) // 2])


@pytest.fixture
def run(tmp_path):
  """A run folder with checkpoints of epochs 1 and 2 (different seeds); returns (folder, states)."""
  states = {e: make_state(seed=e, epoch=e) for e in (1, 2)}
  refs = {e: host(ts) for e, ts in states.items()}
  for ts in states.values():
    checkpoints.save(tmp_path, ts, with_replay=True)
  return tmp_path, refs


def test_restore_latest_loads_the_newest_quietly(run):
  run_dir, refs = run
  lines = []
  ts, path, had_replay = checkpoints.restore_latest(run_dir, make_state(9, 0), log=lines.append)
  assert path == run_dir / "checkpoints" / "epoch_000002" and had_replay
  assert_trees_equal(ts, refs[2])
  assert lines == []


def test_restore_latest_falls_back_past_a_truncated_checkpoint(run, capfd):
  run_dir, refs = run
  newest = run_dir / "checkpoints" / "epoch_000002"
  truncate_data(newest)
  capfd.readouterr()
  absl_level = logging.getLogger("absl").level
  lines = []
  ts, path, had_replay = checkpoints.restore_latest(run_dir, make_state(9, 0), log=lines.append)
  assert path == run_dir / "checkpoints" / "epoch_000001" and had_replay
  assert_trees_equal(ts, refs[1])
  assert len(lines) == 2, lines
  damaged, fell_back = lines
  assert damaged.startswith(f"checkpoint {newest} is damaged (")
  assert damaged.endswith("); moved to damaged_epoch_000002; trying an earlier one")
  # Moved aside, kept whole for inspection, and out of the next resume's way.
  aside = run_dir / "checkpoints" / "damaged_epoch_000002"
  assert not newest.exists() and aside.is_dir() and aside.with_name(aside.name + ".json").exists()
  assert [p.name for p in checkpoints.list_checkpoints(run_dir)] == ["epoch_000001"]
  # One short line: the root cause, not orbax's message with the whole TensorStore spec.
  assert (
    "\n" not in damaged and len(damaged) < len(str(newest)) + 360 and "TensorStore(" not in damaged
  )
  assert "Error reading" in damaged or "OUT_OF_RANGE" in damaged or "DATA_LOSS" in damaged
  assert fell_back == (
    f"resuming from {run_dir / 'checkpoints' / 'epoch_000001'}, the newest checkpoint that "
    "loads (1 newer damaged)"
  )
  err = capfd.readouterr().err
  assert "Traceback" not in err and "tensorstore" not in err.lower(), err
  assert logging.getLogger("absl").level == absl_level  # the silencing is undone


def test_a_damaged_newest_checkpoint_resumed_twice_is_rewritten_and_read_once(run):
  """Damaged, moved aside, trained again (the epoch's checkpoint written anew), resumed: the new
  one loads quietly; damaged once more, it goes aside under a second name."""
  run_dir, refs = run
  ck = run_dir / "checkpoints"
  truncate_data(ck / "epoch_000002")
  lines = []
  _, path, _ = checkpoints.restore_latest(run_dir, make_state(9, 0), log=lines.append)
  assert path == ck / "epoch_000001" and len(lines) == 2
  again = make_state(seed=5, epoch=2)  # epoch 2 trained anew from epoch 1
  assert checkpoints.save(run_dir, again, with_replay=True) == ck / "epoch_000002"
  lines = []
  ts, path, _ = checkpoints.restore_latest(run_dir, make_state(9, 0), log=lines.append)
  assert path == ck / "epoch_000002" and lines == []
  assert_trees_equal(ts, host(again))
  truncate_data(ck / "epoch_000002")
  lines = []
  _, path, _ = checkpoints.restore_latest(run_dir, make_state(9, 0), log=lines.append)
  assert path == ck / "epoch_000001" and "moved to damaged_epoch_000002_2" in lines[0]
  names = sorted(p.name for p in ck.iterdir() if p.is_dir())
  assert names == ["damaged_epoch_000002", "damaged_epoch_000002_2", "epoch_000001"]


def test_restore_latest_all_damaged_is_one_line(run):
  run_dir, _ = run
  ck = run_dir / "checkpoints"
  truncate_data(ck / "epoch_000002")
  (ck / "epoch_000001.json").unlink()  # as if the run died before the sidecar
  lines = []
  with pytest.raises(FileNotFoundError) as e:
    checkpoints.restore_latest(run_dir, make_state(9, 0), log=lines.append)
  msg = str(e.value)
  assert msg == (
    f"none of the 2 checkpoints in {ck} loads; start the run again (dockgrasp train --out "
    f"{run_dir} --force) or a new one with --init-from another run"
  )
  assert len(lines) == 2, lines
  assert lines[0].startswith(f"checkpoint {ck / 'epoch_000002'} is damaged (")
  assert lines[0].endswith("); moved to damaged_epoch_000002; trying an earlier one")
  assert lines[1] == (
    f"checkpoint {ck / 'epoch_000001'} is damaged (no epoch_000001.json: it was not finished); "
    "moved to damaged_epoch_000001; no earlier one"
  )
  assert checkpoints.list_checkpoints(run_dir) == []
  with pytest.raises(FileNotFoundError, match=r"^no checkpoint in .*nothing/checkpoints to resume"):
    checkpoints.restore_latest(run_dir / "nothing", make_state(9, 0), log=lines.append)


def test_quiet_libraries_hides_their_logs_not_ours(run, monkeypatch, caplog):
  """What orbax logs (through absl) while a checkpoint is tried is dropped; our line is not."""
  run_dir, _ = run
  real = checkpoints.restore

  def noisy(path, ts_template):
    logging.getLogger("absl").error("orbax wall of text")
    logging.getLogger("orbax.checkpoint").error("more of it")
    if path.name == "epoch_000002":
      raise ValueError("DATA_LOSS: bad manifest\nsecond line")
    return real(path, ts_template)

  monkeypatch.setattr(checkpoints, "restore", noisy)
  lines = []
  with caplog.at_level(logging.DEBUG):
    _, path, _ = checkpoints.restore_latest(run_dir, make_state(9, 0), log=lines.append)
    logging.getLogger("absl").error("after the attempt")
  assert path.name == "epoch_000001"
  theirs = [r.getMessage() for r in caplog.records if r.name.startswith(("absl", "orbax"))]
  assert theirs == ["after the attempt"]
  assert lines[0] == (
    f"checkpoint {run_dir / 'checkpoints' / 'epoch_000002'} is damaged (DATA_LOSS: bad manifest); "
    "moved to damaged_epoch_000002; trying an earlier one"
  )


def test_failed_restores_leave_no_reads_behind(run, monkeypatch):
  """A restore that fails (truncated data; networks of other sizes) raises once and leaves no
  tensorstore read to complete into orbax's closed event loop ("RuntimeError: Event loop is
  closed", a PytestUnraisableExceptionWarning); a misfit is found before any read and named."""
  run_dir, _ = run
  unraisable = []
  monkeypatch.setattr(sys, "unraisablehook", lambda u: unraisable.append(repr(u.exc_value)))
  truncate_data(run_dir / "checkpoints" / "epoch_000002")
  with pytest.raises(ValueError, match="OUT_OF_RANGE|DATA_LOSS"):
    checkpoints.restore(run_dir / "checkpoints" / "epoch_000002", make_state(9, 0))
  t = make_state(9, 0)
  wider = t.replace(
    sac=t.sac.replace(
      actor=jax.tree.map(lambda a: jnp.zeros(a.shape[:-1] + (a.shape[-1] + 1,)), t.sac.actor)
    )
  )
  with pytest.raises(
    ValueError, match=r"\(sac\.actor\.params\.\S+ is \(\d+,\) there, \(\d+,\) here\)"
  ):
    checkpoints.restore_networks(run_dir / "checkpoints" / "epoch_000001", wider)
  time.sleep(0.5)  # reads still in flight would complete meanwhile
  gc.collect()
  assert unraisable == []


# -------------------------------------------------------------------------------------------------
# The exported policy


@pytest.fixture
def policy(tmp_path):
  ts = make_state(3, 1)
  mp = checkpoints.export_policy(tmp_path, ts, CFG)
  return mp, ts


def test_policy_round_trip_is_exact(policy):
  mp, ts = policy
  _, (actor, normalizer), meta = checkpoints.load_policy(mp, OBS, ACTION_SIZE)
  assert_trees_equal((actor, normalizer), (ts.sac.actor, ts.sac.normalizer))
  assert meta["env_steps"] == 100 and meta["obs_size"] == OBS


@pytest.mark.parametrize("damage", ["truncated", "garbage", "other sizes"])
def test_damaged_policy_msgpack_names_the_file(policy, damage):
  mp, ts = policy
  if damage == "truncated":
    mp.write_bytes(mp.read_bytes()[:-100])
  elif damage == "garbage":
    mp.write_bytes(b"\x00not msgpack at all" * 10)
  else:  # a whole msgpack of another policy: arrays of other sizes
    meta = json.loads(mp.with_name("policy.json").read_text())
    meta["actor_hidden"] = [16, 16]
    mp.with_name("policy.json").write_text(json.dumps(meta))
  with pytest.raises(ValueError) as e:
    checkpoints.load_policy(mp)
  msg = str(e.value)
  assert "\n" not in msg
  assert msg.startswith(f"policy file {mp} is damaged (")
  # No config.json beside it: not a run folder, so the fix is the general one.
  assert msg.endswith(
    "re-export it from its run (dockgrasp train --resume RUN --max-env-steps N, N its env "
    "steps), or git checkout it if it is a shipped policy"
  )
  if damage == "other sizes":
    assert "(its arrays do not have the sizes that policy.json gives)" in msg


def test_damaged_policy_in_a_run_folder_gives_the_resume_command(policy):
  mp, ts = policy
  run_dir = mp.parent
  (run_dir / "config.json").write_text("{}")
  checkpoints.save(run_dir, ts.replace(env_steps=jnp.int32(4321)), with_replay=False)
  mp.write_bytes(mp.read_bytes()[: len(mp.read_bytes()) // 2])
  with pytest.raises(ValueError) as e:
    checkpoints.load_policy(run_dir)
  assert str(e.value).endswith(
    f"re-export it: dockgrasp train --resume {run_dir} --max-env-steps 4321 (trains no "
    "further), or use the run's checkpoints"
  )


def test_damaged_policy_json(policy):
  mp, _ = policy
  meta_path = mp.with_name("policy.json")
  good = json.loads(meta_path.read_text())
  meta_path.write_text(meta_path.read_text()[:50])
  for call in (checkpoints.policy_meta, checkpoints.load_policy):
    with pytest.raises(ValueError, match=r"^policy file .*policy\.json is damaged \(not JSON: "):
      call(mp)
  del good["obs_size"], good["env"]
  meta_path.write_text(json.dumps(good))
  with pytest.raises(ValueError, match=r"policy\.json is damaged \(no obs_size, env\); re-export"):
    checkpoints.policy_meta(mp.parent)


def test_ship_keeps_the_networks_drops_the_replay_and_replaces_nothing(run, tmp_path):
  run_dir, refs = run
  checkpoints.export_policy(run_dir, make_state(2, 2), CFG)
  out = tmp_path / "shipped"
  ckpt = checkpoints.ship(run_dir, out)
  assert ckpt == out / "checkpoints" / "epoch_000002"
  assert (out / "policy.msgpack").exists() and not (tmp_path / "shipped.partial").exists()
  assert json.loads((out / "checkpoints" / "epoch_000002.json").read_text())["with_replay"] is False
  ts, path, had_replay = checkpoints.restore_latest(out, make_state(9, 0))
  assert path == ckpt and not had_replay
  assert_trees_equal(ts.sac, refs[2].sac)  # the networks, optimisers and temperature
  assert_trees_equal(ts.replay, make_state(9, 0).replay)  # the template's buffer, not the run's
  with pytest.raises(FileExistsError, match="nothing was replaced"):
    checkpoints.ship(run_dir, out)
  with pytest.raises(FileNotFoundError, match="train it first"):
    checkpoints.ship(tmp_path / "empty", tmp_path / "other")
