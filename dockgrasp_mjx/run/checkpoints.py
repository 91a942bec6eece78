"""Checkpoints of the full training state (orbax) and the small exported policy.

Run folder layout:
  config.json               the TrainConfig (+ command line)
  checkpoints/epoch_NNNNNN  orbax checkpoints of TrainerState (replay optional); orbax writes to a
                            temporary folder and renames it, then the sidecar epoch_NNNNNN.json
                            marks it complete
  checkpoints/damaged_epoch_NNNNNN  a checkpoint that failed to load, moved aside (kept for
                            inspection; the next save of that epoch writes it anew)
  policy.msgpack            actor params + observation normaliser (flax msgpack)
  policy.json               what is needed to rebuild the actor: sizes, env config, provenance
"""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
import json
import logging
import pathlib
import re
import warnings
from collections.abc import Callable

import jax
import jax.numpy as jnp
import numpy as np
import orbax.checkpoint as ocp
from flax import serialization

from dockgrasp_mjx import config
from dockgrasp_mjx.agents.sac import losses, networks
from dockgrasp_mjx.envs import registry
from dockgrasp_mjx.files import atomic_write, write_json
from dockgrasp_mjx.run import distributed
from dockgrasp_mjx.run.run_dir import CKPT_DIR, CKPT_RE

DAMAGED_PREFIX = "damaged_"
_ORBAX_TMP = ".orbax-checkpoint-tmp"  # in the name of orbax's unfinished (temporary) folders


def list_checkpoints(run_dir: pathlib.Path) -> list[pathlib.Path]:
  d = pathlib.Path(run_dir) / CKPT_DIR
  if not d.is_dir():
    return []
  return sorted(p for p in d.iterdir() if p.is_dir() and CKPT_RE.match(p.name))


def latest_checkpoint(run_dir: pathlib.Path) -> pathlib.Path | None:
  c = list_checkpoints(run_dir)
  return c[-1] if c else None


def save(run_dir: pathlib.Path, ts, with_replay: bool, keep: int = 3) -> pathlib.Path:
  """Saves TrainerState `ts` as checkpoints/epoch_NNNNNN (keeps the newest `keep`); a sweep's
  stacked state (its members in step) is saved whole. A complete checkpoint of the same epoch
  is kept as it is; an incomplete one (no sidecar: its write was cut short) is moved aside and
  written anew. If the write fails, the earlier checkpoints are left as they were."""
  path = (pathlib.Path(run_dir) / CKPT_DIR / f"epoch_{int(np.max(ts.epoch)):06d}").resolve()
  complete = path.exists() and _sidecar(path).exists()
  # Several processes: all must look before any writes, and all take part in orbax's save.
  distributed.barrier(f"checkpoint {path.name}")
  if complete:
    return path
  if distributed.is_primary():
    remove_unfinished(run_dir)
    if path.exists():
      move_aside(path)
  distributed.barrier(f"checkpoint {path.name} clear")
  try:
    with ocp.StandardCheckpointer() as ckpt:  # close(): waits for the write, ends its threads
      ckpt.save(path, ts.payload(with_replay))
      ckpt.wait_until_finished()
    if distributed.is_primary():
      atomic_write(
        _sidecar(path),
        json.dumps({"with_replay": with_replay, "env_steps": int(np.max(ts.env_steps))}).encode(),
      )
  except Exception as e:
    if distributed.is_primary():
      remove_unfinished(run_dir)
      if path.exists() and not _sidecar(path).exists():
        _rmtree(path)
    last = latest_checkpoint(run_dir)
    raise CheckpointWriteError(
      f"could not write checkpoint {path.name} ({_reason(e)}); "
      + (f"the previous one, {last}, is intact" if last else "no earlier checkpoint exists")
    ) from e
  if distributed.is_primary():
    for old in list_checkpoints(run_dir)[:-keep]:
      _rmtree(old)
      _sidecar(old).unlink(missing_ok=True)
  distributed.barrier(f"checkpoint {path.name} done")
  return path


