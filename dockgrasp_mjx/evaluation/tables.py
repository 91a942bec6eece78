"""The evaluation's tables: every formatter of evaluation rows (rollouts.summarize's fields with the
condition's, as `evaluate` returns them) is here.

- `console_table(rows)`: aligned plain text for a terminal (what `dockgrasp eval policy` prints).
- `comparison_table(rows)`: the same as markdown (`--md`); `csv_text(rows)` / `write_csv(path, rows)`
  as CSV (`--csv`).
- `ablation_table(rows, groups)`: agents in groups (static seeds, wave-trained seeds, ...), and per
  condition each group's success per agent, mean +- std over its agents and the pooled rate with
  its 95% Wilson interval (`dockgrasp eval table`).
- `motion_table(rows)`: the sea-motion report (motion.py's rows).
- `robustness_tables(rows, defaults)`: one table per scene parameter (robustness.py), rows the
  parameter's values, columns agent x sea state (`dockgrasp eval robustness`).

Tables round for display (a missing time to grasp prints "-", never nan; no -0.000); JSON keeps
the rows' full precision.

  dockgrasp eval table a.json b.json --group static='seed_*' --group waves='member_*' --md t.md
"""

from __future__ import annotations

import dataclasses
import fnmatch
import math

from dockgrasp_mjx import config
from dockgrasp_mjx.evaluation import rollouts

# What the two success rates of a row mean (rollouts.summarize), for a table's legend: "at the
# end" as the rows' environment defines it (EnvSpec.legend).
LEGEND = "at the end: {end}; within: at some step{paper}"


def _env_spec(row: dict):
  """The registered environment of an evaluation row (rows name a non-default one)."""
  from dockgrasp_mjx.envs import registry

  return registry.get(row.get("env", registry.DEFAULT))


def num(x, digits: int = 3) -> str:
  """x rounded for display: "-" for None or nan, never "-0.000"."""
  if x is None or (isinstance(x, float) and math.isnan(x)):
    return "-"
  return f"{round(float(x), digits) + 0.0:.{digits}f}"  # + 0.0 turns -0.0 into 0.0


def interval(lo, hi, digits: int = 3) -> str:
  return f"[{num(lo, digits)}, {num(hi, digits)}]"


def _success(r: dict) -> str:
  return f"{num(r['success_rate'])} {interval(*r['success_ci95'])}"


def _grasp_time(r: dict) -> str:
  """Median [IQR] of the time to grasp, s; "-" where no episode grasped."""
  med = r["time_to_grasp_median_s"]
  if med is None or math.isnan(med):
    return "-"
  return f"{num(med, 1)} {interval(*r['time_to_grasp_iqr_s'], 1)}"


def paper_cell(r: dict) -> str:
  """The paper's success rate for row r's condition, formatted ("" for another scene or none)."""
  if any(k.startswith("scene_") for k in r) or not _env_spec(r).paper:  # not the paper's task
    return ""
  paper = rollouts.paper_success(r.get("scene", "dock"), r.get("wave_model", ""), r["sea_state"])
  return "" if paper is None else num(paper)


def condition_key(row: dict) -> tuple:
  """What makes two rows the same condition: scene, waves, sea state, current (speed, drift,
  random direction; without a current these mean nothing), buoyancy points per hull, episode
  length, and where a row has them a joint speed scale other than 2 and solver overrides."""
  speed = float(row.get("current_m_s", 0.0))
  current = (
    (
      speed,
      float(row.get("current_drift_rad", 0.0)),
      bool(row.get("current_random_direction", False)),
    )
    if speed
    else (0.0,)
  )
  return (
    row.get("scene", "dock"),
    row["wave_model"],
    row["sea_state"],
    *current,
    row.get("buoyancy_samples", 2),
    float(row.get("seconds", 30.0)),
    *_other_fields(row),
  )


# Row fields that only rows of a non-default condition have (evaluate.condition_fields).
_OPTIONAL_FIELDS = ("current_direction_rad", "wave_direction_rad")


def _other_fields(row: dict) -> tuple:
  """(name, value) of the row's non-default joint speed scale, solver overrides, scene parameters
  and fixed wave / current directions."""
  out = tuple(
    sorted(
      (k, v) for k, v in row.items() if k.startswith(("solver_", "scene_")) or k in _OPTIONAL_FIELDS
    )
  )
  if float(row.get("speed_scale", 2.0)) != 2.0:
    out = (("speed_scale", float(row["speed_scale"])),) + out
  return out


