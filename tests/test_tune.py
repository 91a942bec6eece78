"""`dockgrasp tune`: the search space in config terms, the objectives on hand-worked curves, trials
batched into one program with pruned members replaced, and the study's storage: resume after a
killed worker keeps the finished trials, two workers share one SQLite (and PostgreSQL) study."""

import dataclasses
import json
import os
import pathlib
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time

import optuna
import pytest

from dockgrasp_mjx import config, presets, signals
from dockgrasp_mjx.tune import objective, report, space, study as study_lib

REPO = pathlib.Path(__file__).resolve().parents[1]


# -- the search space ---------------------------------------------------------------------------
def test_flags_parse_into_params_of_config_fields():
  lr = space.parse_flag("sac.learning_rate=log:1e-4:1e-3")
  assert (lr.fields, lr.low, lr.high, lr.log, lr.integer) == (
    ("sac.learning_rate",),
    1e-4,
    1e-3,
    True,
    False,
  )
  assert lr.per_member
  up = space.parse_flag("updates_per_step=int:8:32:8")
  assert (up.integer, up.step, up.per_member) == (True, 8.0, False)
  width = space.parse_flag("sac.actor_hidden+sac.critic_hidden=choice:128x3,64-128")
  assert width.fields == ("sac.actor_hidden", "sac.critic_hidden")
  assert width.choices == ((128, 128, 128), (64, 128))
  assert width.labels() == ["128x3", "64-128"]
  assert width.value("64-128") == (64, 128)
  batch = space.parse_flag("sac.batch_size=choice:128,256")
  assert batch.choices == (128, 256) and batch.labels() == [128, 256]


@pytest.mark.parametrize(
  "flag, words",
  [
    ("sac.learnin_rate=log:1e-4:1e-3", "has no field 'learnin_rate'"),
    ("sac=float:0:1", "is a config section"),
    ("sac.learning_rate=log:0:1e-3", "needs low > 0"),
    ("sac.learning_rate=float:1e-3:1e-4", "must be below high"),
    ("sac.batch_size=choice:128,12.5", "is an int field"),
    ("sac.actor_hidden=choice:128,256", "is a tuple"),
    ("sac.learning_rate", "expected FIELD=SPEC"),
    ("sac.learning_rate=uniform:1:2", "expected FIELD=SPEC"),
  ],
)
def test_bad_flags_are_one_line_naming_the_fix(flag, words):
  with pytest.raises(ValueError, match=words) as e:
    space.parse_flag(flag)
  assert "\n" not in str(e.value)


def test_a_toml_file_is_the_same_space_and_applies_to_a_config(tmp_path):
  f = tmp_path / "space.toml"
  f.write_text(
    "[params.lr]\nfield = 'sac.learning_rate'\nlow = 1e-4\nhigh = 1e-3\nlog = true\n"
    "[params.updates]\nfield = 'updates_per_step'\nchoices = [8, 16]\n"
    "[params.width]\nfields = ['sac.actor_hidden', 'sac.critic_hidden']\n"
    "choices = [[64, 64], [128, 128, 128]]\n"
    "[params.envs]\nfield = 'num_envs'\nlow = 64\nhigh = 256\n"
  )
  params = space.combine(space.load(f))
  assert [p.name for p in params] == ["lr", "updates", "width", "envs"]
  assert params[3].integer  # both ends integers
  base = presets.train_preset("cpu")
  values = {"lr": 5e-4, "updates": 8, "width": (64, 64), "envs": 128}
  cfg = space.apply(base, params, values)
  assert cfg.sac.learning_rate == 5e-4 and cfg.updates_per_step == 8 and cfg.num_envs == 128
  assert cfg.sac.actor_hidden == cfg.sac.critic_hidden == (64, 64)
  assert cfg.sac.gamma == base.sac.gamma and cfg.env == base.env  # the rest is the base's
  assert space.structure(params, values) == {"updates": 8, "width": (64, 64), "envs": 128}
  with pytest.raises(ValueError, match="searched by both"):
    space.combine(params + [space.parse_flag("updates_per_step=int:1:4")])
  cpu = space.combine(space.load("cpu"))  # the built-in space holds the cpu preset's values
  c = presets.train_preset("cpu")
  own = {"sac.learning_rate": 3e-4, "sac.batch_size": c.sac.batch_size}
  own |= {"updates_per_step": c.updates_per_step, cpu[3].name: c.sac.actor_hidden}
  assert space.apply(c, cpu, own) == c
  assert all(
    p.low <= own[p.name] <= p.high if p.choices is None else own[p.name] in p.choices for p in cpu
  )
  bad = tmp_path / "bad.toml"
  bad.write_text("[params.lr]\nfield = 'sac.learning_rate'\nlow = 1e-4\n")
  with pytest.raises(ValueError, match="needs low and high"):
    space.load(bad)