class CheckpointWriteError(OSError):
  """A checkpoint could not be written (a full disk, a file size limit); the earlier ones are
  intact. The message is one line that says so."""


def remove_unfinished(run_dir: pathlib.Path) -> list[str]:
  """Removes what saves that never finished (a killed process) left in run_dir's checkpoints/:
  orbax's temporary folders and files.atomic_write's temporary sidecars; returns their names."""
  d = pathlib.Path(run_dir) / CKPT_DIR
  if not d.is_dir():
    return []
  gone = sorted(p.name for p in d.iterdir() if _unfinished(p.name))
  for name in gone:
    _rmtree(d / name)
  return gone


def _unfinished(name: str) -> bool:
  """A name in checkpoints/ of a save cut short: orbax's temporary folder, or the temporary file
  of a sidecar's atomic write (.epoch_NNNNNN.json.XXXX.tmp)."""
  return _ORBAX_TMP in name or (name.startswith(".epoch_") and name.endswith(".tmp"))


def move_aside(path: pathlib.Path) -> pathlib.Path:
  """Renames a damaged checkpoints/epoch_NNNNNN (and its sidecar) to damaged_epoch_NNNNNN
  (a numbered suffix where that exists): kept for inspection, out of resume's way."""
  path = pathlib.Path(path)
  dest = path.with_name(DAMAGED_PREFIX + path.name)
  n = 1
  while dest.exists():
    n += 1
    dest = path.with_name(f"{DAMAGED_PREFIX}{path.name}_{n}")
  path.rename(dest)
  if _sidecar(path).exists():
    _sidecar(path).rename(_sidecar(dest))
  return dest


def _sidecar(path: pathlib.Path) -> pathlib.Path:
  return path.with_name(path.name + ".json")


def _rmtree(p: pathlib.Path) -> None:
  """Removes folder or file p (nothing if it is gone)."""
  import shutil

  if p.is_dir() and not p.is_symlink():
    shutil.rmtree(p, ignore_errors=True)
  else:
    p.unlink(missing_ok=True)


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


# Orbax runs each restore in a fresh asyncio event loop and closes it as soon as the restore
# returns or raises. When one array fails to load (a truncated file, a shape that does not fit),
# the reads of the other arrays are still in flight; tensorstore then completes them into the
# closed loop: "RuntimeError: Event loop is closed" once per array (an unraisable exception, a
# PytestUnraisableExceptionWarning in the tests), plus "Future exception was never retrieved".
# Restores here run with event loops that let pending tasks finish before they close.
_DRAIN_S = 10.0  # the longest a closing loop waits for the reads still in flight, s


class _DrainingEventLoop(asyncio.SelectorEventLoop):
  """An event loop that, closed with tasks pending, first runs them to completion (or until
  _DRAIN_S, then cancels the rest)."""

  def close(self) -> None:
    if not self.is_running() and not self.is_closed():
      pending = [t for t in asyncio.all_tasks(self) if not t.done()]
      if pending:
        _, late = self.run_until_complete(asyncio.wait(pending, timeout=_DRAIN_S))
        for t in late:
          t.cancel()
        if late:
          self.run_until_complete(asyncio.wait(late, timeout=_DRAIN_S))
        for t in pending:
          if t.done() and not t.cancelled():
            t.exception()  # retrieved: no "exception was never retrieved" when collected
    super().close()


class _DrainingEventLoopPolicy(asyncio.DefaultEventLoopPolicy):
  _loop_factory = _DrainingEventLoop


@contextlib.contextmanager
def _draining_event_loops():
  """Event loops created meanwhile (orbax's, one per restore) drain before they close."""
  old = asyncio.get_event_loop_policy()
  asyncio.set_event_loop_policy(_DrainingEventLoopPolicy())
  try:
    yield
  finally:
    asyncio.set_event_loop_policy(old)


