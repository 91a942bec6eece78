"""An Optuna study of TrainConfigs: its storage, sampler and pruner, and the trials run as the
members of vmapped programs (programs.py).

  tuner = Tuner(base, params, objective, storage_url, name, ...)
  tuner.run(n_trials, members, stop)

Trials are grouped into programs by their structure (the values of the parameters that shape the
compiled program: batch, updates per step, widths; space.structure). A program's first trial is
sampled freely; its other members, and the trials that replace pruned or finished ones, are
sampled with that structure fixed (Optuna's PartialFixedSampler), so the sampler still chooses
their learning rates, gamma and tau. A program takes at most `trials_per_program` trials, so that
the structure is searched too; then the next program starts with a freely sampled trial.

The study records its base config (`base_config`), every trial's worker (host and process id) and
evaluation curve (user attributes). Trials left running by a process of this host that is gone
(a crash, a kill) are marked failed when a worker starts; finished trials are never touched. A
stop request (Ctrl-C, SIGTERM) fails the running trials after the current epoch, so that
`--resume` (or any worker) continues with the finished ones. Trials count towards `n_trials`
once complete or pruned.
"""

from __future__ import annotations

import dataclasses
import json
import os
import pathlib
import socket
import time
import warnings

import optuna
import sqlalchemy.exc

from dockgrasp_mjx import config, signals
from dockgrasp_mjx.tune import objective as objective_lib, programs, space

warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)
SAMPLERS = ("tpe", "random", "cmaes")
PRUNERS = ("median", "halving", "none")
FINISHED = (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.PRUNED)


def sqlite_url(path: pathlib.Path) -> str:
  return f"sqlite:///{pathlib.Path(path).resolve()}"


def storage(url: str) -> optuna.storages.RDBStorage:
  """The study's database at SQLAlchemy `url` (SQLite waits up to 60 s for another worker's
  lock instead of failing)."""
  kwargs = (
    {"connect_args": {"timeout": 60}} if url.startswith("sqlite") else {"pool_pre_ping": True}
  )
  error = None
  for attempt in range(3):
    try:
      return optuna.storages.RDBStorage(url, engine_kwargs=kwargs)
    except sqlalchemy.exc.DBAPIError as e:  # the database's own error: a server that is not
      error = e  # there, or another worker creating the same tables now (then theirs exist)
      time.sleep(1.0 + attempt)
    except Exception as e:  # noqa: BLE001 - SQLAlchemy's others, e.g. a bad URL: no retry
      error = e
      break
  why = " ".join(str(error).split())[:200]
  raise ValueError(f"--storage {url}: cannot open it ({why})") from None


def sampler(name: str, seed: int | None) -> optuna.samplers.BaseSampler:
  if name == "tpe":
    return optuna.samplers.TPESampler(seed=seed, multivariate=True, n_startup_trials=6)
  if name == "random":
    return optuna.samplers.RandomSampler(seed=seed)
  if name == "cmaes":
    return optuna.samplers.CmaEsSampler(seed=seed, warn_independent_sampling=False)
  raise ValueError(f"--sampler {name!r}: choose one of {', '.join(SAMPLERS)}")


def pruner(name: str, startup_trials: int, warmup_env_steps: int) -> optuna.pruners.BasePruner:
  if name == "median":
    return optuna.pruners.MedianPruner(
      n_startup_trials=startup_trials, n_warmup_steps=warmup_env_steps
    )
  if name == "halving":
    return optuna.pruners.SuccessiveHalvingPruner(min_resource=max(warmup_env_steps, 1))
  if name == "none":
    return optuna.pruners.NopPruner()
  raise ValueError(f"--pruner {name!r}: choose one of {', '.join(PRUNERS)}")


def _suggest(trial: optuna.Trial, p: space.Param):
  if p.choices is not None:
    return trial.suggest_categorical(p.name, p.labels())
  if p.integer:
    step = int(p.step) if p.step else 1
    return trial.suggest_int(p.name, int(p.low), int(p.high), step=step, log=p.log)
  return trial.suggest_float(p.name, p.low, p.high, step=p.step, log=p.log)


