"""Where a result came from: the commit of the checkout this package runs from."""

from __future__ import annotations

import pathlib
import subprocess

HERE = pathlib.Path(__file__).resolve().parent


def _git(*args: str) -> str | None:
  try:
    return subprocess.run(
      ["git", *args], cwd=HERE, capture_output=True, text=True, timeout=10, check=True
    ).stdout.strip()
  except (OSError, subprocess.SubprocessError):
    return None


def git_sha() -> str:
  """Short commit hash of the checkout this package lives in, with "-dirty" if tracked files
  differ; "unknown" on failure (e.g. an installed wheel)."""
  sha = _git("rev-parse", "--short", "HEAD")
  if not sha:
    return "unknown"
  dirty = _git("status", "--porcelain", "--untracked-files=no")
  return sha + ("-dirty" if dirty else "")