def restore(path: pathlib.Path, ts_template):
  """Restores a checkpoint into the structure (and shardings) of `ts_template`.

  The replay buffer is restored when the checkpoint holds one; otherwise the template's (empty)
  buffer is kept. Returns (ts, replay_restored).
  """
  path, side = _complete_checkpoint(path)
  with_replay = bool(side["with_replay"])
  target = jax.tree.map(ocp.utils.to_shape_dtype_struct, ts_template.payload(with_replay))
  with _draining_event_loops(), ocp.StandardCheckpointer() as ckpt:
    got = ckpt.restore(path, target)
  return ts_template.restored(got), with_replay


# The libraries under orbax's restore, whose loggers are silenced while a checkpoint is tried.
_QUIET_LOGGERS = ("absl", "orbax", "tensorstore", "asyncio")
_QUIET_MODULES = r"(absl|orbax|tensorstore|asyncio)(\.|$)"
_REASON_CHARS = 240  # the most of an error message quoted in a one-line report
# Parts of tensorstore's messages that repeat what the report says already: its driver stack, the
# checkpoint's path, the spec; a data file is named by its last two path parts (d/<hash>).
_TENSORSTORE_NOISE = (
  (r'Error opening "\w+" driver: ', ""),
  (r' in OCDBT database at local file "[^"]*"', ""),
  (r'local file "(?:[^"]*/)?([^"/]+/[^"/]+)"', r'file "\1"'),
  (r" \[tensorstore_spec.*$", ""),
)


@contextlib.contextmanager
def _quiet_libraries():
  """Silences the loggers (and Python warnings) of orbax, absl, tensorstore and asyncio; restores
  their levels afterwards. Messages of this package are not affected."""
  names = [
    n
    for n in list(logging.root.manager.loggerDict)
    if any(n == q or n.startswith(q + ".") for q in _QUIET_LOGGERS)
  ]
  loggers = [logging.getLogger(n) for n in sorted(set(names) | set(_QUIET_LOGGERS))]
  levels = [lg.level for lg in loggers]
  for lg in loggers:
    lg.setLevel(logging.CRITICAL + 1)
  try:
    with warnings.catch_warnings():
      warnings.filterwarnings("ignore", module=_QUIET_MODULES)
      yield
  finally:
    for lg, level in zip(loggers, levels):
      lg.setLevel(level)


def _reason(e: BaseException) -> str:
  """One line about an error: the first line of its root cause (orbax wraps tensorstore's error
  in a message that prints the whole TensorStore spec), with its type unless that is a plain
  ValueError / RuntimeError / Exception, shortened to _REASON_CHARS."""
  root, seen = e, {id(e)}
  while True:
    nxt = root.__cause__ or root.__context__
    if nxt is None or id(nxt) in seen:
      break
    root = nxt
    seen.add(id(root))
  lines = str(root).strip().splitlines()
  line = lines[0].split(" See full TensorStore details")[0] if lines else ""
  for pattern, repl in _TENSORSTORE_NOISE:
    line = re.sub(pattern, repl, line)
  if type(root) not in (Exception, ValueError, RuntimeError) or not line:  # e.g. KeyError: 'x'
    line = f"{type(root).__name__}: {line}" if line else type(root).__name__
  return line if len(line) <= _REASON_CHARS else line[: _REASON_CHARS - 3] + "..."


