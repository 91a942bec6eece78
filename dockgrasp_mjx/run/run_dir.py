"""The run folder: what makes a folder a run of this program, and what may be replaced.

A run folder holds MARKER (written first, before anything else of the run), so the program
knows what it wrote: `--force` replaces only a folder with MARKER (or a run folder of an earlier
version: a config.json of this program), and only when every entry in it is one that a run
writes (RUN_ENTRIES); a folder with anything else in it is refused, naming what is there. A run
that stopped before its first checkpoint (an error, a signal, a killed process) can be started
over by the same command without --force; a run stopped by an error or a signal before that
point removes what it created (`remove_started`).

This module imports nothing heavy (no jax).
"""

from __future__ import annotations

import json
import pathlib
import re
import shutil
import time

from dockgrasp_mjx import files

MARKER = "dockgrasp_run.json"
CKPT_DIR = "checkpoints"
CKPT_RE = re.compile(r"^epoch_(\d{6})$")  # a checkpoint's folder in CKPT_DIR
# What a run (or a sweep) writes at the top of its folder; tmp files of atomic writes included.
RUN_ENTRIES = (
  MARKER,
  "config.json",
  "metrics.jsonl",
  CKPT_DIR,
  "policy.msgpack",
  "policy.json",
  "summary.json",
  "tb",
  "learning_curve.png",
  "members.csv",
  "summary.md",
  "summary.csv",
)


def _ours(name: str) -> bool:
  if name in RUN_ENTRIES or (name.startswith("member_") and name[7:].isdigit()):
    return True
  return name.startswith(".") and name.endswith(".tmp")  # files.atomic_write's temporary files


def is_run(run_dir: pathlib.Path) -> bool:
  """True for a folder this program wrote a run into: MARKER, or (an earlier version's run) a
  config.json holding a training config and the command that wrote it."""
  run_dir = pathlib.Path(run_dir)
  if (run_dir / MARKER).is_file():
    return True
  try:
    body = json.loads((run_dir / "config.json").read_text())
  except (OSError, ValueError, UnicodeDecodeError):
    return False
  return isinstance(body, dict) and isinstance(body.get("config"), dict) and "command" in body


def has_checkpoint(run_dir: pathlib.Path) -> bool:
  d = pathlib.Path(run_dir) / CKPT_DIR
  return d.is_dir() and any(p.is_dir() and CKPT_RE.match(p.name) for p in d.iterdir())


def foreign_entries(run_dir: pathlib.Path) -> list[str]:
  """Names in run_dir that no run writes (what --force must never delete)."""
  return sorted(p.name for p in pathlib.Path(run_dir).iterdir() if not _ours(p.name))


def _listing(names: list[str], most: int = 4) -> str:
  shown = ", ".join(names[:most])
  return shown + (f" and {len(names) - most} more" if len(names) > most else "")


def check_new(run_dir: pathlib.Path, force: bool) -> str | None:
  """Raises (one line with the fix) what a new run cannot be written into; nothing is written.

  Returns None for a new or empty folder, "replace" where --force replaces a run, or "restart"
  where a run of this program stopped before its first checkpoint (started over without --force).
  """
  run_dir = pathlib.Path(run_dir)
  if run_dir.exists() and not run_dir.is_dir():
    raise FileExistsError(f"{run_dir} is a file, not a run folder; pass another --out")
  if not run_dir.is_dir() or not any(run_dir.iterdir()):
    anchor = files.nearest_existing(run_dir)
    if not anchor.is_dir():
      raise FileExistsError(
        f"--out {run_dir} lies under {anchor}, which is a file; pass another --out"
      )
    return None
  if not is_run(run_dir):
    raise FileExistsError(
      f"{run_dir} is not empty and is not a run folder of dockgrasp (no {MARKER}); --force "
      "replaces only run folders: pass another --out"
    )
  foreign = foreign_entries(run_dir)
  if foreign:
    raise FileExistsError(
      f"run folder {run_dir} also holds {_listing(foreign)}, which dockgrasp did not write; move "
      "them away or pass another --out"
    )
  if not has_checkpoint(run_dir):
    return "restart"
  if not force:
    raise FileExistsError(
      f"run folder {run_dir} already exists; pass --force to replace it or "
      f"--resume {run_dir} to continue it"
    )
  return "replace"


def clear(run_dir: pathlib.Path) -> None:
  """Removes what a run wrote in run_dir (RUN_ENTRIES, member_NN, tmp files); nothing else."""
  run_dir = pathlib.Path(run_dir)
  if not run_dir.is_dir():
    return
  for p in run_dir.iterdir():
    if _ours(p.name):
      if p.is_dir() and not p.is_symlink():
        shutil.rmtree(p)
      else:
        p.unlink()


def start(run_dir: pathlib.Path, command: str, version: str) -> bool:
  """Makes run_dir (clearing a run that check_new allowed to be replaced) and writes MARKER;
  returns whether the folder itself was created here (remove_started removes it then)."""
  run_dir = pathlib.Path(run_dir)
  created = not run_dir.exists()
  clear(run_dir)
  run_dir.mkdir(parents=True, exist_ok=True)
  files.write_json(
    run_dir / MARKER,
    {"program": "dockgrasp_mjx", "version": version, "command": command, "started": time.time()},
  )
  return created


def remove_started(run_dir: pathlib.Path, created: bool) -> None:
  """Undoes `start` for a run that stopped before its first checkpoint: what the run wrote is
  removed, and the folder too where `start` created it (if nothing else is in it)."""
  run_dir = pathlib.Path(run_dir)
  if not run_dir.is_dir() or has_checkpoint(run_dir):
    return
  clear(run_dir)
  if created and not any(run_dir.iterdir()):
    run_dir.rmdir()