def worker_id() -> str:
  return f"{socket.gethostname()}:{os.getpid()}"


def _alive(pid: int) -> bool:
  try:
    os.kill(pid, 0)
  except ProcessLookupError:
    return False
  except PermissionError:
    return True
  return True


def fail_stale(study: optuna.Study) -> list[int]:
  """Marks failed the running trials whose worker was a process of this host that is gone;
  returns their numbers."""
  host = socket.gethostname()
  stale = []
  for t in study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.RUNNING,)):
    who = str(t.user_attrs.get("worker", ""))
    name, _, pid = who.rpartition(":")
    if name == host and pid.isdigit() and int(pid) != os.getpid() and not _alive(int(pid)):
      study.tell(t.number, state=optuna.trial.TrialState.FAIL, skip_if_finished=True)
      stale.append(t.number)
  return stale


def base_json(cfg: config.TrainConfig) -> str:
  return json.dumps(dataclasses.asdict(cfg), sort_keys=True)


def open_study(
  url: str,
  name: str,
  direction: str,
  base: config.TrainConfig,
  smp: optuna.samplers.BaseSampler,
  prn: optuna.pruners.BasePruner,
  create: bool,
  join: bool,
) -> optuna.Study:
  """The study `name` in `url`: created (create), joined or continued (join); a study of
  another base config or direction is refused."""
  st = storage(url)
  exists = name in [s.study_name for s in optuna.get_all_study_summaries(st)]
  if exists and not join:
    raise ValueError(
      f"study {name!r} exists in {url}; continue it with --resume (or name another --study)"
    )
  if not exists and not create:
    raise ValueError(f"no study {name!r} in {url} to continue; start it without --resume")
  study = optuna.create_study(
    storage=st,
    sampler=smp,
    pruner=prn,
    study_name=name,
    direction=direction,
    load_if_exists=True,
  )
  if study.direction.name.lower() != direction:
    raise ValueError(
      f"study {name!r} {study.direction.name.lower()}s its objective; this one {direction}s: "
      "use the same --objective"
    )
  saved = study.user_attrs.get("base_config")
  if saved is None:
    study.set_user_attr("base_config", base_json(base))
  elif config.from_dict(config.TrainConfig, json.loads(saved)) != base:  # added fields: defaults
    raise ValueError(
      f"study {name!r} searches around another base config; pass the --preset, --env, "
      "--conditions and flags it was started with"
    )
  return study