def restore_latest(
  run_dir: pathlib.Path,
  ts_template,
  log: Callable[[str], object] = print,
  move_damaged: bool = True,
) -> tuple[object, pathlib.Path, bool]:
  """Restores the newest checkpoint of a run that loads, newest first (resume).

  A checkpoint that fails to load (a truncated or missing file, no sidecar) is reported in one
  line through `log`, moved aside (move_aside; with move_damaged) and the next older one is
  tried; orbax, absl and tensorstore are kept quiet meanwhile. When an older one loads, one line
  says which. Orbax's temporary folders of saves that never finished are removed first.

  Args:
    run_dir: the run folder (holding checkpoints/epoch_NNNNNN).
    ts_template: a TrainerState of the run's config (structure, shapes and shardings).
    log: where the one-line reports go.

  Returns:
    (ts, the checkpoint folder loaded, whether its replay buffer was restored).

  Raises:
    FileNotFoundError: no checkpoint of the run loads (or there is none); one line with the fix.
  """
  run_dir = pathlib.Path(run_dir)
  if move_damaged and distributed.is_primary():
    remove_unfinished(run_dir)
  found = list_checkpoints(run_dir)
  fix = (
    f"start the run again (dockgrasp train --out {run_dir} --force) or a new one with "
    "--init-from another run"
  )
  if not found:
    raise FileNotFoundError(f"no checkpoint in {run_dir / CKPT_DIR} to resume from; {fix}")
  damaged = 0
  for path in reversed(found):
    try:
      with _quiet_libraries():
        ts, had_replay = restore(path, ts_template)
    except Exception as e:  # noqa: BLE001 - orbax, tensorstore, json, msgpack: any damage
      damaged += 1
      side = _sidecar(path)
      why = _reason(e) if side.exists() else f"no {side.name}: it was not finished"
      more = "trying an earlier one" if damaged < len(found) else "no earlier one"
      where = ""
      if move_damaged and distributed.is_primary():
        where = f"; moved to {move_aside(path).name}"
      log(f"checkpoint {path} is damaged ({why}){where}; {more}")
      continue
    if damaged:
      log(f"resuming from {path}, the newest checkpoint that loads ({damaged} newer damaged)")
    return ts, path, had_replay
  raise FileNotFoundError(
    f"none of the {len(found)} checkpoints in {run_dir / CKPT_DIR} loads; {fix}"
  )


def _key_name(k) -> str:
  """One step of a pytree path as orbax names it (attribute, dict key or index)."""
  for attr in ("name", "key", "idx"):
    if hasattr(k, attr):
      return str(getattr(k, attr))
  return str(k)


def _shape_misfit(ckpt, path: pathlib.Path, target) -> str | None:
  """The first array of `target` whose shape differs from the checkpoint's, in words (None: all
  fit, or the checkpoint's metadata cannot tell)."""
  try:
    tree = ckpt.metadata(path).item_metadata.tree
    stored = {
      m.name: tuple(m.shape) for m in ocp.tree.to_flat_dict(tree).values() if hasattr(m, "shape")
    }
  except Exception:  # noqa: BLE001 - no usable metadata: the restore itself checks
    return None
  for keys, leaf in jax.tree_util.tree_flatten_with_path(target)[0]:
    name = ".".join(_key_name(k) for k in keys)
    if name in stored and stored[name] != tuple(leaf.shape):
      return f"{name} is {stored[name]} there, {tuple(leaf.shape)} here"
  return None


# Running variance given to observation entries that a widened run adds (restore_networks):
# the hull's velocity (m/s, rad/s) and up axis are of order 1 or less.
WIDENED_OBS_VARIANCE = 1.0


def _source_env(ckpt_path: pathlib.Path) -> config.EnvConfig | None:
  """The EnvConfig of the run that wrote checkpoints/epoch_* `ckpt_path` (None: unknown)."""
  run_dir = ckpt_path.parent.parent
  if not (run_dir / "config.json").is_file():
    return None
  try:
    return config.load_run(run_dir)[0].env
  except (OSError, ValueError):
    return None


def source_agent(path: pathlib.Path) -> str | None:
  """The agent (TrainConfig.agent) of the run in folder `path` (None: no readable config)."""
  try:
    return config.load_run(pathlib.Path(path))[0].agent
  except (OSError, ValueError):
    return None