# -- objectives ---------------------------------------------------------------------------------
def test_objectives_on_hand_worked_rows():
  row = {"env_steps": 51_200, "cost_s": 120.0, "success": 0.97}
  t = objective.Objective("time", 0.95)
  assert t.direction == "minimize" and t.reached(0.97) and not t.reached(0.9)
  assert t.final(row, 0.97) == 120.0
  assert t.intermediate(0.25) == 0.75
  # short of the target at the budget: cost * target / best = 120 * 0.95 / 0.5
  assert t.final({**row, "success": 0.4}, 0.5) == pytest.approx(228.0)
  # nothing learnt: the best is floored at 0.05
  assert t.final({**row, "success": 0.0}, 0.0) == pytest.approx(120.0 * 0.95 / 0.05)
  e = objective.Objective("env_steps", 0.95)
  assert e.final(row, 0.97) == 51_200
  s = objective.Objective("success", 0.95)
  assert s.direction == "maximize" and not s.reached(1.0) and s.final(row, 0.99) == 0.97
  with pytest.raises(ValueError, match="choose one of"):
    objective.Objective("speed", 0.9)


# -- trials batched into one program ------------------------------------------------------------
def _smoke_base():
  return presets.train_preset("smoke")


def test_pruned_members_are_replaced_by_new_trials_in_the_same_program(tmp_path):
  """4 trials in a program of 2 members: the threshold (1 - success > 0.5) prunes every trial at its first
  evaluation (smoke success is 0), and each freed member takes the next trial, which starts
  from 0 env steps with the program's structure and its own learning rate."""
  base = _smoke_base()
  params = space.combine(
    [
      space.parse_flag("sac.learning_rate=log:1e-4:1e-3"),
      space.parse_flag("sac.batch_size=choice:16,32"),
    ]
  )
  st = optuna.create_study(
    storage=study_lib.sqlite_url(tmp_path / "s.db"),
    sampler=optuna.samplers.RandomSampler(seed=1),
    pruner=optuna.pruners.ThresholdPruner(upper=0.5),
    direction="minimize",
  )
  st.set_user_attr("base_config", study_lib.base_json(base))
  tuner = study_lib.Tuner(
    st, base, params, objective.Objective("time", 0.9), trials_dir=tmp_path / "trials",
    log=lambda line: None,
  )  # fmt: skip
  programs = tuner.run(4, 2, signals.StopRequest())
  trials = st.get_trials()
  assert programs == 1 and len(trials) == 4
  assert [t.state for t in trials] == [optuna.trial.TrialState.PRUNED] * 4
  per_epoch = base.epoch_env_steps
  for t in trials:  # each ran one epoch before its evaluation pruned it
    assert t.user_attrs["curve"][0][0] == per_epoch
    assert t.intermediate_values == {per_epoch: 1.0}
  assert len({t.params["sac.batch_size"] for t in trials}) == 1  # one program, one structure
  assert len({t.params["sac.learning_rate"] for t in trials}) == 4
  rows = [json.loads(line) for line in (tmp_path / "trials/trial_0002/metrics.jsonl").open()]
  assert [r["epoch"] for r in rows] == [1] and rows[0]["program_epoch"] == 2
  written = report.write(st, params, tmp_path, "sqlite:///x")
  assert "best_config.json" not in written  # nothing complete
  assert report.markdown(report.trial_rows(st, params)).count("| pruned |") == 4


def test_best_config_file_trains_as_dockgrasp_train_config(tmp_path):
  base = _smoke_base()
  params = [space.parse_flag("sac.learning_rate=log:1e-4:1e-3")]
  st = optuna.create_study(storage=study_lib.sqlite_url(tmp_path / "s.db"), direction="minimize")
  st.set_user_attr("base_config", study_lib.base_json(base))
  for value in (30.0, 10.0):
    t = st.ask()
    t.suggest_float("sac.learning_rate", 1e-4, 1e-3, log=True)
    st.tell(t, value)
  best_lr = st.best_trial.params["sac.learning_rate"]
  report.write(st, params, tmp_path, "sqlite:///x")
  body = json.loads((tmp_path / "best_config.json").read_text())
  assert body["trial"] == st.best_trial.number and body["train"].startswith(
    "dockgrasp train --config"
  )
  from dockgrasp_mjx.cli import train

  cfg = train.config_of(["--config", str(tmp_path / "best_config.json")])
  assert cfg == config.from_dict(config.TrainConfig, body["config"])
  assert cfg.sac.learning_rate == best_lr and cfg.num_envs == base.num_envs
  over = train.config_of(["--config", str(tmp_path / "best_config.json"), "--seed", "5"])
  assert over.seed == 5 and over.sac.learning_rate == best_lr


