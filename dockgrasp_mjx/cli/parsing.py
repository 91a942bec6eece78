"""tyro parsing shared by the CLIs: a parse error is one `error: ...` line naming the fix.

tyro prints a parse error as a box of 5-9 lines; `parse` folds it into one line (with the flags
tyro suggests) and exits with 2, as every other bad input of the CLIs does.
"""

from __future__ import annotations

import contextlib
import io
import re
import sys

import tyro


def parse(cls, argv: list[str], prog: str, error_prog: str | None = None, **kwargs):
  """tyro.cli(cls, args=argv, prog=prog, **kwargs); a parse error is printed as one `error: ...`
  line (error_prog: the command its `--help` hint names, default prog) and raises SystemExit(2);
  --help exits with 0 as tyro does."""
  captured = io.StringIO()
  try:
    with contextlib.redirect_stderr(captured):
      out = tyro.cli(cls, args=argv, prog=prog, **kwargs)
  except SystemExit as e:
    if e.code not in (0, None):
      print(tyro_error_line(captured.getvalue(), error_prog or prog), file=sys.stderr)
      raise SystemExit(2) from None
    sys.stderr.write(captured.getvalue())
    raise
  sys.stderr.write(captured.getvalue())  # warnings, if any, as they were
  return out


def tyro_error_line(text: str, prog: str) -> str:
  """tyro's boxed parse error (drawn with UTF-8 or ASCII lines, colours or not) folded into one
  `error: ...` line that names the fix."""
  text = re.sub(r"\x1b\[[0-9;]*m", "", text)
  sections, current = [], []
  for raw in text.splitlines():
    line = raw.strip()
    if line.startswith(("╭", "╰")):  # a UTF-8 box's top (its title) and bottom
      continue
    line = line.strip("│").strip()
    if len(line) >= 3 and set(line) <= {"─", "-"}:
      sections.append(current)
      current = []
    elif line:
      current.append(line)
  sections.append(current)
  if "│" not in text and sections:
    sections = sections[1:]  # an ASCII box's first section is its title
  sections = [s for s in sections if s and not s[0].startswith("For full helptext")]
  if not sections:
    return f"error: {' '.join(text.split()) or 'bad arguments'}; see `{prog} --help`"
  parts = [" ".join(sections[0]).rstrip(".")]
  for sec in sections[1:]:
    if sec[0].startswith("Perhaps you meant"):
      flags = dict.fromkeys(x.split()[0] for x in sec[1:] if x.startswith("-"))
      parts.append("perhaps you meant " + ", ".join(flags))
    elif sec[0].startswith("Available subcommands"):
      parts.append(" ".join(sec))
  return f"error: {'; '.join(parts)}; see `{prog} --help`"


def flag_of(field: str) -> str:
  """A config field's flag as --help spells it (max_env_steps -> --max-env-steps,
  env.sim.hull.current_speed -> --env.sim.hull.current-speed)."""
  return "--" + field.replace("_", "-")


def leaf_paths(cls, prefix: str = "") -> list[str]:
  """Dotted paths of a config dataclass's non-dataclass fields (nested dataclasses followed)."""
  import dataclasses
  import typing

  out = []
  hints = typing.get_type_hints(cls)
  for f in dataclasses.fields(cls):
    t = hints.get(f.name, f.type)
    if dataclasses.is_dataclass(t):
      out += leaf_paths(t, f"{prefix}{f.name}.")
    else:
      out.append(prefix + f.name)
  return out


def with_flags(message: str, cls, prefix: str = "") -> str:
  """A config validation message with each field name it holds (`num_envs`, `hull.current_speed`:
  any unique dotted tail of a field's path in cls) spelled as its flag in --help
  (`--num-envs`, `--env.sim.hull.current-speed`); prefix: the flags' prefix for cls's fields."""
  paths = leaf_paths(cls)
  tails: dict[str, set[str]] = {}
  for p in paths:
    parts = p.split(".")
    for i in range(len(parts)):
      tails.setdefault(".".join(parts[i:]), set()).add(p)

  def flag(m: re.Match) -> str:
    word = m.group(0)
    found = tails.get(word)
    named = "_" in word or "." in word or m.start() == 0
    if not found or len(found) != 1 or not named:
      return word
    return flag_of(prefix + next(iter(found)))

  return re.sub(r"(?<![\w.\-])[a-z][a-z0-9_]*(?:\.[a-z][a-z0-9_]*)*(?![\w\-])", flag, message)