def start_from_policy(path: pathlib.Path, ts_template, env: config.EnvConfig):
  """`ts_template` (a fresh state) with the exported policy of the run in `path` as its policy's
  params (its actor and normaliser; critics, temperature and optimisers stay fresh): a run that
  starts from another agent's policy, e.g. SAC from behaviour cloning. Returns (ts, the source's
  env steps). ValueError with one line if the networks do not fit."""
  spec = registry.of(env)
  _, params, meta = load_policy(path, spec.observation_size(env), spec.action_size)
  have = [np.shape(x) for x in jax.tree.leaves(ts_template.policy_params())]
  if [np.shape(x) for x in jax.tree.leaves(params)] != have:
    raise ValueError(
      f"the policy of {path} (actor {meta['actor_hidden']}) does not fit this run's actor; use "
      "the source run's --sac.actor-hidden"
    )
  return ts_template.with_policy_params(params), int(meta["env_steps"])


def _widen_obs(target, index: np.ndarray, obs_size: int, action_size: int):
  """(the source-shaped restore target, a function widening a restored tree to `target`): the
  leaves whose first axis is the observation (actor's first kernel, normaliser, their optimiser
  moments) or the observation and action (critics' first kernels) shrink to the source's
  entries, and widen back by putting them at `index` (the action after them); everything else
  is left alone. New entries get zero weights and moments, so the widened networks compute what
  the source's did whatever the new observations are, and a normaliser mean 0 and variance
  WIDENED_OBS_VARIANCE."""
  full = {
    obs_size: index,
    obs_size + action_size: np.concatenate([index, obs_size + np.arange(action_size)]),
  }

  def narrow(leaf):
    if leaf.ndim == 0 or leaf.shape[0] not in full:
      return leaf
    shape = (len(full[leaf.shape[0]]), *leaf.shape[1:])
    return jax.ShapeDtypeStruct(shape, leaf.dtype, sharding=getattr(leaf, "sharding", None))

  def widen(got):
    def one(keys, leaf, value):
      if leaf.ndim == 0 or leaf.shape[0] not in full:
        return value
      names = [_key_name(k) for k in keys]
      out = np.zeros(leaf.shape, leaf.dtype)
      if "normalizer" in names and names[-1] == "m2":
        count = _normalizer_count(got)
        out[:] = max(count - 1.0, 0.0) * WIDENED_OBS_VARIANCE
      out[full[leaf.shape[0]]] = np.asarray(value)
      return jnp.asarray(out)

    return jax.tree_util.tree_map_with_path(one, target, got)

  return jax.tree.map(narrow, target), widen


def _normalizer_count(tree) -> float:
  """The observation count of the (first) normaliser in a restored tree."""
  for keys, leaf in jax.tree_util.tree_flatten_with_path(tree)[0]:
    names = [_key_name(k) for k in keys]
    if "normalizer" in names and names[-1] == "count":
      return float(leaf)
  raise ValueError("the restored networks hold no observation normaliser")


