"""The host side of training: run folder, progress bar, logging, evaluation, checkpoints, resume.

The jitted work is in trainer.py; this loop only calls one compiled epoch at a time. With several
processes (distributed.py) every process runs this loop; process 0 alone writes files other than
checkpoints.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import pathlib
import shutil
import signal
import threading
import time

import jax

from dockgrasp_mjx import config
from dockgrasp_mjx.evaluation import rollouts
from dockgrasp_mjx.run import checkpoints, distributed, reporting, trainer as trainer_lib


class TrainingDiverged(RuntimeError):
  """A loss became non-finite; the run folder keeps the last good checkpoint."""


class StopRequest:
  """Ctrl-C (SIGINT) during training: the first one asks the loop to stop after the current epoch
  (the epoch donates its input, so an exception in the middle could lose the state); a second
  one interrupts at once."""

  def __init__(self):
    self.requested = False

  def _handler(self, signum, frame):
    if self.requested:
      raise KeyboardInterrupt
    self.requested = True
    print("\nCtrl-C: stopping after this epoch and saving (press again to abort at once)")

  @contextlib.contextmanager
  def installed(self):
    if threading.current_thread() is not threading.main_thread():
      yield self
      return
    old = signal.signal(signal.SIGINT, self._handler)
    try:
      yield self
    finally:
      signal.signal(signal.SIGINT, old)


def prepare_run_dir(run_dir: pathlib.Path, force: bool) -> pathlib.Path:
  run_dir = pathlib.Path(run_dir)
  if run_dir.exists() and any(run_dir.iterdir()):
    if not force:
      raise FileExistsError(
        f"run folder {run_dir} already exists; pass --force to overwrite it or "
        f"--resume {run_dir} to continue it"
      )
    shutil.rmtree(run_dir)
  run_dir.mkdir(parents=True, exist_ok=True)
  return run_dir


def load_run_config(run_dir: pathlib.Path) -> config.TrainConfig:
  path = pathlib.Path(run_dir) / "config.json"
  if not path.exists():
    raise FileNotFoundError(f"{run_dir} is not a training run (no config.json); check --resume")
  return train_config_from_dict(json.loads(path.read_text())["config"])


def train_config_from_dict(d: dict) -> config.TrainConfig:
  return config.TrainConfig(
    env=checkpoints.env_config_from_dict(d["env"]),
    sac=config.SACConfig(**checkpoints.lists_to_tuples(d["sac"])),
    **checkpoints.lists_to_tuples(d, skip=("env", "sac")),
  )


def _write_config(run_dir: pathlib.Path, cfg: config.TrainConfig, command: str) -> None:
  body = {
    "config": dataclasses.asdict(cfg),
    "command": command,
    "git_sha": _git_sha(),
    "jax": jax.__version__,
    "device": str(jax.devices()[0]),
  }
  checkpoints.write_json(run_dir / "config.json", body)


def _git_sha() -> str:
  import subprocess

  try:
    return subprocess.run(
      ["git", "rev-parse", "--short", "HEAD"],
      capture_output=True,
      text=True,
      check=True,
      cwd=pathlib.Path(__file__).parent,
    ).stdout.strip()
  except Exception:
    return "unknown"


# Settings a resumed run may change (`train.py --resume RUN --max-env-steps N`): its limits only;
# everything that shapes the learning stays as saved.
RESUME_LIMITS = ("max_env_steps", "max_wall_s", "target_success")


def train(
  cfg: config.TrainConfig,
  run_dir: pathlib.Path,
  resume: bool = False,
  force: bool = False,
  command: str = "",
  progress: bool = True,
  final_eval: bool = True,
  resume_limits: dict | None = None,
  init_from: pathlib.Path | None = None,
) -> dict:
  """Trains until max_env_steps or target_success; returns a summary dict. With resume, the run's
  saved config is used, except for the limits in resume_limits (keys of RESUME_LIMITS), which
  are then written back to its config.json. init_from (a new run only): start from the SAC state
  of that run's newest checkpoint (checkpoints.restore_networks), with fresh env steps, epochs and
  replay (the gradient-step count is part of the SAC state and goes on)."""
  from tqdm import tqdm

  run_dir = pathlib.Path(run_dir)
  primary = distributed.is_primary()
  progress = progress and primary
  if resume and init_from is not None:
    raise ValueError("--init-from starts a new run; a resumed run already has its networks")
  if resume:
    cfg = load_run_config(run_dir)
    if resume_limits:
      unknown = set(resume_limits) - set(RESUME_LIMITS)
      if unknown:
        raise ValueError(
          f"a resumed run keeps its config; only {', '.join(RESUME_LIMITS)} may "
          f"change, not {', '.join(sorted(unknown))}"
        )
      cfg = dataclasses.replace(cfg, **resume_limits)
      cfg.validate()
      if primary:  # the original command stays; each change of limits is appended
        body = json.loads((run_dir / "config.json").read_text())
        body["config"] = dataclasses.asdict(cfg)
        body.setdefault("resumed_with", []).append(
          {"command": command, "limits": resume_limits, "git_sha": _git_sha()}
        )
        checkpoints.write_json(run_dir / "config.json", body)
  elif primary:
    prepare_run_dir(run_dir, force)
    _write_config(run_dir, cfg, command)
  distributed.barrier("run folder ready")
  t_start = time.time()
  tr = trainer_lib.Trainer(cfg)
  ts = tr.init(jax.random.PRNGKey(cfg.seed))
  if resume:
    last = checkpoints.latest_checkpoint(run_dir)
    if last is None:
      raise FileNotFoundError(f"no checkpoint in {run_dir}/checkpoints to resume from")
    ts, had_replay = checkpoints.restore(last, ts)
    ts = tr.place(ts)
    print(
      f"resumed {last} at {int(ts.env_steps):,} env steps"
      + ("" if had_replay else " (no replay saved: buffer starts empty)")
    )
  elif init_from is not None:
    ts, src_steps = checkpoints.restore_networks(init_from, ts)
    ts = tr.place(ts)
    print(
      f"networks from {init_from} ({src_steps:,} env steps there); env steps, epochs and replay fresh; "
      "gradient steps go on from the source's"
    )
    if primary:
      body = json.loads((run_dir / "config.json").read_text())
      body["init_from"] = {"path": str(pathlib.Path(init_from).resolve()), "env_steps": src_steps}
      checkpoints.write_json(run_dir / "config.json", body)
  t_c = time.time()
  epoch_fn = tr.epoch.lower(ts).compile()
  compile_s = time.time() - t_c
  logger = reporting.RunLogger(run_dir) if primary else reporting.NullLogger()
  bar = tqdm(
    total=cfg.max_env_steps,
    initial=int(ts.env_steps),
    unit="env-step",
    unit_scale=True,
    dynamic_ncols=True,
    disable=not progress,
  )
  eval_success = math.nan
  status = "budget"
  stop = StopRequest()
  with stop.installed():
    while int(ts.env_steps) < cfg.max_env_steps:
      t0 = time.time()
      ts, m = epoch_fn(ts)
      m = {k: float(v) for k, v in jax.device_get(m).items()}
      epoch_s = time.time() - t0
      bad = [k for k, v in m.items() if not math.isfinite(v)]
      if bad:
        bar.close()
        last = checkpoints.latest_checkpoint(run_dir)
        raise TrainingDiverged(
          f"non-finite {', '.join(bad)} at epoch {int(ts.epoch)}; the run "
          f"stopped. Last good checkpoint: {last}. Lower the learning rate "
          "or check the environment for NaNs."
        )
      epoch = int(ts.epoch)
      evaluated = epoch % cfg.eval_every == 0
      if evaluated:
        eval_success = tr.evaluate(ts, tr.eval_key(ts))
      row = {
        "epoch": epoch,
        "env_steps": int(ts.env_steps),
        "grad_steps": int(ts.sac.grad_steps),
        "wall_s": time.time() - t_start,
        "epoch_s": epoch_s,
        "env_steps_per_s": cfg.epoch_env_steps / epoch_s,
        # NaN in epochs without an evaluation (eval_every > 1): the log holds measurements only
        "eval_success": eval_success if evaluated else math.nan,
        **m,
      }
      logger.log(row)
      bar.update(cfg.epoch_env_steps)
      bar.set_postfix(
        sps=f"{row['env_steps_per_s']:.3g}",
        success=f"{eval_success:.2f}",
        train=f"{m['train_success']:.2f}",
        **({"difficulty": f"{m['difficulty']:.2f}"} if "difficulty" in m else {}),
      )
      if distributed.any_process(stop.requested):
        bar.close()
        path = checkpoints.save(run_dir, ts, cfg.save_replay)
        if primary:
          checkpoints.export_policy(run_dir, ts, cfg, {"command": command})
        logger.close()
        print(f"interrupted: saved {path}; continue with --resume {run_dir}")
        return {"status": "interrupted", "env_steps": int(ts.env_steps), "epochs": epoch}
      if epoch % cfg.checkpoint_every == 0:
        checkpoints.save(run_dir, ts, cfg.save_replay)
      if eval_success >= cfg.target_success:
        status = "target"
        break
      if cfg.max_wall_s and time.time() - t_start >= cfg.max_wall_s:
        status = "wall"
        break
  bar.close()
  wall_s = time.time() - t_start
  checkpoints.save(run_dir, ts, cfg.save_replay)
  summary = {
    "status": status,
    "env_steps": int(ts.env_steps),
    "grad_steps": int(ts.sac.grad_steps),
    "epochs": int(ts.epoch),
    "eval_success": eval_success,
    "wall_s": wall_s,
    "compile_s": compile_s,
    "device": str(jax.devices()[0]),
    "processes": jax.process_count(),
    "devices": jax.device_count(),
  }
  if not primary:
    logger.close()
    return summary
  checkpoints.export_policy(
    run_dir, ts, cfg, {"command": command, "git_sha": _git_sha(), "train_summary": summary}
  )
  rows = reporting.read_metrics(run_dir)
  reporting.plot_learning_curve(
    rows,
    run_dir / "learning_curve.png",
    title=f"{run_dir.name}: {cfg.env.sim.scene} scene, {cfg.num_envs} envs",
  )
  if final_eval and cfg.final_eval_episodes > 0:
    summary["final_eval"] = final_evaluation(tr, ts, cfg)
    print(rollouts.format_table(summary["final_eval"], label="policy"))
  checkpoints.write_json(run_dir / "summary.json", summary)
  logger.close()
  return summary


def final_evaluation(tr: trainer_lib.Trainer, ts, cfg: config.TrainConfig) -> list[dict]:
  """The trained deterministic policy on the dock at each final-eval sea state (mbzirc waves)."""
  policy = trainer_lib.actor_policy(tr.nets)
  # Host copies: the rollout then runs on this process's devices alone (multi-process safe).
  params = jax.device_get((ts.sac.actor, ts.sac.normalizer))
  sea_states = tuple(cfg.final_eval_sea_states)
  keys = dict(zip(sea_states, jax.random.split(jax.random.PRNGKey(cfg.seed + 7), len(sea_states))))
  eps = rollouts.run_sea_states(
    cfg.env,
    policy,
    sea_states,
    "mbzirc",
    cfg.final_eval_episodes,
    cfg.final_eval_seconds,
    keys,
    params=params,
  )
  rows = []
  for ss in sea_states:
    row = {
      "scene": "dock",
      "sea_state": ss,
      "wave_model": "mbzirc",
      "seconds": cfg.final_eval_seconds,
    }
    row.update(rollouts.summarize(eps[ss]))
    rows.append(row)
  return rows
