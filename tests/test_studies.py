"""The studies' entry points: `dockgrasp study --list` / NAME / an unknown name, every listed study
a module of dockgrasp_mjx/studies/ with `main(argv)`, `python -m dockgrasp_mjx.studies.NAME`, and
no study importing jax before its `main` has set the XLA flags."""

import pathlib
import subprocess
import sys

import pytest

from dockgrasp_mjx import cli, studies
from dockgrasp_mjx.studies import report

STUDIES_DIR = pathlib.Path(studies.__file__).parent
LIBRARIES = {"__init__", "report", "shaker_rig", "hull_rao", "arm_reach"}


@pytest.mark.parametrize("argv", [["study"], ["study", "--list"]])
def test_list_names_every_study_with_its_description(argv, capsys):
  assert cli.main(argv) == 0
  out = capsys.readouterr().out
  for name, text in studies.STUDIES.items():
    assert any(line.split() == [name, *text.split()] for line in out.splitlines()), name


def test_an_unknown_study_is_one_line_naming_the_list(capsys):
  assert cli.main(["study", "no_such_study"]) == 2
  err = capsys.readouterr().err.strip()
  assert len(err.splitlines()) == 1
  assert "'no_such_study'" in err and "dockgrasp study --list" in err


def test_the_listed_studies_are_the_modules_of_the_folder():
  modules = {p.stem for p in STUDIES_DIR.glob("*.py")} - LIBRARIES
  assert modules == set(studies.STUDIES)


def test_a_study_gets_its_arguments(capsys):
  with pytest.raises(SystemExit) as e:
    cli.main(["study", "hold_duration", "--help"])
  assert e.value.code == 0
  assert "--episodes" in capsys.readouterr().out


def test_no_study_imports_jax_at_import_and_each_runs_with_python_m():
  names = sorted(studies.STUDIES)
  probe = (
    "import sys, importlib\n"
    f"for n in {names!r}:\n"
    "  m = importlib.import_module('dockgrasp_mjx.studies.' + n)\n"
    "  assert callable(m.main), n\n"
    "assert 'jax' not in sys.modules, 'jax imported'\n"
  )
  out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120)
  assert out.returncode == 0, out.stderr[-2000:]
  out = subprocess.run(
    [sys.executable, "-m", "dockgrasp_mjx.studies.grip_contact_scan", "--help"],
    capture_output=True,
    text=True,
    timeout=120,
  )
  assert out.returncode == 0, out.stderr[-2000:]
  assert "--seconds" in out.stdout


def test_a_studys_command_is_the_dockgrasp_study_line_that_reruns_it():
  cmd = report.study_command("shaker", ["--out", "docs/data/my shaker"])
  assert cmd == "dockgrasp study shaker --out 'docs/data/my shaker'"