def restore_networks(path: pathlib.Path, ts_template, env: config.EnvConfig | None = None):
  """The SAC state (actor, critics and their targets, alpha, optimisers, normaliser) of another
  run's checkpoint in `ts_template`, whose counters, key, replay and envs stay fresh: training
  `--init-from` a run, e.g. wave-aware training that starts from the static-scene agent.
  `path`: a run folder (its newest checkpoint) or a checkpoints/epoch_* folder. `env`: this
  run's task; when its observation has fields that the source run's lacks (the hull's velocity
  or attitude), the networks are widened to them (_widen_obs: the same policy at the start).
  Returns (ts, env_steps of the source)."""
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
  target = jax.tree.map(ocp.utils.to_shape_dtype_struct, ts_template.networks_payload())
  widen = None
  source_env = _source_env(path)
  if env is not None and source_env is not None:
    spec = registry.of(env)
    if source_env.name != env.name:
      raise ValueError(
        f"{path} was trained on environment {source_env.name!r}, this run is {env.name!r}; "
        f"start from a run of {env.name!r}"
      )
    if spec.observation_index is not None:
      index = np.asarray(spec.observation_index(source_env, env))
      if not np.array_equal(index, np.arange(spec.observation_size(env))):
        target, widen = _widen_obs(target, index, spec.observation_size(env), spec.action_size)

  def misfit(why: str) -> ValueError:
    return ValueError(
      f"the networks of {path} do not fit this config ({why}); "
      "use the source run's --sac.actor-hidden / --sac.critic-hidden and its "
      "observation"
    )

  with _draining_event_loops(), ocp.PyTreeCheckpointer() as ckpt:
    why = _shape_misfit(ckpt, path, target)  # before any read: a restore that fails leaves
    if why is not None:  # reads in flight
      raise misfit(why)
    try:
      got = ckpt.restore(
        path,
        args=ocp.args.PyTreeRestore(
          item=target,
          restore_args=ocp.checkpoint_utils.construct_restore_args(target),
          partial_restore=True,
        ),
      )
    except ValueError as e:
      raise misfit(str(e).splitlines()[0]) from None
  if widen is not None:
    got = widen(got)
  return ts_template.restored(got), int(side["env_steps"])


# -------------------------------------------------------------------------------------------------
# Exported policy


SHIPPED_FILES = ("config.json", "metrics.jsonl", "summary.json", "policy.json", "policy.msgpack")


def ship(run_dir: pathlib.Path, out: pathlib.Path) -> pathlib.Path:
  """A policy folder for policies/ from run folder `run_dir`: its config, metrics, summary and
  exported policy, and its newest checkpoint without the replay buffer (all `--init-from` and
  `eval` read; a few MB instead of the buffer's tens). `out` must not exist yet (nothing is
  replaced). Returns the checkpoint written."""
  import shutil

  run_dir, out = pathlib.Path(run_dir), pathlib.Path(out)
  if out.exists():
    raise FileExistsError(f"{out} exists; ship into a new folder (nothing was replaced)")
  last = latest_checkpoint(run_dir)
  if last is None or not (run_dir / "policy.msgpack").exists():
    raise FileNotFoundError(f"{run_dir} has no finished checkpoint and policy; train it first")
  path, side = _complete_checkpoint(last)
  one = jax.sharding.SingleDeviceSharding(jax.devices()[0])  # any topology it was saved with
  with _draining_event_loops(), ocp.StandardCheckpointer() as ckpt:
    meta = ckpt.metadata(path).item_metadata
    target = jax.tree.map(lambda a: jax.ShapeDtypeStruct(a.shape, a.dtype, sharding=one), meta)
    got = ckpt.restore(path, dict(target))
  got.pop("replay", None)
  tmp = out.with_name(out.name + ".partial")
  _rmtree(tmp)
  (tmp / CKPT_DIR).mkdir(parents=True)
  for name in SHIPPED_FILES:
    if (run_dir / name).exists():
      shutil.copy2(run_dir / name, tmp / name)
  dest = tmp / CKPT_DIR / path.name
  with ocp.StandardCheckpointer() as ckpt:
    ckpt.save(dest.resolve(), got)
    ckpt.wait_until_finished()
  atomic_write(_sidecar(dest), json.dumps({**side, "with_replay": False}).encode())
  tmp.rename(out)
  return out / CKPT_DIR / path.name


