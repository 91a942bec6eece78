"""The repository's text: README's shape, generated tables up to date, and no development
chronology in tracked text or file names."""

from __future__ import annotations

import os
import pathlib
import re
import subprocess
import sys

import pytest

REPO = pathlib.Path(__file__).resolve().parents[1]


def _git(*args) -> str:
  return subprocess.run(
    ["git", *args], cwd=REPO, capture_output=True, text=True, check=False
  ).stdout


@pytest.fixture(scope="module")
def in_git():
  if not (REPO / ".git").exists():
    pytest.skip("not a git checkout")


def test_readme_is_short_and_starts_with_the_two_command_quickstart():
  text = (REPO / "README.md").read_text()
  assert len(text.splitlines()) <= 150
  quick = text.split("## Quickstart", 1)[1].split("```bash\n", 1)[1].split("```", 1)[0]
  assert quick.splitlines() == [
    "pip install . && dockgrasp eval policy --episodes 64",
    'pip install -e ".[test]" && python -m pytest',
  ]
  ci = (REPO / ".ci" / "run").read_text()
  assert 'pip install -q -e ".[test]"' in ci and "python3 -m pytest" in ci


def test_no_development_sessions_in_tracked_text_or_file_names(in_git):
  word = "sess" + "ion"  # spelt apart so that this file does not match itself
  hits = _git("grep", "-n", "-I", "-i", "-w", "-E", word + "s?")
  assert hits == "", hits[:2000]
  names = [n for n in _git("ls-files").splitlines() if re.search(word, n, re.I)]
  assert names == []


@pytest.mark.parametrize("script", ["docs/generate_tables.py", "benchmarks/make_tables.py"])
def test_generated_tables_are_up_to_date(script):
  env = dict(os.environ, JAX_PLATFORMS="cpu")
  r = subprocess.run(
    [sys.executable, script, "--check"],
    cwd=REPO,
    env=env,
    capture_output=True,
    text=True,
    timeout=600,
  )
  assert r.returncode == 0, (r.stdout + r.stderr)[-3000:]
