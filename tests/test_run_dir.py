"""Nothing lost: what --force may replace, failed starts, damaged checkpoints moved aside and
written anew, metrics trimmed on resume, strict JSON, atomic writes and checked output paths.

No environment is built here (the checkpoint tests use test_checkpoints' small state): seconds.
"""

import json
import math
import os
import pathlib

import numpy as np
import pytest

from dockgrasp_mjx import files
from dockgrasp_mjx.run import checkpoints, reporting, run_dir
from tests.test_checkpoints import assert_trees_equal, make_state


def _user_folder(tmp_path) -> pathlib.Path:
  d = tmp_path / "mine"
  (d / "sub").mkdir(parents=True)
  (d / "notes.txt").write_text("my notes")
  (d / "sub" / "data.csv").write_text("1,2\n")
  return d


def _snapshot(d: pathlib.Path) -> dict:
  return {str(p.relative_to(d)): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


def test_force_never_replaces_a_folder_that_is_not_a_run(tmp_path):
  d = _user_folder(tmp_path)
  before = _snapshot(d)
  for force in (False, True):
    with pytest.raises(FileExistsError) as e:
      run_dir.check_new(d, force=force)
    msg = str(e.value)
    assert "\n" not in msg and str(d) in msg and "not a run folder" in msg and "--out" in msg
  assert _snapshot(d) == before


def test_force_refuses_a_run_folder_holding_foreign_files(tmp_path):
  d = tmp_path / "run"
  run_dir.start(d, "dockgrasp train", "0")
  (d / "checkpoints" / "epoch_000001").mkdir(parents=True)
  (d / "notes.txt").write_text("mine")
  with pytest.raises(FileExistsError, match=r"also holds notes\.txt, which dockgrasp did not"):
    run_dir.check_new(d, force=True)
  assert (d / "notes.txt").read_text() == "mine"


def test_force_replaces_only_what_a_run_wrote(tmp_path):
  d = tmp_path / "run"
  assert run_dir.check_new(d, force=False) is None  # new
  assert run_dir.start(d, "dockgrasp train", "0") is True  # created here
  (d / "config.json").write_text("{}")
  (d / "checkpoints" / "epoch_000003").mkdir(parents=True)
  (d / "member_00").mkdir()
  with pytest.raises(FileExistsError, match=r"already exists; pass --force .* or --resume"):
    run_dir.check_new(d, force=False)
  assert run_dir.check_new(d, force=True) == "replace"
  assert run_dir.start(d, "dockgrasp train --force", "0") is False
  assert sorted(p.name for p in d.iterdir()) == [run_dir.MARKER]


def test_a_run_without_checkpoint_restarts_and_a_failed_start_leaves_nothing(tmp_path):
  d = tmp_path / "a" / "run"
  created = run_dir.start(d, "dockgrasp train", "0")
  (d / "config.json").write_text("{}")
  assert run_dir.check_new(d, force=False) == "restart"  # no --force needed
  run_dir.remove_started(d, created)
  assert not d.exists() and (tmp_path / "a").is_dir()
  # A folder the user made (empty) stays; only what the run wrote goes.
  mine = tmp_path / "mine"
  mine.mkdir()
  run_dir.remove_started(mine, run_dir.start(mine, "dockgrasp train", "0"))
  assert mine.is_dir() and list(mine.iterdir()) == []


def test_a_run_of_an_earlier_version_is_recognised_by_its_config(tmp_path):
  d = tmp_path / "old"
  d.mkdir()
  (d / "config.json").write_text(json.dumps({"config": {}, "command": "python train.py"}))
  assert run_dir.is_run(d)
  (d / "config.json").write_text(json.dumps({"something": "else"}))
  assert not run_dir.is_run(d)


def test_out_under_a_file_is_refused(tmp_path):
  f = tmp_path / "file"
  f.write_text("x")
  with pytest.raises(FileExistsError, match="is a file"):
    run_dir.check_new(f / "run", force=True)


# -------------------------------------------------------------------------------------------------
# Checkpoints


def test_an_incomplete_checkpoint_is_moved_aside_and_written_anew(tmp_path):
  ref = make_state(1, 2)
  path = checkpoints.save(tmp_path, ref, with_replay=True)
  (path.with_name(path.name + ".json")).unlink()  # killed between orbax's rename and the sidecar
  (path.parent / "epoch_000003.orbax-checkpoint-tmp-123").mkdir()  # a save that never finished
  again = checkpoints.save(tmp_path, ref, with_replay=True)
  assert again == path and path.with_name(path.name + ".json").exists()
  names = sorted(p.name for p in path.parent.iterdir())
  assert names == ["damaged_epoch_000002", "epoch_000002", "epoch_000002.json"]
  ts, _ = checkpoints.restore(path, make_state(9, 0))
  assert_trees_equal(ts, ref)


def test_a_failed_checkpoint_write_keeps_the_previous_one(tmp_path, monkeypatch):
  first = checkpoints.save(tmp_path, make_state(1, 1), with_replay=True)

  class Full:
    def __init__(self, *a, **k):
      pass

    def __enter__(self):
      return self

    def __exit__(self, *a):
      return False

    def save(self, path, item):
      pathlib.Path(str(path) + ".orbax-checkpoint-tmp-7").mkdir()
      raise OSError(28, "No space left on device")

  monkeypatch.setattr(checkpoints.ocp, "StandardCheckpointer", Full)
  with pytest.raises(checkpoints.CheckpointWriteError) as e:
    checkpoints.save(tmp_path, make_state(1, 2), with_replay=True)
  msg = str(e.value)
  assert "\n" not in msg and "epoch_000002" in msg and "No space left" in msg
  assert msg.endswith(f"the previous one, {first}, is intact")
  monkeypatch.undo()
  assert [p.name for p in first.parent.iterdir() if "tmp" in p.name] == []
  ts, _ = checkpoints.restore(first, make_state(9, 0))
  assert_trees_equal(ts, make_state(1, 1))


# -------------------------------------------------------------------------------------------------
# Metrics, JSON and files


def test_metrics_are_trimmed_to_the_epoch_resumed_from(tmp_path):
  log = reporting.RunLogger(tmp_path, tensorboard=False)
  for e in (1, 2, 3):
    log.log({"epoch": e, "env_steps": 10 * e, "eval_success": math.nan if e == 2 else 0.5})
  with (tmp_path / "metrics.jsonl").open("a") as f:
    f.write('{"epoch": 4, "env_st')  # a line cut short by a killed process
  text = (tmp_path / "metrics.jsonl").read_text()
  assert "NaN" not in text and '"eval_success": null' in text  # strict JSON
  reporting.RunLogger(tmp_path, tensorboard=False, resumed_at=(2, 20))
  rows = reporting.read_metrics(tmp_path)
  assert [r["epoch"] for r in rows] == [1, 2] and math.isnan(rows[1]["eval_success"])
  for line in (tmp_path / "metrics.jsonl").read_text().splitlines():
    json.loads(line, parse_constant=lambda c: pytest.fail(f"bare {c}"))


def test_json_is_strict_and_atomic(tmp_path):
  out = files.write_json(tmp_path / "r.json", {"a": math.nan, "b": [1.0, math.inf], "c": 2})
  assert json.loads(out.read_text()) == {"a": None, "b": [1.0, None], "c": 2}
  assert sorted(p.name for p in tmp_path.iterdir()) == ["r.json"]  # no temporary file left
  # A write that fails midway keeps the old file whole and leaves no temporary file.
  with pytest.raises(TypeError):
    files.atomic_write(tmp_path / "r.json", object())  # type: ignore[arg-type]
  assert json.loads(out.read_text())["c"] == 2
  assert sorted(p.name for p in tmp_path.iterdir()) == ["r.json"]


def test_write_or_copy_says_where_the_copy_went(tmp_path):
  under_file = tmp_path / "f"
  under_file.write_text("x")
  lines = []
  got = files.write_or_copy(under_file / "out.json", "{}", log=lines.append)
  assert got is not None and got.read_text() == "{}" and got.parent != tmp_path
  assert len(lines) == 1 and lines[0].startswith(f"error: could not write {under_file}/out.json")
  assert lines[0].endswith(f"a copy is at {got}")
  got.unlink()


@pytest.mark.parametrize(
  "flag, rel, suffixes, folder, expect",
  [
    ("--json", "d", (".json",), False, "is a folder"),
    ("--json", "f/out.json", (".json",), False, "which is a file"),
    ("--json", "out.txt", (".json",), False, "must end in .json"),
    ("--plot", "f", (), True, "is a file"),
    ("--plot", "f/plots", (), True, "which is a file"),
  ],
)
def test_check_output_refuses_what_cannot_be_written(tmp_path, flag, rel, suffixes, folder, expect):
  (tmp_path / "d").mkdir()
  (tmp_path / "f").write_text("x")
  with pytest.raises(files.OutputError) as e:
    files.check_output(flag, tmp_path / rel, suffixes, folder=folder)
  assert expect in str(e.value) and flag in str(e.value) and "\n" not in str(e.value)
  files.check_output(flag, tmp_path / "new" / "out.json", (".json",))  # fine: made on write
  files.check_output(flag, tmp_path / "d", (), folder=True)


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write anywhere")
def test_check_output_refuses_a_folder_without_write_permission(tmp_path):
  ro = tmp_path / "ro"
  ro.mkdir()
  ro.chmod(0o500)
  try:
    with pytest.raises(files.OutputError, match="no permission"):
      files.check_output("--json", ro / "out.json", (".json",))
  finally:
    ro.chmod(0o700)


def test_trimmed_rows_keep_their_values(tmp_path):
  log = reporting.RunLogger(tmp_path, tensorboard=False)
  rows = [{"epoch": e, "env_steps": e, "x": float(e) / 3} for e in range(1, 5)]
  for r in rows:
    log.log(dict(r, time=0.0))
  assert reporting.trim_metrics(tmp_path / "metrics.jsonl", 2) == 2
  got = reporting.read_metrics(tmp_path)
  np.testing.assert_array_equal([r["x"] for r in got], [r["x"] for r in rows[:2]])