def export_policy(
  run_dir: pathlib.Path, ts, cfg: config.TrainConfig, extra: dict | None = None
) -> pathlib.Path:
  """Writes policy.msgpack + policy.json (atomic renames) into run_dir; returns the msgpack path."""
  spec = registry.of(cfg.env)
  run_dir = pathlib.Path(run_dir)
  blob = serialization.to_bytes(
    dict(zip(("actor", "normalizer"), jax.device_get(ts.policy_params())))
  )
  meta = {
    "format": "dockgrasp_mjx.policy/1",
    "obs_size": spec.observation_size(cfg.env),
    "action_size": spec.action_size,
    "actor_hidden": list(cfg.sac.actor_hidden),
    "normalize_obs": cfg.sac.normalize_obs,
    "env": json.loads(json.dumps(dataclasses.asdict(cfg.env))),
    "env_steps": int(ts.env_steps),
    "grad_steps": int(ts.grad_steps()),
    "epoch": int(ts.epoch),
  }
  meta.update(extra or {})
  atomic_write(run_dir / "policy.msgpack", blob)
  write_json(run_dir / "policy.json", meta)
  return run_dir / "policy.msgpack"


# What load_policy and the evaluation need from policy.json.
POLICY_KEYS = ("obs_size", "action_size", "actor_hidden", "normalize_obs", "env")


def _damaged_policy(path: pathlib.Path, reason: str) -> str:
  """One line: the damaged file of an exported policy, why, and how to write it again."""
  run = path.parent
  if (run / "config.json").exists():  # a run folder: its newest checkpoint re-exports it
    last = latest_checkpoint(run)
    try:
      steps = json.loads(_sidecar(last).read_text())["env_steps"]
    except (AttributeError, OSError, ValueError, KeyError, TypeError):
      steps = "N"
    fix = (
      f"re-export it: dockgrasp train --resume {run} --max-env-steps {steps} (trains no "
      "further), or use the run's checkpoints"
    )
  else:
    fix = (
      "re-export it from its run (dockgrasp train --resume RUN --max-env-steps N, N its env "
      "steps), or git checkout it if it is a shipped policy"
    )
  return f"policy file {path} is damaged ({reason}); {fix}"


def _policy_path(path: pathlib.Path) -> pathlib.Path:
  path = pathlib.Path(path)
  return path / "policy.msgpack" if path.is_dir() else path


def policy_meta(path: pathlib.Path) -> dict:
  """policy.json of an exported policy (a policy.msgpack file or a run folder holding one)."""
  path = _policy_path(path)
  meta_path = path.with_name("policy.json")
  gone = [p.name for p in (path, meta_path) if not p.is_file()]
  empty = [p.name for p in (path, meta_path) if p.is_file() and p.stat().st_size == 0]
  if gone or empty:
    what = "; ".join(
      ([f"no {' or '.join(gone)}"] if gone else [])
      + ([f"{', '.join(empty)} empty"] if empty else [])
    )
    raise FileNotFoundError(
      f"no exported policy at {path.parent} ({what}: an exported policy is policy.msgpack and "
      "policy.json); pass --checkpoint with a run folder written by `dockgrasp train`"
    )
  try:
    meta = json.loads(meta_path.read_text())
  except (ValueError, UnicodeDecodeError) as e:  # JSONDecodeError is a ValueError
    why = (str(e).splitlines() or [type(e).__name__])[0]
    raise ValueError(_damaged_policy(meta_path, f"not JSON: {why}")) from None
  missing = [k for k in POLICY_KEYS if not isinstance(meta, dict) or k not in meta]
  if missing:
    raise ValueError(_damaged_policy(meta_path, f"no {', '.join(missing)}"))
  return meta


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
  try:
    got = serialization.from_bytes(template, path.read_bytes())
    got = jax.tree.map(lambda x: jnp.asarray(np.asarray(x)), got)
    if [np.shape(x) for x in jax.tree.leaves(got)] != [
      np.shape(x) for x in jax.tree.leaves(template)
    ]:
      raise ValueError("its arrays do not have the sizes that policy.json gives")
  except Exception as e:  # noqa: BLE001 - msgpack's and flax's errors: a damaged file
    raise ValueError(_damaged_policy(path, _reason(e))) from None
  return nets, (got["actor"], got["normalizer"]), meta
