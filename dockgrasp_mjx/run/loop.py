"""The one host loop of training: run folder, progress bar, logging, evaluation, checkpoints,
resume, export. A single run and a sweep (config.SweepConfig: seeds x vmapped hyperparameters)
are the same loop; a sweep's state has a leading members axis (trainer.py) and its per-member
files go to member_NN/ (sweep.py).

The jitted work is in trainer.py; this loop only calls one compiled epoch at a time. With several
processes (distributed.py) every process runs this loop; process 0 alone writes files other than
checkpoints.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import pathlib
import time

import jax
import numpy as np

from dockgrasp_mjx import config, files, resources, signals
from dockgrasp_mjx.agents import registry as agent_registry
from dockgrasp_mjx.evaluation import evaluate, tables
from dockgrasp_mjx.provenance import git_sha
from dockgrasp_mjx.run import (
  checkpoints,
  distributed,
  reporting,
  run_dir as run_dir_lib,
  sweep as sweep_lib,
  train_eval,
)


class TrainingDiverged(RuntimeError):
  """A loss became non-finite; the run folder keeps the last good checkpoint."""


def _write_config(run_dir, cfg, sweep, command: str, init_from=None) -> None:
  body = {
    "config": dataclasses.asdict(cfg),
    "command": command,
    "git_sha": git_sha(),
    "version": resources.version(),
    "jax": jax.__version__,
    "device": str(jax.devices()[0]),
  }
  if sweep is not None:
    body["sweep"] = dataclasses.asdict(sweep)
  if init_from is not None:
    body["init_from"] = init_from
  files.write_json(run_dir / "config.json", body)


def _update_config_json(run_dir: pathlib.Path, **items) -> None:
  body = json.loads((run_dir / "config.json").read_text())
  for k, v in items.items():
    if k == "resumed_with":
      body.setdefault(k, []).append(v)
    else:
      body[k] = v
  files.write_json(run_dir / "config.json", body)


def _member_cfg(cfg: config.TrainConfig, member: tuple) -> config.TrainConfig:
  lr, gamma, tau, seed = member
  sac = dataclasses.replace(cfg.sac, learning_rate=lr, gamma=gamma, tau=tau)
  return dataclasses.replace(cfg, seed=seed, sac=sac)


def train(
  cfg: config.TrainConfig,
  run_dir: pathlib.Path,
  sweep: config.SweepConfig | None = None,
  resume: bool = False,
  force: bool = False,
  command: str = "",
  progress: bool = True,
  final_eval: bool = True,
  resume_limits: dict | None = None,
  init_from: pathlib.Path | None = None,
) -> dict:
  """Trains until max_env_steps, max_wall_s or target_success; returns a summary dict.

  Args:
    cfg: the run's config (ignored with resume: the saved one is used).
    run_dir: the run folder (new unless resume).
    sweep: the members of a sweep (None: a single run). Every member is a full run; the loop
      stops at target_success once every member has reached it.
    resume: continue the run in run_dir from its newest intact checkpoint, with its saved config
      except for `resume_limits` (keys of config.RESUME_LIMITS), which are written back to config.json.
    init_from: a new run only: start from the SAC state of that run's newest checkpoint
      (checkpoints.restore_networks; for a sweep, sweep.start_members_from) with fresh env steps,
      epochs and replay (the gradient-step count is part of the SAC state and goes on).

  Everything is validated, and the networks built (and restored), before anything is written to
  run_dir. SIGINT / SIGTERM (signals.StopRequest): during set-up the run stops at once
  (signals.Interrupted) and removes what it wrote; in the epochs it stops after the current epoch
  with a checkpoint; a second signal exits at once, keeping the last checkpoint. A run that stops
  with an error before its first checkpoint removes what it wrote too (run_dir.remove_started).
  """
  run_dir = pathlib.Path(run_dir)
  started: list = []  # [created] once this call has started a new run in run_dir

  def abort(name: str) -> None:
    last = checkpoints.latest_checkpoint(run_dir)
    kept = f"{last} is kept" if last else "no checkpoint was written yet"
    print(f"\n{name} again: aborting at once; {kept}", flush=True)

  stop = signals.StopRequest(on_abort=abort)
  try:
    with stop.installed():
      return _train(
        cfg, run_dir, sweep, resume, force, command, progress, final_eval, resume_limits,
        init_from, stop, started,
      )  # fmt: skip
  except BaseException:
    if started and distributed.is_primary():
      run_dir_lib.remove_started(run_dir, started[0])
    raise


def _train(
  cfg, run_dir, sweep, resume, force, command, progress, final_eval, resume_limits, init_from,
  stop: signals.StopRequest, started: list,
) -> dict:  # fmt: skip
  from tqdm import tqdm

  primary = distributed.is_primary()
  progress = progress and primary
  if resume and init_from is not None:
    raise ValueError("--init-from starts a new run; a resumed run already has its networks")
  if resume:
    cfg, sweep = config.load_run(run_dir)
    if resume_limits:
      unknown = set(resume_limits) - set(config.RESUME_LIMITS)
      if unknown:
        raise ValueError(
          f"a resumed run keeps its config; only {', '.join(config.RESUME_LIMITS)} may "
          f"change, not {', '.join(sorted(unknown))}"
        )
      cfg = dataclasses.replace(cfg, **resume_limits)
  if sweep is not None:
    cfg = dataclasses.replace(cfg, num_groups=1)
    sweep.validate(cfg.sac)
    members = sweep.members(cfg.sac)
    devices = agent_registry.of(cfg).usable_devices(cfg, len(members))
    cfg.validate(1)
  else:
    members = None
    if resume and cfg.num_groups is None:  # stored before the group count was recorded
      cfg = dataclasses.replace(cfg, num_groups=1 if jax.process_count() == 1 else None)
    devices = agent_registry.of(cfg).usable_devices(cfg, None)
    cfg.validate(len(devices))
    # The run is defined by its group count (not by the devices that hold it): record it.
    cfg = dataclasses.replace(cfg, num_groups=cfg.num_groups or len(devices))
  if init_from is not None:
    init_from = pathlib.Path(init_from)
    if members is not None:
      sweep_lib.member_sources(init_from, len(members))
    elif not init_from.exists():
      raise FileNotFoundError(f"--init-from {init_from} does not exist; pass a run folder")
  name = "sweep" if sweep is not None else "train"
  if resume and not run_dir_lib.has_checkpoint(run_dir):
    run_dir_lib.check_new(run_dir, force=False)  # refuses a folder with what a run never writes
    resume = False  # the same run, from its saved config, as a new one
    print(
      f"{run_dir} has no checkpoint yet (the run stopped before its first one): starting it "
      "over from its saved config"
    )
  elif not resume and run_dir_lib.check_new(run_dir, force) == "restart":
    print(f"{run_dir} holds a run that stopped before its first checkpoint: starting it over")

  # -- nothing is written before the networks are built (and restored) ---------------------------
  t_start = time.time()
  n_members = None if members is None else len(members)
  tr = agent_registry.of(cfg).trainer(cfg, devices=devices, members=n_members)
  ev = train_eval.TrainingEval(tr)
  if members is None:
    ts = tr.init(jax.random.PRNGKey(cfg.seed))
  else:
    ts = tr.init_members(members)
  sources = None
  resumed_at = None
  if resume:
    log = print if primary else (lambda line: None)
    ts, last, had_replay = checkpoints.restore_latest(run_dir, ts, log=log)
    ts = tr.place(ts)
    resumed_at = (int(np.max(ts.epoch)), int(np.max(ts.env_steps)))
    print(
      f"resumed {last} at {resumed_at[1]:,} env steps"
      + ("" if had_replay else " (no replay saved: buffer starts empty)")
    )
  elif init_from is not None:
    src_agent = checkpoints.source_agent(init_from)
    if src_agent not in (None, cfg.agent):
      if members is not None:
        raise ValueError(
          f"--init-from {init_from} is a {src_agent} run; a sweep starts from runs of its own "
          f"agent ({cfg.agent})"
        )
      ts, src_steps = checkpoints.start_from_policy(init_from, ts, cfg.env)
      ts = tr.place(ts)
      sources = {"path": str(init_from.resolve()), "env_steps": src_steps, "agent": src_agent}
      print(
        f"policy of the {src_agent} run {init_from} ({src_steps:,} env steps there); the rest "
        "of the learner, env steps, epochs and replay fresh"
      )
    elif members is None:
      ts, src_steps = checkpoints.restore_networks(init_from, ts, cfg.env)
      ts = tr.place(ts)
      sources = {"path": str(init_from.resolve()), "env_steps": src_steps}
      print(
        f"networks from {init_from} ({src_steps:,} env steps there); env steps, epochs and "
        "replay fresh; gradient steps go on from the source's"
      )
    else:
      ts, srcs = sweep_lib.start_members_from(init_from, ts, len(members), cfg.env)
      ts = tr.place(ts)
      sources = [str(pathlib.Path(p).resolve()) for p in srcs]
      print(f"members start from {', '.join(dict.fromkeys(str(p) for p in srcs))}")

  # -- the first write -----------------------------------------------------------------------------
  if resume and resume_limits and primary:  # the original command stays; each change appended
    _update_config_json(
      run_dir,
      config=dataclasses.asdict(cfg),
      resumed_with={"command": command, "limits": resume_limits, "git_sha": git_sha()},
    )
  elif not resume and primary:
    started.append(run_dir_lib.start(run_dir, command, resources.version()))
    _write_config(run_dir, cfg, sweep, command, init_from=sources)
  distributed.barrier("run folder ready")
  t_c = time.time()
  if progress:  # on a CPU this takes minutes, and nothing else shows meanwhile
    print("compiling the training epoch ...", flush=True)
  epoch_fn = signals.run_interruptibly(lambda: tr.epoch.lower(ts).compile())
  compile_s = time.time() - t_c
  if progress:
    print(f"compiled in {compile_s:.0f} s; training", flush=True)
  stop.in_epochs = True
  n_rows = 1 if members is None else len(members)
  member_dirs = (
    [run_dir] if members is None else [sweep_lib.member_dir(run_dir, i) for i in range(n_rows)]
  )
  loggers = [
    reporting.RunLogger(d, resumed_at=resumed_at) if primary else reporting.NullLogger()
    for d in member_dirs
  ]
  bar = tqdm(
    total=cfg.max_env_steps,
    initial=int(np.max(ts.env_steps)),
    unit="env-step",
    unit_scale=True,
    dynamic_ncols=True,
    disable=not progress,
    desc=None if members is None else f"sweep of {n_rows}",
  )
  curves: list[list[float]] = [[] for _ in range(n_rows)]
  reached: list[tuple[int, float] | None] = [None] * n_rows
  eval_success = np.full(n_rows, math.nan)
  eval_total_s = 0.0
  status = "budget"

  def per_member(tree) -> list[dict]:
    host = jax.device_get(tree)
    return [
      {k: float(np.asarray(v).reshape(-1)[i] if members else v) for k, v in host.items()}
      for i in range(n_rows)
    ]

  def finish_epoch(epoch: int) -> None:
    nonlocal eval_success
    got = signals.run_interruptibly(functools.partial(ev.success, ts, ev.key(epoch)))
    eval_success = np.atleast_1d(np.asarray(got, np.float64))

  # the epochs (a first signal: stop after the current one, then save)
  while int(np.max(ts.env_steps)) < cfg.max_env_steps:
    t0 = time.time()
    ts, m = signals.run_interruptibly(functools.partial(epoch_fn, ts))
    rows_m = per_member(m)
    epoch_s = time.time() - t0
    bad = sorted({k for r in rows_m for k, v in r.items() if not math.isfinite(v)})
    if bad:
      bar.close()
      who = [i for i, r in enumerate(rows_m) if any(not math.isfinite(v) for v in r.values())]
      last = checkpoints.latest_checkpoint(run_dir)
      raise TrainingDiverged(
        f"non-finite {', '.join(bad)} at epoch {int(np.max(ts.epoch))}"
        + ("" if members is None else f" in member(s) {', '.join(map(str, who))}")
        + f"; the run stopped. Last good checkpoint: {last}. Lower the learning rate "
        "or check the environment for NaNs."
      )
    epoch = int(np.max(ts.epoch))
    over_wall = bool(cfg.max_wall_s) and time.time() - t_start >= cfg.max_wall_s
    last_epoch = (
      int(np.max(ts.env_steps)) >= cfg.max_env_steps
      or over_wall
      or distributed.any_process(stop.requested is not None)
    )
    evaluated = epoch % cfg.eval_every == 0 or last_epoch
    t_eval = time.time()
    if evaluated:
      finish_epoch(epoch)
    eval_s = time.time() - t_eval
    eval_total_s += eval_s
    wall = time.time() - t_start
    steps = int(np.max(ts.env_steps))
    grad = np.atleast_1d(jax.device_get(ts.grad_steps()))
    for i, (logger, mi) in enumerate(zip(loggers, rows_m)):
      e_i = float(eval_success[i]) if evaluated else math.nan
      curves[i].append(e_i)
      if reached[i] is None and evaluated and e_i >= cfg.target_success:
        reached[i] = (epoch, wall)
      logger.log(
        {
          "epoch": epoch,
          "env_steps": steps,
          "grad_steps": int(grad[i]),
          "wall_s": wall,
          "epoch_s": epoch_s,
          "eval_s": eval_s,  # the evaluation after this epoch (0 without one)
          "env_steps_per_s": cfg.epoch_env_steps / epoch_s,
          # NaN in epochs without an evaluation (eval_every > 1): the log holds measurements only
          "eval_success": e_i,
          **mi,
        }
      )
    bar.update(cfg.epoch_env_steps)
    m0 = rows_m[0]
    post = {"sps": f"{cfg.epoch_env_steps * n_rows / epoch_s:.3g}"}
    post["success"] = (
      f"{eval_success[0]:.2f}" if members is None else f"{np.nanmean(eval_success):.2f} mean"
    )
    post["train"] = f"{np.mean([r['train_success'] for r in rows_m]):.2f}"
    if "difficulty" in m0:
      post["difficulty"] = f"{m0['difficulty']:.2f}"
    bar.set_postfix(**post)
    if distributed.any_process(stop.requested is not None):
      status = "interrupted"
      break
    if epoch % cfg.checkpoint_every == 0:
      checkpoints.save(run_dir, ts, cfg.save_replay)
    if all(r is not None for r in reached):
      status = "target"
      break
    if over_wall:
      status = "wall"
      break
  bar.close()
  wall_s = time.time() - t_start
  path = checkpoints.save(run_dir, ts, cfg.save_replay)
  env_steps = int(np.max(ts.env_steps))
  summary = {
    "status": status,
    "env_steps": env_steps,
    "grad_steps": int(np.max(jax.device_get(ts.grad_steps()))),
    "epochs": int(np.max(ts.epoch)),
    "eval_success": float(eval_success[0]) if members is None else eval_success.tolist(),
    "wall_s": wall_s,
    "compile_s": compile_s,
    "eval_s": eval_total_s,
    "device": str(jax.devices()[0]),
    "processes": jax.process_count(),
    "devices": len(tr.devices),
    "run_dir": str(run_dir),
  }
  if members is not None:
    summary["members"] = [
      {
        "learning_rate": lr,
        "gamma": g,
        "tau": t,
        "seed": s,
        "final_eval_success": curves[i][-1],
        "target_reached": None
        if reached[i] is None
        else {"epoch": reached[i][0], "wall_s": reached[i][1]},
      }
      for i, (lr, g, t, s) in enumerate(members)
    ]
  if not primary:
    for logger in loggers:
      logger.close()
    return summary
  provenance = {"command": command, "git_sha": git_sha(), "train_summary": summary}
  if members is None:
    checkpoints.export_policy(run_dir, ts, cfg, provenance)
  else:
    for i, member in enumerate(members):
      ts_i = sweep_lib.member_state(ts, i)
      checkpoints.save(member_dirs[i], ts_i, with_replay=False, keep=1)
      checkpoints.export_policy(
        member_dirs[i],
        ts_i,
        _member_cfg(cfg, member),
        {
          **provenance,
          "sweep_member": summary["members"][i],
          "init_from": None if sources is None else sources[i],
        },
      )
    table = sweep_lib.write_summary(run_dir, members, curves, reached)
    print(table)
  for d in member_dirs:
    rows = reporting.read_metrics(d)
    reporting.plot_learning_curve(
      rows,
      d / "learning_curve.png",
      title=f"{d.name}: {cfg.env.sim.scene} scene, {cfg.num_envs} envs",
    )
  if status == "interrupted":
    print(
      f"stopped by {stop.requested}: saved {path}; continue with "
      f"`dockgrasp {name} --resume {run_dir}`"
    )
  elif final_eval and cfg.final_eval_episodes > 0:
    stop.in_epochs = False  # the run is saved: a signal now skips the final evaluation
    try:
      summary["final_eval"] = signals.run_interruptibly(lambda: final_evaluation(tr, ts, cfg))
      print(tables.console_table(summary["final_eval"], lift_m=cfg.env.reward.success_lift_m))
    except signals.Interrupted as e:
      summary["status"] = "interrupted"
      print(f"\n{e.signame}: final evaluation skipped; the run is saved in {run_dir}")
  files.write_json(run_dir / "summary.json", summary)
  for logger in loggers:
    logger.close()
  return summary


def final_evaluation(tr, ts, cfg: config.TrainConfig) -> list[dict]:
  """The trained deterministic policy (each member of a sweep, side by side on the same
  episodes) on the dock at each of cfg.final_eval_sea_states, with the run's own wave model
  (cfg.env.sim.waves.model), episodes seeded by cfg.seed + 7."""
  policy = tr.policy
  # Host copies: the rollout then runs on this process's devices alone (multi-process safe).
  params = jax.device_get(ts.policy_params())
  spec = evaluate.EvalSpec(
    env=cfg.env,
    sea_states=tuple(cfg.final_eval_sea_states),
    wave_model=cfg.env.sim.waves.model,
    episodes=cfg.final_eval_episodes,
    seconds=cfg.final_eval_seconds,
    seed=cfg.seed + 7,
  )
  if tr.members is None:
    agents = [evaluate.Agent("policy", policy, params)]
  else:
    names = [sweep_lib.MEMBER_DIR.format(i) for i in range(tr.members)]
    agents = evaluate.stacked_agents(names, policy, params)
  return evaluate.evaluate(spec, agents).rows
