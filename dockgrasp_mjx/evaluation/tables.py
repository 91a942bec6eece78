"""Ablation tables from `eval.py policy --json` files: agents in groups (static seeds, wave-trained
seeds, ...), and per condition each group's success per agent, mean +- std over its agents and the
pooled rate with its 95% Wilson interval.

  python eval.py table a.json b.json --group static='seed_*' --group waves='member_*' --md t.md
"""

from __future__ import annotations

import dataclasses
import fnmatch
import math

from dockgrasp_mjx.evaluation import rollouts


def condition_key(row: dict) -> tuple:
  """What makes two rows the same condition: scene, waves, sea state, current (speed, drift,
  random direction; without a current these mean nothing), buoyancy points per hull, episode
  length."""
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
  )


def condition_label(row: dict) -> str:
  label = f"{row['wave_model']} {row['sea_state']}"
  if row.get("scene", "dock") != "dock":
    label = f"{row['scene']} scene, {label}"
  if row.get("current_m_s", 0.0):
    label += f" + {row['current_m_s']:g} m/s current"
  if row.get("buoyancy_samples", 2) != 2:
    label += f" ({row['buoyancy_samples']} buoyancy points per hull)"
  return label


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
  agent named by a path (`eval.py table` names agents by their checkpoint's path) matches a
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


def markdown(rows: list[dict], groups: dict[str, str]) -> str:
  """The ablation as a markdown table: one row per condition, one column per group."""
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
