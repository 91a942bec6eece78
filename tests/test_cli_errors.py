"""The installed command under bad input: every error is one `error: ...` line (exit 2) naming the
fix with the flags of --help, nothing is written before the input is valid, and nothing that the
program did not write is ever deleted; a stop signal during set-up leaves nothing behind."""

from __future__ import annotations

import json
import os
import pathlib
import signal
import subprocess
import sys

import pytest

from dockgrasp_mjx import resources
from dockgrasp_mjx.run import run_dir as run_dir_lib

ROOT = pathlib.Path(__file__).resolve().parents[1]


def _dockgrasp(*args, env=None, cwd=None, timeout=300) -> subprocess.CompletedProcess:
  return subprocess.run(
    [sys.executable, "-m", "dockgrasp_mjx", *map(str, args)],
    env=dict(os.environ, **(env or {})),
    cwd=cwd,
    capture_output=True,
    text=True,
    timeout=timeout,
  )


def _one_error(r: subprocess.CompletedProcess) -> str:
  """The one line an error prints (exit 2, nothing else on stderr)."""
  lines = [x for x in r.stderr.splitlines() if x.strip()]
  assert r.returncode == 2, r.stderr[-2000:]
  assert len(lines) == 1 and lines[0].startswith("error: "), r.stderr[-2000:]
  return lines[0]


def _tree(folder: pathlib.Path) -> dict[str, bytes]:
  return {
    str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()
  }


def test_version():
  r = _dockgrasp("--version")
  assert r.returncode == 0 and r.stdout.strip() == f"dockgrasp {resources.version()}"


@pytest.mark.parametrize(
  "command, args, fix",
  [
    ("train", ["--num-env", "3"], "perhaps you meant --num-envs; see `dockgrasp train --help`"),
    ("sweep", ["--sweep.seed", "3"], "see `dockgrasp sweep --help`"),
  ],
)
def test_parse_errors_of_train_and_sweep_are_one_line(command, args, fix, tmp_path):
  line = _one_error(_dockgrasp(command, *args, "--out", tmp_path / "run"))
  assert line.startswith("error: Unrecognized options: ") and line.endswith(fix), line
  assert not (tmp_path / "run").exists()


@pytest.mark.parametrize(
  "args, line",
  [
    (
      ["train", "--preset", "smoke_waves"],
      "error: --preset smoke_waves was removed in 0.10; use --preset smoke --conditions waves_spectral",
    ),
    (
      ["sweep", "--preset", "cpu", "--task", "waves_mbzirc"],
      "error: --task was removed in 0.11; use --conditions waves_mbzirc",
    ),
    (
      ["eval", "motion", "--current-period-s", "60"],
      "error: --current-period-s was removed in 0.10; use --hull.current-direction-period-s",
    ),
  ],
)
def test_a_removed_name_is_one_line_naming_its_current_spelling(args, line, tmp_path):
  """cli/removed.py's table, through the installed entry point: nothing written."""
  assert _one_error(_dockgrasp(*args, "--out", tmp_path / "run")) == line
  assert not (tmp_path / "run").exists()


def test_a_current_beyond_any_tide_is_refused_with_the_flag_of_help(tmp_path):
  line = _one_error(
    _dockgrasp(
      "train", "--preset", "smoke", "--env.sim.hull.current-speed", "50", "--out", tmp_path / "r"
    )
  )
  assert line.startswith("error: --env.sim.hull.current-speed must be <= 3.0 m/s, got 50.0")
  assert "6 kn" in line and not (tmp_path / "r").exists()


@pytest.mark.parametrize(
  "argv",
  [
    ["train", "--preset", "smoke", "--out", "OUT"],
    ["eval", "scripted", "--episodes", "1", "--json", "OUT/r.json"],
  ],
  ids=["train", "eval"],
)
def test_a_gpu_asked_for_where_there_is_none_is_one_line(argv, tmp_path):
  out = tmp_path / "out"
  argv = [a.replace("OUT", str(out)) for a in argv]
  line = _one_error(_dockgrasp(*argv, env={"JAX_PLATFORMS": "cuda"}))
  assert "JAX_PLATFORMS=cuda" in line and "no GPU" in line and "unset JAX_PLATFORMS" in line
  assert not out.exists()


def _user_folder(folder: pathlib.Path) -> dict[str, bytes]:
  (folder / "sub").mkdir(parents=True)
  (folder / "notes.txt").write_text("my notes\n")
  (folder / "sub" / "data.csv").write_text("a,b\n1,2\n")
  return _tree(folder)


