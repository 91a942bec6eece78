"""Checkpoints of the full training state (orbax) and the small exported policy.

Run folder layout:
  config.json               the TrainConfig (+ command line)
  checkpoints/epoch_NNNNNN  orbax checkpoints of TrainerState (replay optional); orbax writes to a
                            temporary folder and renames it, so a checkpoint is whole or absent
  policy.msgpack            actor params + observation normaliser (flax msgpack)
  policy.json               what is needed to rebuild the actor: sizes, env config, provenance
"""

from __future__ import annotations

import dataclasses
import json
import pathlib
import re

import jax
import jax.numpy as jnp
import numpy as np
import orbax.checkpoint as ocp
from flax import serialization

from dockgrasp_mjx import config
from dockgrasp_mjx.run import distributed
from dockgrasp_mjx.sac import losses, networks

CKPT_DIR = "checkpoints"
_CKPT_RE = re.compile(r"^epoch_(\d{6})$")


def list_checkpoints(run_dir: pathlib.Path) -> list[pathlib.Path]:
  d = pathlib.Path(run_dir) / CKPT_DIR
  if not d.is_dir():
    return []
  return sorted(p for p in d.iterdir() if p.is_dir() and _CKPT_RE.match(p.name))


def latest_checkpoint(run_dir: pathlib.Path) -> pathlib.Path | None:
  c = list_checkpoints(run_dir)
  return c[-1] if c else None


def _payload(ts, with_replay: bool) -> dict:
  out = {"sac": ts.sac, "key": ts.key, "env_steps": ts.env_steps, "epoch": ts.epoch}
  if with_replay:
    out["replay"] = ts.replay
  return out


def save(run_dir: pathlib.Path, ts, with_replay: bool, keep: int = 3) -> pathlib.Path:
  """Saves TrainerState `ts` as checkpoints/epoch_NNNNNN (keeps the newest `keep`)."""
  path = (pathlib.Path(run_dir) / CKPT_DIR / f"epoch_{int(ts.epoch):06d}").resolve()
  exists = path.exists()
  # Several processes: all must look before any writes, and all take part in orbax's save.
  distributed.barrier(f"checkpoint {path.name}")
  if exists:
    return path
  ckpt = ocp.StandardCheckpointer()
  ckpt.save(path, _payload(ts, with_replay))
  ckpt.wait_until_finished()
  if distributed.is_primary():
    atomic_write(
      _sidecar(path),
      json.dumps({"with_replay": with_replay, "env_steps": int(ts.env_steps)}).encode(),
    )
    for old in list_checkpoints(run_dir)[:-keep]:
      _rmtree(old)
      _sidecar(old).unlink(missing_ok=True)
  distributed.barrier(f"checkpoint {path.name} done")
  return path


def _sidecar(path: pathlib.Path) -> pathlib.Path:
  return path.with_name(path.name + ".json")


def _rmtree(p: pathlib.Path) -> None:
  import shutil

  shutil.rmtree(p, ignore_errors=True)


def _complete_checkpoint(path: pathlib.Path) -> tuple[pathlib.Path, dict]:
  """A checkpoints/epoch_* folder, resolved, and its sidecar; errors name the fix."""
  path = pathlib.Path(path).resolve()
  if not path.is_dir():
    raise FileNotFoundError(
      f"no checkpoint at {path}; pass a run folder or checkpoints/epoch_* folder"
    )
  side = _sidecar(path)
  if not side.exists():
    raise FileNotFoundError(f"checkpoint {path} is incomplete (no {side.name}); use an earlier one")
  return path, json.loads(side.read_text())


def restore(path: pathlib.Path, ts_template):
  """Restores a checkpoint into the structure (and shardings) of `ts_template`.

  The replay buffer is restored when the checkpoint holds one; otherwise the template's (empty)
  buffer is kept. Returns (ts, replay_restored).
  """
  path, side = _complete_checkpoint(path)
  with_replay = bool(side["with_replay"])
  target = jax.tree.map(ocp.utils.to_shape_dtype_struct, _payload(ts_template, with_replay))
  got = ocp.StandardCheckpointer().restore(path, target)
  ts = ts_template.replace(
    sac=got["sac"], key=got["key"], env_steps=got["env_steps"], epoch=got["epoch"]
  )
  if with_replay:
    ts = ts.replace(replay=got["replay"])
  return ts, with_replay


def restore_networks(path: pathlib.Path, ts_template):
  """The SAC state (actor, critics and their targets, alpha, optimisers, normaliser) of another
  run's checkpoint in `ts_template`, whose counters, key, replay and envs stay fresh: training
  `--init-from` a run, e.g. wave-aware training that starts from the static-scene agent.
  `path`: a run folder (its newest checkpoint) or a checkpoints/epoch_* folder. Returns
  (ts, env_steps of the source)."""
  path = pathlib.Path(path)
  if (path / CKPT_DIR).is_dir() or (path / "config.json").exists():
    last = latest_checkpoint(path)
    if last is None:
      raise FileNotFoundError(
        f"{path} has no checkpoint to start from; pass a run folder with "
        "checkpoints/epoch_* (an exported policy.msgpack holds the actor only)"
      )
    path = last
  path, side = _complete_checkpoint(path)
  target = jax.tree.map(ocp.utils.to_shape_dtype_struct, {"sac": ts_template.sac})
  try:
    got = ocp.PyTreeCheckpointer().restore(
      path,
      args=ocp.args.PyTreeRestore(
        item=target,
        restore_args=ocp.checkpoint_utils.construct_restore_args(target),
        partial_restore=True,
      ),
    )
  except ValueError as e:
    raise ValueError(
      f"the networks of {path} do not fit this config ({str(e).splitlines()[0]}); "
      "use the source run's --sac.actor-hidden / --sac.critic-hidden and its "
      "observation"
    ) from None
  return ts_template.replace(sac=got["sac"]), int(side["env_steps"])