def condition_label(row: dict) -> str:
  label = f"{row['wave_model']} {row['sea_state']}"
  if row.get("scene", "dock") != "dock":
    label = f"{row['scene']} scene, {label}"
  return label + _label_suffix(row)


def _label_suffix(row: dict) -> str:
  """What a condition has beyond scene and waves: current, buoyancy points, speed, solver."""
  label = ""
  if row.get("current_m_s", 0.0):
    label += f" + {row['current_m_s']:g} m/s current"
  if row.get("buoyancy_samples", 2) != 2:
    label += f" ({row['buoyancy_samples']} buoyancy points per hull)"
  for name, value in _other_fields(row):
    label += f" ({name.replace('_', ' ')} {_option_text(value)})"
  return label


def _option_text(value) -> str:
  """An option's value in a label: a number as %g, a name as it is, a tuple of numbers spaced."""
  if isinstance(value, str):
    return value
  if isinstance(value, (list, tuple)):
    return " ".join(_option_text(v) for v in value)
  return f"{value:g}"


@dataclasses.dataclass(frozen=True)
class GroupStats:
  """One group of agents in one condition."""

  rates: tuple[float, ...]  # each agent's success rate, in the group's agent order
  successes: int  # pooled over the agents
  episodes: int

  @property
  def mean(self) -> float:
    return sum(self.rates) / len(self.rates)

  @property
  def std(self) -> float:
    """Sample standard deviation over the agents (0 for one agent)."""
    if len(self.rates) < 2:
      return 0.0
    m = self.mean
    return math.sqrt(sum((r - m) ** 2 for r in self.rates) / (len(self.rates) - 1))

  @property
  def pooled(self) -> float:
    """Success rate of all the group's episodes together (the centre of ci95's data)."""
    return self.successes / self.episodes

  @property
  def ci95(self) -> tuple[float, float]:
    return rollouts.wilson_interval(self.successes, self.episodes)

  def cell(self) -> str:
    lo, hi = self.ci95
    if len(self.rates) == 1:
      return f"{self.mean:.3f} [{lo:.3f}, {hi:.3f}]"
    per = " / ".join(f"{r:.3f}" for r in self.rates)
    return (
      f"{self.mean:.3f} ± {self.std:.3f} ({per}; pooled {self.successes}/{self.episodes} "
      f"[{lo:.3f}, {hi:.3f}])"
    )


def parse_groups(specs: list[str]) -> dict[str, str]:
  """'name=pattern' strings -> {name: pattern} (fnmatch patterns on agent names)."""
  groups = {}
  for spec in specs:
    name, sep, pattern = spec.partition("=")
    if not sep or not name or not pattern:
      raise ValueError(f"--group wants NAME=PATTERN (e.g. static='seed_*'), got {spec!r}")
    groups[name] = pattern
  return groups


def group_agents(agents: list[str], groups: dict[str, str]) -> dict[str, list[str]]:
  """Agent names of each group, in the order they first appear; every group must match one. An
  agent named by a path (`dockgrasp eval table` names agents by their checkpoint's path) matches a
  pattern on the whole path or on its last folder: 'seed_*' and '*spectral*/seed_*' both match
  policies/wave_sac_spectral_cpu_3seeds/seed_00."""
  out = {}
  for name, pattern in groups.items():
    hits = [
      a
      for a in agents
      if fnmatch.fnmatchcase(a, pattern)
      or fnmatch.fnmatchcase(a.rstrip("/").rsplit("/", 1)[-1], pattern)
    ]
    if not hits:
      raise ValueError(f"group {name!r}: no agent matches {pattern!r}; agents: {', '.join(agents)}")
    out[name] = hits
  return out