def test_the_result_of_a_time_study_is_the_best_trial_that_reached_the_target(tmp_path):
  """A trial short of the target scores a projection (here 700 * 0.95 / 0.9375 = 709) that
  undercuts one that got there at 780 s; the study's result is the latter."""
  st = optuna.create_study(storage=study_lib.sqlite_url(tmp_path / "s.db"), direction="minimize")
  t = objective.Objective("time", 0.95)
  for cost, best in ((780.0, 1.0), (700.0, 0.9375)):
    trial = st.ask()
    trial.suggest_float("x", 0, 1)
    trial.set_user_attr("reached_target", best >= t.target)
    st.tell(trial, t.final({"cost_s": cost, "env_steps": 0, "success": best}, best))
  assert st.best_trial.number == 1 and st.best_trial.value == pytest.approx(709.33, abs=0.01)
  assert report.best_trial(st).number == 0


# -- the command: storage, resume, workers ------------------------------------------------------
@pytest.fixture(scope="module")
def cache(tmp_path_factory):
  """A compile cache shared by this module's worker processes: the first compiles, the rest
  load its programs."""
  return tmp_path_factory.mktemp("xla_cache")


def _tune(args, cache, **kw):
  env = {**os.environ, "JAX_COMPILATION_CACHE_DIR": str(cache)}
  env["JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS"] = "0"
  cmd = [sys.executable, "-m", "dockgrasp_mjx", "tune", "--preset", "smoke", *args]
  return subprocess.Popen(
    cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, **kw
  )


SPACE = ["--param", "sac.learning_rate=log:1e-4:1e-3", "--pruner", "none", "--sampler", "random"]


def _trials(url, name="shared"):
  st = optuna.load_study(study_name=name, storage=study_lib.storage(url))
  return st.get_trials()


def _by(trials, pid, state):
  return [
    t
    for t in trials
    if t.state.name == state and t.user_attrs.get("worker", "").endswith(f":{pid}")
  ]


def test_two_workers_share_one_sqlite_study_and_a_killed_one_loses_no_finished_trial(
  tmp_path, cache
):
  """Two worker processes on one SQLite study; the first is killed (SIGKILL, a crash) once it
  has finished a trial and runs another; the second finishes what it can; a third, --resume in
  the killed one's folder, fails the killed trial and completes the study. The trials finished
  before the kill are untouched."""
  url = study_lib.sqlite_url(tmp_path / "shared.db")
  # trials of 10 smoke epochs (a few seconds each), one per program member, one program each
  args = [*SPACE, "--trials", "4", "--members", "1", "--max-env-steps", "800"]
  args += ["--storage", url, "--study", "shared"]
  w1, w2 = (_tune([*args, "--out", str(tmp_path / f"w{i}")], cache) for i in (1, 2))
  deadline, trials = time.time() + 400, []
  while time.time() < deadline and w1.poll() is None:
    time.sleep(0.2)
    try:
      trials = _trials(url)
    except Exception:  # noqa: BLE001 - the study is still being created
      continue
    if _by(trials, w1.pid, "COMPLETE") and _by(trials, w1.pid, "RUNNING"):
      break
  assert w1.poll() is None, w1.communicate()[0][-2000:]
  w1.send_signal(signal.SIGKILL)
  w1.wait()
  before = {t.number: t.value for t in _trials(url) if t.state.name == "COMPLETE"}
  text2 = w2.communicate(timeout=400)[0]
  assert w2.returncode == 0, text2[-2000:]
  trials = _trials(url)
  assert _by(trials, w1.pid, "COMPLETE") and _by(trials, w2.pid, "COMPLETE")  # both took trials
  assert [t.state.name for t in trials].count("RUNNING") == 1  # the killed worker's
  w3 = _tune([*args, "--out", str(tmp_path / "w1"), "--resume"], cache)
  text = w3.communicate(timeout=400)[0]
  assert w3.returncode == 0, text[-2000:]
  assert "marked failed" in text
  trials = _trials(url)
  states = [t.state.name for t in trials]
  assert states.count("COMPLETE") == 4 and states.count("FAIL") == 1 and "RUNNING" not in states
  assert {t.number: t.value for t in trials if t.number in before} == before  # untouched
  for name in ("trials.csv", "trials.md", "best_config.json", "history.png"):
    assert (tmp_path / "w1" / name).is_file(), name
  assert "optuna-dashboard sqlite:///" in text


