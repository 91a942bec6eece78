"""Files the program writes: checked before the work, written whole or not at all.

Every output path a command takes (--json, --csv, --md, --plot, --video, --out) is checked with
`check_output` before any work starts; every file is written with `atomic_write` (a temporary
file beside it, then a rename, so a reader or a crash never sees half a file); JSON never holds
bare NaN / Infinity (strict parsers reject them): non-finite numbers are written as null. Where a
write still fails (a full disk, a path that went away), `write_or_copy` puts a copy in the
system's temporary folder and says where in one line.

This module imports nothing heavy (no jax): the CLIs call it before jax is imported.
"""

from __future__ import annotations

import json
import math
import os
import pathlib
import tempfile


class OutputError(ValueError):
  """An output path that cannot be written (raised before the work, one line with the fix)."""


def nearest_existing(path: pathlib.Path) -> pathlib.Path:
  """path, or its nearest ancestor that exists (what a new file or folder at path goes under)."""
  p = pathlib.Path(path)
  while not p.exists() and p != p.parent:
    p = p.parent
  return p


def check_output(
  flag: str, path: pathlib.Path | None, suffixes: tuple[str, ...] = (), folder: bool = False
) -> None:
  """Raises OutputError (one line naming `flag` and the fix) if `path` cannot be written.

  Args:
    flag: the command-line flag that gave the path (named in the message).
    path: the output; None: not asked for (nothing checked).
    suffixes: the endings a file output may have (lower case, e.g. (".json",)); () for any.
    folder: the output is a folder (created if missing) rather than a file.
  """
  if path is None:
    return
  path = pathlib.Path(path)
  if not folder and path.is_dir():
    raise OutputError(
      f"{flag} {path} is a folder; {flag} takes a file name, e.g. {path}/out{suffixes[0] if suffixes else ''}"
    )
  if suffixes and not folder and path.suffix.lower() not in suffixes:
    raise OutputError(f"{flag} must end in {' or '.join(suffixes)}, got {path.name}")
  if folder and path.exists() and not path.is_dir():
    raise OutputError(f"{flag} {path} is a file; {flag} takes a folder: pass another path")
  anchor = nearest_existing(path if folder else path.parent)
  if not anchor.is_dir():
    raise OutputError(f"{flag} {path} lies under {anchor}, which is a file; pass another path")
  if not os.access(anchor, os.W_OK | os.X_OK):
    raise OutputError(f"{flag} {path}: no permission to write in {anchor}; pass another path")


def _finite(obj):
  """obj with every non-finite float replaced by None (JSON null), recursively."""
  if isinstance(obj, float):
    return obj if math.isfinite(obj) else None
  if isinstance(obj, dict):
    return {k: _finite(v) for k, v in obj.items()}
  if isinstance(obj, (list, tuple)):
    return [_finite(v) for v in obj]
  return obj


def json_text(obj, indent: int | None = 2) -> str:
  """Strict JSON of obj (non-finite numbers as null), with a final newline when indented."""
  text = json.dumps(_finite(obj), indent=indent, allow_nan=False)
  return text + "\n" if indent is not None else text


def atomic_write(path: pathlib.Path, data: bytes | str) -> pathlib.Path:
  """Writes `data` to `path` through a temporary file beside it and a rename: the file is whole
  or absent (the old one kept) whatever happens meanwhile; a failed write leaves no temporary
  file. Returns path."""
  path = pathlib.Path(path)
  if isinstance(data, str):
    data = data.encode()
  path.parent.mkdir(parents=True, exist_ok=True)
  fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
  try:
    with os.fdopen(fd, "wb") as f:
      f.write(data)
      f.flush()
      os.fsync(f.fileno())
    os.replace(tmp, path)
  except BaseException:
    pathlib.Path(tmp).unlink(missing_ok=True)
    raise
  return path


def write_json(path: pathlib.Path, obj) -> pathlib.Path:
  """Strict JSON (json_text), indented, written atomically."""
  return atomic_write(path, json_text(obj))


def write_or_copy(path: pathlib.Path, data: bytes | str, log=print) -> pathlib.Path | None:
  """atomic_write, and where it fails a copy in the system's temporary folder, said in one line
  through `log`. Returns where the data went (None: nowhere)."""
  path = pathlib.Path(path)
  try:
    return atomic_write(path, data)
  except OSError as e:
    why = e.strerror or type(e).__name__
    try:
      fd, copy = tempfile.mkstemp(prefix=f"dockgrasp_{path.stem}_", suffix=path.suffix)
      with os.fdopen(fd, "wb") as f:
        f.write(data.encode() if isinstance(data, str) else data)
    except OSError:
      log(f"error: could not write {path} ({why}), nor a copy in {tempfile.gettempdir()}")
      return None
    log(f"error: could not write {path} ({why}); a copy is at {copy}")
    return pathlib.Path(copy)