def table_rows(rows: list[dict], groups: dict[str, str]) -> list[tuple[str, dict[str, GroupStats]]]:
  """[(condition label, {group: GroupStats})] in the order conditions first appear. Agents
  (within one condition) must each appear once; a group missing in a condition is left out of it."""
  agents = list(dict.fromkeys(r["agent"] for r in rows))
  members = group_agents(agents, groups)
  by_cond: dict[tuple, dict[str, dict]] = {}
  labels = {}
  for r in rows:
    key = condition_key(r)
    labels.setdefault(key, condition_label(r))
    cond = by_cond.setdefault(key, {})
    if r["agent"] in cond:
      raise ValueError(
        f"agent {r['agent']!r} appears twice in condition {labels[key]!r}: "
        "give each result file's agents distinct folder names"
      )
    cond[r["agent"]] = r
  out = []
  for key, cond in by_cond.items():
    stats = {}
    for name, names in members.items():
      present = [cond[a] for a in names if a in cond]
      if present:
        stats[name] = GroupStats(
          rates=tuple(p["successes"] / p["episodes"] for p in present),
          successes=sum(p["successes"] for p in present),
          episodes=sum(p["episodes"] for p in present),
        )
    out.append((labels[key], stats))
  return out


def ablation_table(rows: list[dict], groups: dict[str, str]) -> str:
  """The ablation as a markdown table: one row per condition, one column per group (groups: name
  -> fnmatch pattern on agent names, as parse_groups returns them)."""
  return markdown_table(table_rows(rows, groups), list(groups))


def markdown_table(body: list[tuple[str, dict[str, GroupStats]]], names: list[str]) -> str:
  """`table_rows` output as a markdown table, one column per group in names' order."""
  lines = [
    "| condition | "
    + " | ".join(
      f"{n}: success at the end, mean ± std over agents (each; pooled [95% CI])" for n in names
    )
    + " |",
    "|---" * (len(names) + 1) + "|",
  ]
  for label, stats in body:
    lines.append(
      f"| {label} | " + " | ".join(stats[n].cell() if n in stats else "-" for n in names) + " |"
    )
  return "\n".join(lines) + "\n"


# Evaluation rows -------------------------------------------------------------------------------
def _conditions(rows: list[dict]) -> list[tuple]:
  return list(dict.fromkeys(condition_key(r) for r in rows))


def console_table(rows: list[dict], legend: bool = True, lift_m: float = 0.20) -> str:
  """Aligned plain text for a terminal, one line per condition and agent (under 80 columns for
  agent names of up to ~10 characters): success at the end [95% CI], success within the episode,
  time to grasp, the paper's rate; then the episodes per condition and (legend) one line saying
  what the two success rates mean, with the success lift `lift_m` (m)."""
  counts = list(dict.fromkeys(r["episodes"] for r in rows))
  head = [
    ("", "condition"),
    ("", "agent"),
    ("success", "at the end [95% CI]"),
    ("success", "within"),
    ("time to grasp (s)", "median [IQR]"),
    ("", "paper"),
  ]
  if len(counts) > 1:
    head.insert(2, ("", "n"))
  body = []
  for key in _conditions(rows):
    first = True
    for r in (x for x in rows if condition_key(x) == key):
      cells = [
        _short_label(r) if first else "",
        str(r.get("agent", "")),
        _success(r),
        num(r.get("success_within_rate")),
        _grasp_time(r),
        paper_cell(r) if first else "",
      ]
      if len(counts) > 1:
        cells.insert(2, str(r["episodes"]))
      body.append(cells)
      first = False
  lines = _aligned([list(h) for h in zip(*head)] + body)
  n = f"{counts[0]} episodes" if len(counts) == 1 else "n episodes"
  spec = _env_spec(rows[0])
  paper = "; paper: the paper's success over 15 trials" if spec.paper else ""
  lines.append(f"{n} per condition and agent{paper}")
  if legend:
    end = spec.legend.format(lift=100 * lift_m)
    lines.append(LEGEND.format(end=end, paper=" (the paper's criterion)" if spec.paper else ""))
  return "\n".join(lines)


def _short_label(row: dict) -> str:
  if row.get("scene", "dock") == "static":
    return "static scene" + _label_suffix(row)
  return condition_label(row)


def _aligned(table: list[list[str]]) -> list[str]:
  widths = [max(len(row[i]) for row in table) for i in range(len(table[0]))]
  return ["  ".join(c.ljust(w) for c, w in zip(row, widths)).rstrip() for row in table]