def test_a_second_start_of_a_study_asks_for_resume_and_a_changed_base_is_refused(tmp_path):
  url = study_lib.sqlite_url(tmp_path / "s.db")
  base = _smoke_base()
  smp, prn = optuna.samplers.RandomSampler(), optuna.pruners.NopPruner()
  study_lib.open_study(url, "t", "minimize", base, smp, prn, create=True, join=False)
  with pytest.raises(ValueError, match="continue it with --resume"):
    study_lib.open_study(url, "t", "minimize", base, smp, prn, create=True, join=False)
  with pytest.raises(ValueError, match="no study 'u'"):
    study_lib.open_study(url, "u", "minimize", base, smp, prn, create=False, join=True)
  with pytest.raises(ValueError, match="use the same --objective"):
    study_lib.open_study(url, "t", "maximize", base, smp, prn, create=False, join=True)
  other = dataclasses.replace(base, num_envs=16)
  with pytest.raises(ValueError, match="another base config"):
    study_lib.open_study(url, "t", "minimize", other, smp, prn, create=False, join=True)
  again = study_lib.open_study(url, "t", "minimize", base, smp, prn, create=False, join=True)
  assert again.study_name == "t"


def _two_workers(url, tmp_path, cache):
  args = [*SPACE, "--trials", "4", "--members", "1", "--storage", url, "--study", "shared"]
  ps = [_tune([*args, "--out", str(tmp_path / f"w{i}")], cache) for i in range(2)]
  outs = [p.communicate(timeout=500)[0] for p in ps]
  for p, text in zip(ps, outs):
    assert p.returncode == 0, text[-2000:]
  trials = _trials(url)
  assert [t.state.name for t in trials] == ["COMPLETE"] * 4
  assert all(_by(trials, p.pid, "COMPLETE") for p in ps)  # both took trials of the one study


def _pg_bin():
  for d in ("/usr/lib/postgresql",):
    found = sorted(pathlib.Path(d).glob("*/bin/initdb")) if pathlib.Path(d).is_dir() else []
    if found:
      return found[-1].parent
  initdb = shutil.which("initdb")
  return pathlib.Path(initdb).parent if initdb else None


@pytest.mark.slow  # ~2-3 min on 2 cores: out of the default run (CI's 15 min); -m slow runs it
def test_two_workers_share_one_postgresql_study(tmp_path, cache):
  """The same two workers against a PostgreSQL server this test starts (initdb, pg_ctl)."""
  pg = _pg_bin()
  if pg is None:
    pytest.skip(
      "PostgreSQL's initdb / pg_ctl are not installed (Debian: apt-get install postgresql)"
    )
  pytest.importorskip("psycopg", reason="psycopg is the test extra's PostgreSQL driver")
  # the server's files in a folder of its own that the postgres user can reach (pytest's
  # tmp_path lies under a root-only folder)
  home = pathlib.Path(tempfile.mkdtemp(prefix="dockgrasp_pg_"))
  data = home / "pg"
  data.mkdir()
  as_user = []
  if os.geteuid() == 0:  # initdb refuses root: run the server as the postgres user
    as_user = ["runuser", "-u", "postgres", "--"]
    home.chmod(0o755)
    shutil.chown(data, "postgres")
  with socket.socket() as s:
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
  run = lambda *c: subprocess.run([*as_user, *map(str, c)], check=True, capture_output=True)  # noqa: E731
  run(pg / "initdb", "-D", data, "-U", "tune", "--auth=trust")
  run(
    pg / "pg_ctl",
    "-D",
    data,
    "-o",
    f"-p {port} -k {data} -h 127.0.0.1",
    "-l",
    data / "log",
    "-w",
    "start",
  )
  try:
    run(pg / "createdb", "-h", "127.0.0.1", "-p", port, "-U", "tune", "tune")
    _two_workers(f"postgresql+psycopg://tune@127.0.0.1:{port}/tune", tmp_path, cache)
  finally:
    run(pg / "pg_ctl", "-D", data, "-m", "immediate", "stop")
    shutil.rmtree(home, ignore_errors=True)
