"""What `dockgrasp eval` writes and says: the output files (each checked before the work, written
whole, a copy in the temporary folder where its path cannot be written), one-line errors, and the
lines and NAME.partial.json of an interrupted evaluation.
"""

from __future__ import annotations

import pathlib
import sys

from dockgrasp_mjx import files
from dockgrasp_mjx.signals import INTERRUPTED


def error(e: BaseException | str) -> int:
  """Prints one `error: ...` line; returns the exit code 2."""
  msg = str(e.args[0]) if isinstance(e, KeyError) and e.args else str(e)
  print(f"error: {' '.join(msg.split())}", file=sys.stderr)
  return 2


def stderr(msg: str) -> None:
  print(msg, file=sys.stderr)


class Writes:
  """The output files of one command: each written whole (files.write_or_copy: where its path
  cannot be written, a copy goes to the temporary folder, said in one `error: ...` line on stderr)
  and said in a `wrote PATH` line.

  Attributes:
    written: the paths written where asked, in order.
    failed: whether one was not (the command then exits with 1).
  """

  def __init__(self):
    self.written: list[pathlib.Path] = []
    self.failed = False

  def __call__(self, path: pathlib.Path, data: bytes | str) -> pathlib.Path | None:
    out = files.write_or_copy(path, data, log=stderr)
    self.went(path, out)
    return out

  def json(self, path: pathlib.Path, obj) -> pathlib.Path | None:
    """obj as strict JSON (files.json_text: non-finite numbers as null)."""
    return self(path, files.json_text(obj))

  def went(self, path: pathlib.Path, out: pathlib.Path | None) -> None:
    """Records an output written elsewhere (a plot, a video) that went to `out`."""
    if out is not None and pathlib.Path(out) == pathlib.Path(path):
      self.written.append(pathlib.Path(path))
      print(f"wrote {path}")
    else:
      self.failed = True

  @property
  def code(self) -> int:
    return 1 if self.failed else 0


RUNNING: list[Writes] = []  # the Writes of the command running (what an interrupt reports)


def writes() -> Writes:
  """A new Writes for this command (the one an interrupt of `dockgrasp eval` reports)."""
  w = Writes()
  RUNNING[:] = [w]
  return w


# The outputs of the subcommands: field -> (what a file's name must end in, a folder).
OUTPUTS = {
  "json": ((".json",), False),
  "csv": ((".csv",), False),
  "md": ((".md",), False),
  "plot": ((), True),
  "video": ((".mp4", ".gif"), False),
}
FIGURE = (".png", ".pdf", ".svg")  # `eval table --plot` is one figure file


def check_outputs(args, plot_is_figure: bool = False) -> None:
  """Every output path of a subcommand's arguments checked before the work (files.check_output:
  OutputError, one line naming the flag, if one cannot be written); plot_is_figure: --plot is
  one figure file (FIGURE), not a folder."""
  for name, (suffixes, folder) in OUTPUTS.items():
    path = getattr(args, name, None)
    if name == "plot" and plot_is_figure:
      suffixes, folder = FIGURE, False
    files.check_output(f"--{name}", path, suffixes, folder)


def given_outputs(args) -> list[str]:
  """The output flags given (e.g. ["--json", "--md"])."""
  return [f"--{name}" for name in OUTPUTS if getattr(args, name, None) is not None]


def interrupted(
  rows: list[dict],
  total: int,
  names: list[str],
  lift_m: float,
  partial: pathlib.Path | None = None,
  outputs: list[str] = (),
) -> int:
  """After Ctrl-C / SIGTERM: the conditions done (rows) printed, and one line saying how many
  of `total` and where they were written (`partial`: NAME.partial.json; `outputs`: the output
  flags given, not written). Returns 130."""
  from dockgrasp_mjx.evaluation import tables

  if rows:
    print(tables.console_table(in_agent_order(rows, names), lift_m=lift_m))
  msg = f"interrupted: {len(rows)} of {total} conditions (agent x condition) done"
  msg += ", shown above" if rows else ""
  stderr(msg + where(partial, outputs))
  return INTERRUPTED


def in_agent_order(rows: list[dict], names: list[str]) -> list[dict]:
  order = {n: i for i, n in enumerate(names)}
  return sorted(rows, key=lambda r: order.get(r.get("agent"), 0))


def where(partial: pathlib.Path | None, outputs) -> str:
  """The end of an interrupt's line: where the rows done went and what was not written."""
  outputs = list(outputs)
  if partial is None:
    return "; nothing written"
  msg = f'; wrote them to {partial} ("complete": false)'
  if outputs:
    msg += f"; {', '.join(outputs[:-1]) + ' and ' if len(outputs) > 1 else ''}{outputs[-1]} "
    msg += "not written"
  return msg


def partial_path(path: pathlib.Path) -> pathlib.Path:
  """Where an interrupted `eval ... --json PATH` writes its conditions done: NAME.partial.json."""
  return path.with_name(path.stem + ".partial" + path.suffix)


def write_partial(w: Writes, path: pathlib.Path | None, rows, obj: dict) -> pathlib.Path | None:
  """The rows done and obj's items (with "complete": false) to NAME.partial.json beside --json
  `path` where both are given; returns where they went (None: nowhere)."""
  if path is None or not rows:
    return None
  out = partial_path(path)
  return w.json(out, {"rows": rows, "complete": False, **obj})