def comparison_table(rows: list[dict]) -> str:
  """Markdown: per condition, each agent's success [95% CI], time to grasp, lift, the paper."""
  agents = list(dict.fromkeys(r.get("agent", "") for r in rows))
  head = "| condition | " + " | ".join(
    f"{a} success at the end [95% CI] (within the episode)" for a in agents
  )
  head += " | " + " | ".join(f"{a} time to grasp, median [IQR] s" for a in agents) + " | paper |"
  lines = [head, "|" + "---|" * (2 * len(agents) + 2)]
  for key in _conditions(rows):
    cond = {r.get("agent", ""): r for r in rows if condition_key(r) == key}
    cells_s, cells_t = [], []
    for a in agents:
      r = cond.get(a)
      if r is None:
        cells_s.append("-"), cells_t.append("-")
        continue
      within = r.get("success_within_rate")
      cells_s.append(_success(r) + ("" if within is None else f" (within: {num(within)})"))
      cells_t.append(_grasp_time(r))
    r = next(iter(cond.values()))
    name = (
      "static (training scene)"
      if r["scene"] == "static"
      else f"{r['wave_model']} sea state {r['sea_state']}{_label_suffix(r)}"
    )
    lines.append(
      f"| {name} (n={r['episodes']}) | "
      + " | ".join(cells_s)
      + " | "
      + " | ".join(cells_t)
      + f" | {paper_cell(r)} |"
    )
  return "\n".join(lines)


def csv_text(rows: list[dict]) -> str:
  """The rows as CSV at full precision (intervals split into _lo/_hi, _q25/_q75 columns)."""
  import csv
  import io

  flat = []
  for r in rows:
    f = dict(r)
    f["success_ci95_lo"], f["success_ci95_hi"] = f.pop("success_ci95")
    f["time_to_grasp_q25_s"], f["time_to_grasp_q75_s"] = f.pop("time_to_grasp_iqr_s")
    flat.append(f)
  fields = list(dict.fromkeys(k for f in flat for k in f))
  buf = io.StringIO(newline="")
  w = csv.DictWriter(buf, fieldnames=fields)
  w.writeheader()
  w.writerows(flat)
  return buf.getvalue()


def write_csv(path, rows: list[dict]) -> None:
  """csv_text(rows) written atomically to path (files.atomic_write: whole or not at all)."""
  from dockgrasp_mjx import files

  files.atomic_write(path, csv_text(rows))


def motion_table(rows: list[dict]) -> str:
  """Markdown: the sea-motion report (motion.report's rows)."""
  head = (
    "| sea state | wave p2p (m) | wave 4std (m) | heave std / p2p (m) | roll std / p2p (deg) "
    "| pitch std / p2p (deg) | arm base p2p (m) |"
  )
  lines = [head, "|" + "---|" * 7]
  for r in rows:
    lines.append(
      f"| {r['wave_model']} {r['sea_state']} | {num(r['wave_p2p_m'])} | {num(r['wave_4std_m'])} "
      f"| {num(r['heave_std_m'])} / {num(r['heave_p2p_m'])} "
      f"| {num(r['roll_std_deg'], 2)} / {num(r['roll_p2p_deg'], 2)} "
      f"| {num(r['pitch_std_deg'], 2)} / {num(r['pitch_p2p_deg'], 2)} "
      f"| {num(r['arm_base_p2p_m'])} |"
    )
  return "\n".join(lines)


# Robustness table (robustness.py's rows) ---------------------------------------------------------
def robustness_value(parameter: str, value: float, default: bool = False) -> str:
  """A grid value for display: rad also in degrees ("0.785 (45°)"), others as given; `default`
  marks the default cell's ("1 (default)", "0.000 (0°, default)")."""
  if parameter.endswith("_rad"):
    return f"{num(value, 3)} ({math.degrees(value):.0f}°{', default' if default else ''})"
  return f"{value:g}" + (" (default)" if default else "")


def robustness_heading(parameter: str, rows: list[dict] | None = None) -> str:
  """A parameter's name and unit; a current direction's with the current's speed (from rows)."""
  label, unit = config.GRID_PARAMETERS[parameter]
  text = f"{label} ({unit})" if unit else label
  if parameter == "current_direction_rad" and rows:
    speeds = {r["current_m_s"] for r in rows if r.get("parameter") == parameter}
    if len(speeds) == 1:
      text += f", current {next(iter(speeds)):g} m/s"
  return text