def test_force_refuses_a_folder_that_is_not_a_run_and_deletes_nothing(tmp_path):
  user = tmp_path / "mine"
  before = _user_folder(user)
  for out, cwd in ((user, None), (".", user)):
    line = _one_error(_dockgrasp("train", "--preset", "smoke", "--out", out, "--force", cwd=cwd))
    assert "is not a run folder of dockgrasp" in line and "pass another --out" in line, line
    assert _tree(user) == before


def _fake_run(folder: pathlib.Path) -> dict[str, bytes]:
  """A run folder as a finished run leaves it (its checkpoint's contents do not matter here)."""
  (folder / run_dir_lib.CKPT_DIR / "epoch_000001").mkdir(parents=True)
  (folder / run_dir_lib.CKPT_DIR / "epoch_000001" / "data").write_bytes(b"\x00" * 16)
  (folder / run_dir_lib.MARKER).write_text(json.dumps({"program": "dockgrasp_mjx"}))
  (folder / "config.json").write_text(json.dumps({"config": {}, "command": "dockgrasp train"}))
  (folder / "metrics.jsonl").write_text('{"epoch": 1}\n')
  return _tree(folder)


def test_force_with_a_mismatched_init_from_leaves_the_old_run_as_it_was(tmp_path):
  """--force replaces a run only after every check: here --init-from's network sizes fail."""
  run = tmp_path / "run"
  before = _fake_run(run)
  r = _dockgrasp(
    "train", "--preset", "smoke", "--out", run, "--force",
    "--init-from", ROOT / "policies" / "static_sac_cpu",
  )  # fmt: skip
  line = _one_error(r)
  assert "do not fit this config" in line and "--sac.actor-hidden" in line, line
  assert _tree(run) == before


def test_resume_of_a_run_that_never_wrote_its_config_says_how_to_start_it_over(tmp_path):
  run = tmp_path / "run"
  run.mkdir()
  (run / run_dir_lib.MARKER).write_text(json.dumps({"program": "dockgrasp_mjx"}))
  line = _one_error(_dockgrasp("train", "--resume", run))
  assert "stopped before its config was written" in line
  assert f"dockgrasp train --out {run}" in line


def test_sigterm_during_compile_exits_in_one_line_leaving_nothing(tmp_path):
  run = tmp_path / "run"
  p = subprocess.Popen(
    [sys.executable, "-m", "dockgrasp_mjx", "train", "--preset", "smoke", "--out", str(run)],
    stdout=subprocess.PIPE,
    stderr=subprocess.PIPE,
    text=True,
  )
  for line in p.stdout:  # the run folder is written just before the compile starts
    if line.startswith("compiling the training epoch"):
      break
  assert run.is_dir()
  p.send_signal(signal.SIGTERM)
  out, err = p.communicate(timeout=120)
  lines = [x for x in err.splitlines() if x.strip()]
  assert p.returncode == 130, err[-2000:]
  assert lines == ["SIGTERM during set-up: stopped; nothing of the run was kept"], err[-2000:]
  assert not run.exists()


def test_eval_outputs_are_checked_before_the_work(tmp_path):
  (tmp_path / "a_file").write_text("x")
  for flag, path, said in (
    ("--json", tmp_path, "is a folder"),
    ("--json", tmp_path / "a_file" / "r.json", "a_file"),
    ("--md", tmp_path / "r.txt", ".md"),
  ):
    line = _one_error(_dockgrasp("eval", "scripted", "--episodes", "1", flag, path))
    assert flag in line and said in line, line
  assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]


def test_seconds_too_short_say_why_before_the_work():
  line = _one_error(_dockgrasp("eval", "scripted", "--episodes", "1", "--seconds", "0.01"))
  assert "--seconds 0.01 is shorter than one control period" in line, line
  line = _one_error(_dockgrasp("eval", "motion", "--sea-states", "0", "--seconds", "0.01"))
  assert "--seconds 0.01 must exceed the ramp-in skip (10.0 s)" in line, line


@pytest.mark.parametrize(
  "text, said",
  [
    ("", "is empty"),
    ("{rows: 1", "not valid JSON"),
    ('{"rows": "x"}', "'rows' must be a list of rows (objects), got str"),
    ('{"rows": [{"sea_state": 0}]}', "rows[0] has no 'agent', 'wave_model'"),
  ],
  ids=["empty", "malformed", "rows not a list", "row without agent"],
)
def test_eval_table_names_the_file_the_row_and_the_key(tmp_path, text, said):
  path = tmp_path / "results.json"
  path.write_text(text)
  line = _one_error(_dockgrasp("eval", "table", path))
  assert str(path) in line and said in line, line