class Tuner:
  """Runs a study's trials as programs of `members` members (see the module's doc)."""

  def __init__(
    self,
    study: optuna.Study,
    base: config.TrainConfig,
    params: list[space.Param],
    objective: objective_lib.Objective,
    trials_dir: pathlib.Path | None = None,
    log=print,
  ):
    self.study = study
    self.base = base
    self.params = params
    self.objective = objective
    self.trials_dir = trials_dir
    self.log = log
    self._base_sampler = study.sampler
    self._trials: dict[int, optuna.Trial] = {}
    self._curves: dict[
      int, list
    ] = {}  # per running trial: [env steps, success, cost s] per evaluation
    self.searches_seed = any("seed" in p.fields for p in params)

  # -- trials ---------------------------------------------------------------------------------
  def counts(self) -> tuple[int, int]:
    """(finished, running) trials of the study, all workers."""
    trials = self.study.get_trials(deepcopy=False)
    done = sum(t.state in FINISHED for t in trials)
    running = sum(t.state == optuna.trial.TrialState.RUNNING for t in trials)
    return done, running

  def ask(self, fixed: dict | None = None) -> tuple[optuna.Trial, dict, config.TrainConfig]:
    """A new trial (with the structure `fixed`, Optuna values); its config values and config."""
    if fixed:  # the sampler is asked at each suggest: keep it fixed until they are done
      self.study.sampler = optuna.samplers.PartialFixedSampler(fixed, self._base_sampler)
    try:
      trial = self.study.ask()
      values = {p.name: p.value(_suggest(trial, p)) for p in self.params}
    finally:
      self.study.sampler = self._base_sampler
    trial.set_user_attr("worker", worker_id())
    cfg = space.apply(self.base, self.params, values)
    if not self.searches_seed:
      cfg = dataclasses.replace(cfg, seed=self.base.seed + trial.number)
    cfg.validate(1)
    self._trials[trial.number] = trial
    self._curves[trial.number] = []
    return trial, values, cfg

  def _slot(self, trial: optuna.Trial, cfg: config.TrainConfig) -> programs.Slot:
    metrics = None
    if self.trials_dir is not None:
      d = self.trials_dir / f"trial_{trial.number:04d}"
      d.mkdir(parents=True, exist_ok=True)
      metrics = d / "metrics.jsonl"
    return programs.Slot(handle=trial.number, member=programs.member_of(cfg), metrics=metrics)

  def decide(self, number: int, row: dict) -> str:
    """After an evaluation of trial `number`: report it; tell the study when it is done."""
    trial = self._trials[number]
    success = float(row["success"])
    curve = self._curves[number]
    curve.append([row["env_steps"], success, round(row["cost_s"], 1)])
    best = max(c[1] for c in curve)
    trial.set_user_attr("curve", curve)
    trial.set_user_attr("cost_s", row["cost_s"])
    trial.report(self.objective.intermediate(success), step=int(row["env_steps"]))
    if self.objective.reached(success) or row["last"]:
      value = self.objective.final(row, best)
      trial.set_user_attr("reached_target", best >= self.objective.target)
      self.study.tell(trial, value)
      self._forget(number)
      return "done"
    if trial.should_prune():
      self.study.tell(trial, state=optuna.trial.TrialState.PRUNED)
      self._forget(number)
      return "prune"
    return "go"

  def _forget(self, number: int) -> None:
    self._trials.pop(number, None)
    self._curves.pop(number, None)

  def fail_running(self, reason: str) -> list[int]:
    """Fails this worker's running trials (a stop): returns their numbers."""
    numbers = list(self._trials)
    for n in numbers:
      self._trials[n].set_user_attr("stopped", reason)
      self.study.tell(n, state=optuna.trial.TrialState.FAIL, skip_if_finished=True)
    self._trials.clear()
    return numbers

  # -- programs -------------------------------------------------------------------------------
  def run(
    self, n_trials: int, members: int, stop: signals.StopRequest, trials_per_program: int = 0
  ) -> int:
    """Programs of `members` trials until the study has n_trials finished ones (or a stop);
    returns the programs run. trials_per_program: 0 = 2 x members."""
    limit = trials_per_program or 2 * members
    n_programs = 0
    while stop.requested is None:
      done, running = self.counts()
      free = n_trials - done - running
      if free <= 0:
        if running and not self._trials:
          self.log(f"{running} trial(s) of other workers still run; this worker is done")
        break
      k = min(members, free)
      leader, values, cfg = self.ask()
      fixed = {n: space.label(v) for n, v in space.structure(self.params, values).items()}
      slots = [self._slot(leader, cfg)]
      for _ in range(k - 1):
        trial, _, c = self.ask(fixed)
        slots.append(self._slot(trial, c))
      started = [k]

      def refill(fixed=fixed, started=started):
        done, running = self.counts()
        if started[0] >= limit or done + running >= n_trials:
          return None
        started[0] += 1
        trial, _, c = self.ask(fixed)
        return self._slot(trial, c)

      shape = ", ".join(f"{n}={v}" for n, v in fixed.items())
      self.log(f"program {n_programs + 1}: {k} members ({shape or 'no structural parameters'})")
      result = programs.run_program(
        dataclasses.replace(cfg, seed=self.base.seed),
        slots,
        self.decide,
        refill,
        stop,
        progress=self.log,
      )
      n_programs += 1
      self.log(
        f"program {n_programs} ran {result.epochs} epochs in {result.wall_s:.0f} s "
        f"({result.compile_s:.0f} s compiling); {started[0]} trials"
      )
    return n_programs