def _robustness_columns(rows: list[dict]) -> list[tuple[str, int]]:
  """(agent, sea state) in the order first met, agent by agent."""
  agents = list(dict.fromkeys(r["agent"] for r in rows))
  states = list(dict.fromkeys(r["sea_state"] for r in rows))
  return [(a, s) for a in agents for s in states]


def robustness_table(rows: list[dict], defaults: dict, parameter: str) -> str:
  """One parameter's markdown table: a row per value (ascending; the default cell's marked
  "(default)", or first as "default (...)" where it is not on this axis: a current direction
  where the default has no such current), a column per agent x sea state, cells
  "0.95 [0.92, 0.97]" (success at the end and its 95% Wilson interval, 2 decimals).

  rows: robustness.run's rows (evaluate's with "parameter" and "value"); defaults:
  robustness.defaults (parameter -> the default cell's value or None)."""
  from dockgrasp_mjx.evaluation import robustness

  mine = [r for r in rows if r.get("parameter") == parameter]
  default = [r for r in rows if r.get("parameter") == robustness.DEFAULT]
  columns = _robustness_columns(mine + default)
  wave = next((r["wave_model"] for r in mine + default), "")
  by_value: dict = {}
  for r in mine:
    by_value.setdefault(float(r["value"]), {})[(r["agent"], r["sea_state"])] = r
  body = []
  d_value = defaults.get(parameter)
  if default and d_value is None:
    speed = default[0].get("current_m_s", 0.0)
    note = "no current" if not speed else f"current {speed:g} m/s at its own direction"
    body.append((f"default ({note})", {(r["agent"], r["sea_state"]): r for r in default}))
  elif default:
    by_value.setdefault(float(d_value), {}).update(
      {(r["agent"], r["sea_state"]): r for r in default}
    )
  for v in sorted(by_value):
    is_default = bool(default) and d_value is not None and abs(v - d_value) < 1e-9
    body.append((robustness_value(parameter, v, is_default), by_value[v]))
  head = robustness_heading(parameter, rows)
  lines = [
    f"| {head} | " + " | ".join(f"{a}, {wave} {s}" for a, s in columns) + " |",
    "|---" * (len(columns) + 1) + "|",
  ]
  for label, cells in body:
    out = []
    for col in columns:
      r = cells.get(col)
      out.append(
        "-" if r is None else f"{num(r['success_rate'], 2)} {interval(*r['success_ci95'], 2)}"
      )
    lines.append(f"| {label} | " + " | ".join(out) + " |")
  return "\n".join(lines) + "\n"


def robustness_tables(rows: list[dict], defaults: dict) -> str:
  """Every parameter's robustness_table (those with rows, in config.GRID_PARAMETERS order), each
  under a bold heading, then a line with the episodes per cell."""
  from dockgrasp_mjx.evaluation import robustness

  present = {r.get("parameter") for r in rows}
  parts = [
    f"**{robustness_heading(p, rows)}**\n\n{robustness_table(rows, defaults, p)}"
    for p in config.GRID_PARAMETERS
    if p in present
  ]
  if not parts and robustness.DEFAULT in present:  # the default cell alone (an interrupted run)
    parts = [f"**default cell**\n\n{_default_only(rows)}"]
  counts = sorted({r["episodes"] for r in rows})
  n = " / ".join(str(c) for c in counts)
  parts.append(
    f"{n} episodes per cell, agent and sea state (the same episodes in every cell); success at "
    "the end [95% Wilson interval]; every other parameter at the default cell's value."
  )
  return "\n".join(parts) + "\n"


def _default_only(rows: list[dict]) -> str:
  from dockgrasp_mjx.evaluation import robustness

  default = [r for r in rows if r.get("parameter") == robustness.DEFAULT]
  columns = _robustness_columns(default)
  wave = default[0]["wave_model"]
  cells = {(r["agent"], r["sea_state"]): r for r in default}
  return (
    "| cell | "
    + " | ".join(f"{a}, {wave} {s}" for a, s in columns)
    + " |\n"
    + "|---" * (len(columns) + 1)
    + "|\n| default | "
    + " | ".join(
      f"{num(cells[c]['success_rate'], 2)} {interval(*cells[c]['success_ci95'], 2)}"
      for c in columns
    )
    + " |\n"
  )
