"""`dockgrasp eval table`: the ablation table of `eval policy --json` files (agents grouped by
name pattern; evaluation/tables.py), with the checks that name the file, row and key of a bad
one."""

from __future__ import annotations

import dataclasses
import pathlib

import tyro

from dockgrasp_mjx.cli.eval import outputs


@dataclasses.dataclass(frozen=True)
class Table:
  """Ablation table from `dockgrasp eval policy --json` files: agents grouped by name pattern, per condition each group's success per agent, mean +- std over agents, pooled 95% interval."""

  results: tyro.conf.Positional[tuple[pathlib.Path, ...]]
  """JSON files written by `dockgrasp eval policy --json`"""
  group: tyro.conf.UseAppendAction[tuple[str, ...]] = ()
  """NAME=PATTERN, repeatable: agents (table columns of `eval policy`) whose name matches the fnmatch PATTERN, e.g. static='seed_*' waves='member_*' (default: one group per agent)"""
  md: pathlib.Path | None = None
  """also write the table here"""
  plot: pathlib.Path | None = None
  """also plot it here (.png): each group's pooled success and interval per condition"""


# The fields each row of an `eval policy --json` file needs for `eval table`.
ROW_KEYS = ("agent", "wave_model", "sea_state", "successes", "episodes")
RESULTS_HINT = "give a JSON file written by `dockgrasp eval policy --json`"


def result_rows(path: pathlib.Path) -> list[dict]:
  """The rows of one `eval policy --json` file for `eval table`, each agent named by its
  checkpoint's path where the file records it (so that two files' agents from folders named alike,
  two sets' seed_00, stay apart in one condition). ValueError / FileNotFoundError naming the file
  (and the row and key) where it is not such a file."""
  import json

  if path.is_dir():
    raise ValueError(f"{path} is a folder; {RESULTS_HINT}")
  if not path.is_file():
    raise FileNotFoundError(f"{path}: no such file (write one with `dockgrasp eval policy --json`)")
  try:
    text = path.read_text()
  except (OSError, UnicodeDecodeError) as e:
    why = e.strerror if isinstance(e, OSError) else "not UTF-8 text"
    raise ValueError(f"{path}: cannot be read ({why}); {RESULTS_HINT}") from None
  if not text.strip():
    raise ValueError(f"{path} is empty; {RESULTS_HINT}")
  try:
    data = json.loads(text)
  except json.JSONDecodeError as e:
    raise ValueError(
      f"{path}: not valid JSON ({e.msg} at line {e.lineno} column {e.colno}); {RESULTS_HINT}"
    ) from None
  if not isinstance(data, dict) or "rows" not in data:
    raise ValueError(f"{path}: not a `dockgrasp eval policy --json` file (no 'rows')")
  rows, policies = data["rows"], data.get("policies") or {}
  if not isinstance(rows, list):
    raise ValueError(
      f"{path}: 'rows' must be a list of rows (objects), got {type(rows).__name__}; {RESULTS_HINT}"
    )
  if not rows:
    raise ValueError(f"{path}: 'rows' is empty (no condition evaluated); {RESULTS_HINT}")
  if not isinstance(policies, dict) or not all(isinstance(p, dict) for p in policies.values()):
    raise ValueError(f"{path}: 'policies' must map agent names to objects; {RESULTS_HINT}")
  for i, r in enumerate(rows):
    where = f"{path}: rows[{i}]"
    if not isinstance(r, dict):
      raise ValueError(f"{where} is {type(r).__name__}, not a row (an object); {RESULTS_HINT}")
    missing = [k for k in ROW_KEYS if k not in r]
    if missing:
      raise ValueError(
        f"{where} has no {', '.join(repr(k) for k in missing)} (a row needs "
        f"{', '.join(ROW_KEYS)}); {RESULTS_HINT}"
      )
    n, k = r["episodes"], r["successes"]
    counts = all(isinstance(x, int) and not isinstance(x, bool) for x in (n, k))
    if not (counts and 0 <= k <= n and n >= 1):
      raise ValueError(
        f"{where}: 'successes' {k!r} of 'episodes' {n!r} must be whole numbers with "
        f"0 <= successes <= episodes and episodes >= 1"
      )
  paths = {a: str(p.get("path", a)) for a, p in policies.items()}
  return [{**r, "agent": paths.get(r["agent"], r["agent"])} for r in rows]


def run(args: Table) -> int:
  from dockgrasp_mjx.evaluation import tables

  w = outputs.writes()
  rows = []
  try:
    outputs.check_outputs(args, plot_is_figure=True)
    if not args.results:
      raise ValueError("give at least one JSON file written by `dockgrasp eval policy --json`")
    for path in args.results:
      rows += result_rows(path)
    groups = (
      tables.parse_groups(list(args.group))
      if args.group
      else {a: a for a in dict.fromkeys(r["agent"] for r in rows)}
    )
    body = tables.table_rows(rows, groups)
    table = tables.markdown_table(body, list(groups))
  except (ValueError, FileNotFoundError, KeyError) as e:
    return outputs.error(e)
  print(table)
  if args.md is not None:
    w(args.md, table)
  if args.plot is not None:
    from dockgrasp_mjx.evaluation import plots

    plots.plot_ablation(body, args.plot, names=list(groups), write=w)
  return w.code