# -------------------------------------------------------------------------------------------------
# Exported policy


def export_policy(
  run_dir: pathlib.Path, ts, cfg: config.TrainConfig, extra: dict | None = None
) -> pathlib.Path:
  """Writes policy.msgpack + policy.json (atomic renames) into run_dir; returns the msgpack path."""
  from dockgrasp_mjx.task.env import ACTION_SIZE, observation_size

  run_dir = pathlib.Path(run_dir)
  blob = serialization.to_bytes(
    {"actor": jax.device_get(ts.sac.actor), "normalizer": jax.device_get(ts.sac.normalizer)}
  )
  meta = {
    "format": "dockgrasp_mjx.policy/1",
    "obs_size": observation_size(cfg.env),
    "action_size": ACTION_SIZE,
    "actor_hidden": list(cfg.sac.actor_hidden),
    "normalize_obs": cfg.sac.normalize_obs,
    "env": json.loads(json.dumps(dataclasses.asdict(cfg.env))),
    "env_steps": int(ts.env_steps),
    "grad_steps": int(ts.sac.grad_steps),
    "epoch": int(ts.epoch),
  }
  meta.update(extra or {})
  atomic_write(run_dir / "policy.msgpack", blob)
  write_json(run_dir / "policy.json", meta)
  return run_dir / "policy.msgpack"


def atomic_write(path: pathlib.Path, data: bytes) -> None:
  """Writes `data` to `path` through a temporary file and a rename (whole or absent)."""
  path.parent.mkdir(parents=True, exist_ok=True)
  tmp = path.with_name(path.name + ".tmp")
  tmp.write_bytes(data)
  tmp.replace(path)


def write_json(path: pathlib.Path, obj) -> None:
  """JSON, indented, written atomically."""
  atomic_write(pathlib.Path(path), (json.dumps(obj, indent=2) + "\n").encode())


# The gripper-target box of policies exported before EnvConfig had workspace_* fields.
LEGACY_WORKSPACE = {
  "workspace_x": (0.45, 1.05),
  "workspace_y": (-0.5, 0.5),
  "workspace_z_top_m": 0.6,
}


def lists_to_tuples(d: dict, skip: tuple[str, ...] = ()) -> dict:
  """A config's JSON dict with its lists back as tuples (the dataclasses' sequence type), without
  the keys in `skip` (nested configs rebuilt separately)."""
  return {k: (tuple(v) if isinstance(v, list) else v) for k, v in d.items() if k not in skip}


def env_config_from_dict(d: dict) -> config.EnvConfig:
  """Rebuilds an EnvConfig from its asdict() form."""
  sim = d["sim"]
  rnd = lists_to_tuples(sim.get("randomize", {}))
  sim_cfg = config.SimConfig(
    scene=sim["scene"],
    sim_dt=sim["sim_dt"],
    waves=config.WaveConfig(**sim["waves"]),
    hull=config.HullConfig(**sim["hull"]),
    randomize=config.RandomizationConfig(**rnd),
  )
  rest = lists_to_tuples(d, skip=("sim", "reward"))
  if "workspace_x" not in rest:  # written before the workspace box was configurable
    rest.update(LEGACY_WORKSPACE)
  return config.EnvConfig(sim=sim_cfg, reward=config.RewardConfig(**d["reward"]), **rest)


def _policy_path(path: pathlib.Path) -> pathlib.Path:
  path = pathlib.Path(path)
  return path / "policy.msgpack" if path.is_dir() else path


def policy_meta(path: pathlib.Path) -> dict:
  """policy.json of an exported policy (a policy.msgpack file or a run folder holding one)."""
  path = _policy_path(path)
  meta_path = path.with_name("policy.json")
  if not path.exists() or not meta_path.exists():
    raise FileNotFoundError(
      f"no exported policy at {path} (needs policy.msgpack and policy.json); pass --checkpoint "
      "with a run folder written by train.py"
    )
  return json.loads(meta_path.read_text())


def load_policy(path: pathlib.Path, obs_size: int | None = None, action_size: int | None = None):
  """Loads an exported policy (a policy.msgpack file or a run folder holding one).

  obs_size / action_size: the env's sizes; a policy of other sizes is refused before loading.
  Returns (nets, (actor params, normalizer), meta dict).
  """
  path = _policy_path(path)
  meta = policy_meta(path)
  if (obs_size is not None and meta["obs_size"] != obs_size) or (
    action_size is not None and meta["action_size"] != action_size
  ):
    raise ValueError(
      f"policy {path} has observation/action size {meta['obs_size']}/{meta['action_size']} but "
      f"the env has {obs_size}/{action_size}; use a policy trained with this version of the task"
    )
  scfg = config.SACConfig(
    actor_hidden=tuple(meta["actor_hidden"]), normalize_obs=bool(meta["normalize_obs"])
  )
  nets = losses.make_nets(scfg, int(meta["action_size"]))
  obs = jnp.zeros((1, int(meta["obs_size"])))
  template = {
    "actor": nets.actor.init(jax.random.PRNGKey(0), obs),
    "normalizer": networks.Normalizer.create(int(meta["obs_size"])),
  }
  got = serialization.from_bytes(template, path.read_bytes())
  got = jax.tree.map(lambda x: jnp.asarray(np.asarray(x)), got)
  return nets, (got["actor"], got["normalizer"]), meta
