"""Rewrites the generated tables of README.md and docs/*.md from the JSON files they show.

A generated table sits between two markers on lines of their own:

  <!-- table:NAME -->
  ... (rewritten by this script; do not edit by hand)
  <!-- /table:NAME -->

`TABLES` below says what each NAME is made of: JSON files written by `eval.py policy --json` /
`eval.py scripted --json` / `eval.py motion --json` (paths relative to the repository root) and
one of three kinds:

- "comparison": one row per condition (scene, waves, sea state, current, buoyancy points), one
  group of columns per agent (renamed per file with "rename"; "agents" keeps and orders them),
  each cell formatted here from the rows' own numbers (the Wilson interval is the one the file
  records), optionally the paper's success rates beside them.
- "ablation": the grouped table that `python eval.py table FILES --group NAME=PATTERN` prints
  (per group: mean +- std over agents, each agent, pooled 95% interval), run as a subprocess.
- "motion": the sea-motion table of `eval.py motion --json` files.
- "robustness": the tables of one `eval.py robustness --json` file ("file"), all parameters or
  the one named by "parameter", as `dockgrasp eval robustness --md` writes them
  (tables.robustness_tables); a file of an interrupted run ("complete": false) is refused. E.g.
  "robustness_mass": {"kind": "robustness", "file": D + "NAME/robustness.json",
  "parameter": "cube_mass_kg"} and the markers `<!-- table:robustness_mass -->` on a page.

Usage (from anywhere):

  python docs/generate_tables.py          # rewrite every out-of-date block
  python docs/generate_tables.py --check  # exit 1 if any block is out of date (for a test)

docs/benchmarks.md is left to benchmarks/make_tables.py (OTHER_GENERATORS).
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
D = "docs/data/"

# The paper's SAC: success over 15 trials per sea state (14/15, 13/15, 12/15), under its reading
# of WMO sea states 0 / 1 / 2. Shown beside mbzirc and regular rows only: spectral seas are ours.
PAPER = {0: "0.933", 1: "0.87", 2: "0.80"}
PAPER_HEADER = "paper's SAC (15 trials)"
PAPER_WAVES = ("mbzirc", "regular")

# Cell kinds of "comparison" tables: header suffix per agent.
CELL_HEADERS = {
  "success": "at the end [95% CI]",
  "rate": "at the end",
  "within": "within the episode",
  "success_within": "at the end [95% CI] (within the episode)",
  "count": "successes",
  "grasp_s": "time to grasp, median (s)",
}

# Motion tables: (header, key, format) per column after the condition.
MOTION_COLUMNS = [
  ("wave p2p (m)", "wave_p2p_m", "{:.3f}"),
  ("heave std / p2p (m)", ("heave_std_m", "heave_p2p_m"), "{:.3f} / {:.3f}"),
  ("roll std / p2p (deg)", ("roll_std_deg", "roll_p2p_deg"), "{:.2f} / {:.2f}"),
  ("pitch std / p2p (deg)", ("pitch_std_deg", "pitch_p2p_deg"), "{:.2f} / {:.2f}"),
  ("arm base p2p (m)", "arm_base_p2p_m", "{:.3f}"),
]

SHIPPED = {"policy": "shipped static SAC", "scripted": "scripted baseline"}
SLS = D + "solver_line_search/"
ABL = D + "ablation_cpu_1000/"
H100 = D + "paper_experiment_h100_1000/"
SEEDS_H100 = {"member_00": "seed 0", "member_01": "seed 1", "member_02": "seed 2"}
LINKED = D + "linked_pads_h200_1000/"
SEEDS_LINKED = {
  "seed_00": "seed 0 (static_sac_cpu)",
  "seed_01": "seed 1",
  "seed_02": "seed 2",
  "scripted": "scripted baseline",
}

HEADLINE = {
  "wave_sac_cpu_randomized": "default SAC",
  "static_sac_cpu": "static-scene SAC",
  "scripted": "scripted baseline",
}

TABLES = {
  # README: the default policy, the paper's experiment (the static-scene policy) and the scripted
  # baseline on the same episodes.
  "headline": {
    "kind": "comparison",
    "files": [
      {"path": D + "headline_h100_1000/policies_1000.partial.json", "rename": HEADLINE},
      {"path": D + "headline_h100_1000/scripted_1000.json", "rename": HEADLINE},
    ],
    "agents": ["default SAC", "static-scene SAC", "scripted baseline"],
    "where": {"scene": "dock", "wave_model": "mbzirc"},
    "cells": ["success", "within"],
    "paper": True,
  },
  # docs/scene_parameters.md: the robustness table (one H100, 256 episodes per cell)
  "robustness_256_policies": {
    "kind": "robustness",
    "file": D + "robustness_h100_256/robustness_policies.json",
  },
  "robustness_256_scripted": {
    "kind": "robustness",
    "file": D + "robustness_h100_256/robustness_scripted.json",
  },
  # docs/scene_parameters.md: the model of 0.11 (one H100, 256 episodes per cell); the policies'
  # run stopped at its time limit after 7 of the 23 cells
  "robustness_linked_policies": {
    "kind": "robustness",
    "file": D + "robustness_linked_h100_256/robustness_policies.partial.json",
    "partial": True,
  },
  "robustness_linked_scripted": {
    "kind": "robustness",
    "file": D + "robustness_linked_h100_256/robustness_scripted.json",
  },
  # docs/paper_reproduction.md: the model of 0.11 (linked pads, the Coulomb contact), one H200
  "paper_linked_h200": {
    "kind": "comparison",
    "files": [
      {"path": LINKED + "seeds_static_1000.partial.json", "rename": SEEDS_LINKED},
      {"path": LINKED + "seeds_mbzirc_1000.json", "rename": SEEDS_LINKED},
      {"path": LINKED + "seeds_regular_1000.json", "rename": SEEDS_LINKED},
      {"path": LINKED + "scripted_1000.json", "rename": SEEDS_LINKED},
    ],
    "agents": ["seed 0 (static_sac_cpu)", "seed 1", "seed 2", "scripted baseline"],
    "cells": ["success_within"],
    "paper": True,
  },
  "paper_linked_h200_seeds": {
    "kind": "ablation",
    "files": [LINKED + "seeds_mbzirc_1000.json", LINKED + "seeds_regular_1000.json"],
    "groups": [("three_cpu_seeds", "seed_*")],
  },
  # docs/paper_reproduction.md
  "paper_cpu_200": {
    "kind": "comparison",
    "files": [
      {"path": D + "shipped_policy_mbzirc_cpu_200/policy_and_scripted.json", "rename": SHIPPED}
    ],
    "cells": ["success", "within", "grasp_s"],
    "paper": True,
  },
  "paper_regular_cpu_200": {
    "kind": "comparison",
    "files": [
      {"path": D + "shipped_policy_regular_cpu_200/policy_and_scripted.json", "rename": SHIPPED}
    ],
    "cells": ["success", "within"],
    "paper": True,
  },
  "paper_h100": {
    "kind": "comparison",
    "files": [
      {"path": H100 + "static_3seeds_mbzirc_1000.json", "rename": SEEDS_H100},
      {"path": H100 + "static_3seeds_regular_1000.json", "rename": SEEDS_H100},
      {"path": H100 + "shipped_mbzirc_1000.json", "rename": SHIPPED},
      {"path": H100 + "shipped_regular_1000.json", "rename": SHIPPED},
      {"path": H100 + "scripted_mbzirc_static_1000.json", "rename": SHIPPED},
    ],
    "agents": ["seed 0", "seed 1", "seed 2", "shipped static SAC", "scripted baseline"],
    "cells": ["success_within"],
    "paper": True,
  },
  "paper_h100_seeds": {
    "kind": "ablation",
    "files": [H100 + "static_3seeds_mbzirc_1000.json", H100 + "static_3seeds_regular_1000.json"],
    "groups": [("three_h100_seeds", "member_*")],
  },
  "paper_h100_repeat": {
    "kind": "comparison",
    "files": [
      {"path": H100 + "shipped_mbzirc_1000.json", "rename": {"policy": "H100, commit 9a598cf"}},
      {
        "path": D + "shipped_policy_mbzirc_h100_repeat/shipped_mbzirc_1000.json",
        "rename": {"policy": "H100 again, commit e0cb758"},
      },
    ],
    "cells": ["success", "within"],
    "paper": True,
  },
  "older_gpu_policy": {
    "kind": "comparison",
    "files": [
      {
        "path": D + "older_gpu_policy_mbzirc_cpu_200/policy_and_scripted.json",
        "rename": {"policy": "policies/static_sac"},
      }
    ],
    "agents": ["policies/static_sac"],
    "cells": ["success", "within"],
    "paper": True,
  },
  # docs/waves_and_currents.md
  "ablation_1000": {
    "kind": "ablation",
    "files": [
      ABL + "wave_mbzirc012.json",
      ABL + "static_mbzirc2.json",
      H100 + "shipped_mbzirc_1000.json",
      H100 + "static_3seeds_mbzirc_1000.json",
      ABL + "wave_mbzirc01_cur025.json",
      ABL + "static_mbzirc01_cur025.json",
      ABL + "wave_mbzirc2_cur025.json",
      ABL + "static_mbzirc2_cur025.json",
      ABL + "wave_mbzirc01_cur05.json",
      ABL + "static_mbzirc01_cur05.json",
      ABL + "wave_mbzirc2_cur05.json",
      ABL + "static_mbzirc2_cur05.json",
      ABL + "wave_spectral234.json",
      ABL + "static_spectral234.json",
      ABL + "mixed_mbzirc2.json",
      ABL + "mixed_spectral234.json",
    ],
    "groups": [
      ("spectral_trained", "*spectral*/seed_*"),
      ("mixed_trained", "*mixed*/seed_*"),
      ("static", "policies/static_sac*"),
      ("static_3seeds_h100", "/tmp/sB/member_*"),
      ("shipped_static_h100", "/work/main/policies/static_sac_cpu"),
    ],
  },
  "heldout": {
    "kind": "comparison",
    "files": [
      {
        "path": D + f"shipped_wave_policy_heldout_cpu_1000/{name}.json",
        "rename": {"policy": "shipped wave-trained (seed_00)"},
      }
      for name in ("mbzirc0", "mbzirc1", "mbzirc2", "spectral34")
    ],
    "cells": ["success", "within"],
    "paper": True,
  },
  "spectral_static_64": {
    "kind": "comparison",
    "files": [
      {"path": D + "shipped_policy_spectral_cpu_64/policy_and_scripted.json", "rename": SHIPPED}
    ],
    "cells": ["success", "within"],
  },
  "current_static_64": {
    "kind": "comparison",
    "files": [
      {"path": D + "shipped_policy_current05_cpu_64/policy_and_scripted.json", "rename": SHIPPED}
    ],
    "cells": ["success", "within"],
  },
  "wave_spectral_64": {
    "kind": "ablation",
    "files": [
      D + "wave_spectral_3seeds_cpu_64/mbzirc012.json",
      D + "wave_spectral_3seeds_cpu_64/spectral1234.json",
      D + "wave_spectral_3seeds_cpu_64/mbzirc012_cur05.json",
      D + "wave_spectral_3seeds_cpu_64/spectral23_cur05.json",
    ],
    "groups": [("spectral_trained", "seed_*"), ("static", "static_sac_cpu")],
  },
  "wave_mbzirc_100": {
    "kind": "ablation",
    "files": [
      D + "wave_mbzirc_3seeds_cpu_100/wave_3seeds_mbzirc_100.json",
      D + "shipped_policy_mbzirc_cpu_200/policy_rerun.json",
    ],
    "groups": [("mbzirc_trained", "seed_*"), ("static", "static_sac_cpu")],
  },
  "wave_one_seed": {
    "kind": "comparison",
    "files": [
      {
        "path": D + "shipped_policy_mbzirc_cpu_200/policy_and_scripted.json",
        "rename": {"policy": "static (shipped)"},
      },
      {
        "path": D + "wave_finetune_one_seed_cpu/finetune_10s_mbzirc_200.json",
        "rename": {"policy": "fine-tuned, 10 s episodes"},
      },
      {
        "path": D + "wave_finetune_one_seed_cpu/finetune_30s_mbzirc_200.json",
        "rename": {"policy": "fine-tuned, 30 s episodes"},
      },
      {
        "path": D + "shipped_policy_current05_cpu_64/policy_and_scripted.json",
        "rename": {"policy": "static (shipped)"},
      },
      {
        "path": D + "wave_finetune_one_seed_cpu/finetune_10s_current05_64.json",
        "rename": {"policy": "fine-tuned, 10 s episodes"},
      },
    ],
    "agents": ["static (shipped)", "fine-tuned, 10 s episodes", "fine-tuned, 30 s episodes"],
    "cells": ["success"],
  },
  # docs/physics_validation.md
  "sea_motion": {"kind": "motion", "files": [D + "sea_motion_mbzirc/motion.json"]},
  "buoyancy_motion": {"kind": "motion", "files": [D + "buoyancy_samples_spectral/motion.json"]},
  "buoyancy_eval": {
    "kind": "comparison",
    "files": [
      {
        "path": D + "solver_iterations/older_gpu_policy_and_scripted_spectral_64_4iterations.json",
        "rename": {"policy": "policies/static_sac", "scripted": "scripted baseline"},
      },
      {
        "path": D + "buoyancy_samples_spectral/older_gpu_policy_and_scripted_24points_64.json",
        "rename": {"policy": "policies/static_sac", "scripted": "scripted baseline"},
      },
    ],
    "where": {"sea_state": [1, 2, 3, 4]},
    "cells": ["success", "within"],
  },
  "roll_damping": {
    "kind": "comparison",
    "files": [
      {
        "path": D + "scripted_before_roll_damping_cpu_1000/scripted.json",
        "rename": {"scripted": "damping 100 N m s/rad"},
      },
      {
        "path": D + "older_gpu_policy_mbzirc_cpu_200/policy_and_scripted.json",
        "rename": {"scripted": "damping 2000 N m s/rad"},
      },
    ],
    "agents": ["damping 100 N m s/rad", "damping 2000 N m s/rad"],
    "where": {"scene": "dock"},
    "cells": ["success"],
  },
  "gpu_precision": {
    "kind": "comparison",
    "files": [
      {
        "path": D + "scripted_tf32_h200/scripted_mbzirc_1000.json",
        "rename": {"scripted": "H200, TF32, 4 iterations"},
      },
      {
        "path": D + "scripted_before_roll_damping_cpu_1000/scripted.json",
        "rename": {"scripted": "CPU, 4 iterations"},
      },
      {
        "path": D + "older_gpu_policy_mbzirc_cpu_200/policy_and_scripted.json",
        "rename": {"scripted": "CPU, 4 iterations"},
      },
      {
        "path": H100 + "scripted_mbzirc_static_1000.json",
        "rename": {"scripted": "H100, float32, 8 iterations"},
      },
      {
        "path": D + "shipped_policy_mbzirc_cpu_200/policy_and_scripted.json",
        "rename": {"scripted": "CPU, 8 iterations"},
      },
    ],
    "agents": [
      "H200, TF32, 4 iterations",
      "CPU, 4 iterations",
      "H100, float32, 8 iterations",
      "CPU, 8 iterations",
    ],
    "cells": ["success"],
  },
  # docs/solver.md
  "solver_iterations_policy": {
    "kind": "comparison",
    "files": [
      {
        "path": D + "solver_iterations/shipped_policy_mbzirc_200_4iterations.json",
        "rename": {"policy": "4 iterations"},
      },
      {
        "path": D + "shipped_policy_mbzirc_cpu_200/policy_and_scripted.json",
        "rename": {"policy": "8 iterations"},
      },
    ],
    "agents": ["4 iterations", "8 iterations"],
    "cells": ["success", "within"],
    "paper": True,
  },
  "solver_iterations_scripted": {
    "kind": "comparison",
    "files": [
      {
        "path": D + "solver_iterations/older_gpu_policy_and_scripted_spectral_64_4iterations.json",
        "rename": {"scripted": "scripted, 4 iterations"},
      },
      {
        "path": D + "shipped_policy_spectral_cpu_64/policy_and_scripted.json",
        "rename": {"scripted": "scripted, 8 iterations"},
      },
    ],
    "agents": ["scripted, 4 iterations", "scripted, 8 iterations"],
    "cells": ["success", "within"],
  },
  "line_search": {
    "kind": "comparison",
    "files": [
      {
        "path": SLS + f"{name}.json",
        "rename": {"policy": f"policy, {ls}", "scripted": f"scripted, {ls}"},
      }
      for name, ls in (
        ("ss01_ls8", "ls 8"),
        ("ss01_ls4", "ls 4"),
        ("base", "ls 8"),
        ("ls4", "ls 4"),
        ("sbase", "ls 8"),
        ("sls4", "ls 4"),
      )
    ],
    "agents": ["policy, ls 8", "policy, ls 4", "scripted, ls 8", "scripted, ls 4"],
    "cells": ["count"],
  },
  "solver_other": {
    "kind": "comparison",
    "files": [
      {
        "path": SLS + f"{name}.json",
        "rename": {"policy": f"policy, {opt}", "scripted": f"scripted, {opt}"},
      }
      for name, opt in (
        ("tol6", "tolerance 1e-6"),
        ("stol6_ls4", "tolerance 1e-6"),
        ("it4ls2", "4 iterations, ls 2"),
      )
    ],
    "agents": [
      "policy, tolerance 1e-6",
      "scripted, tolerance 1e-6",
      "policy, 4 iterations, ls 2",
      "scripted, 4 iterations, ls 2",
    ],
    "cells": ["count"],
  },
  # docs/training.md
  "cpu_665k": {
    "kind": "comparison",
    "files": [
      {
        "path": D + "solver_iterations/shipped_policy_mbzirc_200_4iterations.json",
        "rename": {"policy": "371k env steps (shipped)"},
      },
      {
        "path": D + "cpu_policy_665k_mbzirc_cpu_200/policy_665k.json",
        "rename": {"policy": "665k env steps"},
      },
    ],
    "cells": ["success", "within"],
  },
}

BLOCK = re.compile(
  r"(?P<open><!-- table:(?P<name>[\w-]+) -->\n)(?P<body>.*?)(?P<close><!-- /table:(?P=name) -->)",
  re.DOTALL,
)


def load_rows(path: str) -> list[dict]:
  """Returns the result rows of one JSON file (a {"rows": [...]} object or a bare list)."""
  data = json.loads((ROOT / path).read_text())
  return data["rows"] if isinstance(data, dict) else data


def condition(row: dict) -> str:
  """Names a row's condition: scene or waves and sea state, current, buoyancy points."""
  if row.get("scene") == "static":
    label = "static scene"
  else:
    label = f"{row['wave_model']} {row['sea_state']}"
  current = row.get("current_m_s") or 0.0
  if current:
    label += f" + {current:g} m/s current"
  points = row.get("buoyancy_samples")
  if points not in (None, 2):
    label += f", {points} buoyancy points"
  return label


def matches(row: dict, where: dict) -> bool:
  """Whether a row passes a filter {key: value or list of values}."""
  for key, want in where.items():
    values = want if isinstance(want, list) else [want]
    if row.get(key) not in values:
      return False
  return True


def cell(row: dict | None, kind: str) -> str:
  """Formats one agent's number of one kind for one condition ("-" where there is none)."""
  if row is None:
    return "-"
  rate = row["success_rate"]
  if kind == "rate":
    return f"{rate:.3f}"
  if kind in ("success", "success_within"):
    lo, hi = row["success_ci95"]
    text = f"{rate:.3f} [{lo:.3f}, {hi:.3f}]"
    if kind == "success_within" and row.get("success_within_rate") is not None:
      text += f" ({row['success_within_rate']:.3f})"
    return text
  if kind == "within":
    within = row.get("success_within_rate")
    return "-" if within is None else f"{within:.3f}"
  if kind == "count":
    successes = row.get("successes", round(rate * row["episodes"]))
    return f"{successes}/{row['episodes']}"
  if kind == "grasp_s":
    median = row.get("time_to_grasp_median_s")
    return "-" if median is None else f"{median:.1f}"
  raise ValueError(f"unknown cell kind {kind!r}")


def markdown(header: list[str], body: list[list[str]]) -> str:
  """A markdown table."""
  lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
  lines += ["| " + " | ".join(row) + " |" for row in body]
  return "\n".join(lines)


def comparison(spec: dict) -> str:
  """Per condition, each agent's cells (and the paper's rate) from eval.py JSON rows."""
  where = spec.get("where", {})
  by_condition: dict[str, dict[str, dict]] = {}
  agents_seen: list[str] = []
  for entry in spec["files"]:
    entry = {"path": entry} if isinstance(entry, str) else entry
    rename = entry.get("rename", {})
    for row in load_rows(entry["path"]):
      if not matches(row, where):
        continue
      agent = row.get("agent", "scripted")  # eval.py scripted writes no agent
      agent = rename.get(agent, agent)
      if agent not in agents_seen:
        agents_seen.append(agent)
      by_condition.setdefault(condition(row), {})[agent] = row
  agents = spec.get("agents", agents_seen)
  cells = spec["cells"]
  header = ["condition", "episodes"]
  header += [f"{agent}: {CELL_HEADERS[kind]}" for agent in agents for kind in cells]
  if spec.get("paper"):
    header.append(PAPER_HEADER)
  body = []
  for name, rows in by_condition.items():
    present = [rows[agent] for agent in agents if agent in rows]
    if not present:
      continue
    episodes = []
    for row in present:
      if str(row["episodes"]) not in episodes:
        episodes.append(str(row["episodes"]))
    line = [name, " / ".join(episodes)]
    line += [cell(rows.get(agent), kind) for agent in agents for kind in cells]
    if spec.get("paper"):
      first = present[0]
      paper = first.get("scene") == "dock" and first.get("wave_model") in PAPER_WAVES
      line.append(PAPER.get(first.get("sea_state"), "-") if paper else "-")
    body.append(line)
  return markdown(header, body)


def ablation(spec: dict) -> str:
  """The table `python eval.py table FILES --group NAME=PATTERN ...` prints."""
  command = [sys.executable, "eval.py", "table", *spec["files"]]
  for name, pattern in spec["groups"]:
    command += ["--group", f"{name}={pattern}"]
  done = subprocess.run(command, cwd=ROOT, capture_output=True, text=True)
  if done.returncode != 0:
    raise RuntimeError(f"{' '.join(command)} failed:\n{done.stderr}")
  lines = [line for line in done.stdout.splitlines() if line.startswith("|")]
  if not lines:
    raise RuntimeError(f"{' '.join(command)} printed no table:\n{done.stdout}")
  return "\n".join(lines)


def unsigned_zero(value: float) -> float:
  """The value, with a rounding-level negative (-1e-9) shown as 0 rather than -0.000."""
  return 0.0 if abs(value) < 5e-7 else value


def motion(spec: dict) -> str:
  """Hull motion per sea state (and buoyancy points per hull where a file has several)."""
  rows = [row for path in spec["files"] for row in load_rows(path)]
  points = {row.get("buoyancy_samples", row.get("n_samples", 2)) for row in rows}
  header = ["sea state"] + (["points per hull"] if len(points) > 1 else [])
  header += [title for title, _, _ in MOTION_COLUMNS]
  body = []
  for row in rows:
    line = [f"{row['wave_model']} {row['sea_state']}"]
    if len(points) > 1:
      line.append(str(row.get("buoyancy_samples", row.get("n_samples", 2))))
    for _, keys, fmt in MOTION_COLUMNS:
      keys = keys if isinstance(keys, tuple) else (keys,)
      line.append(fmt.format(*(unsigned_zero(row[key]) for key in keys)))
    body.append(line)
  return markdown(header, body)


def robustness(spec: dict) -> str:
  """The tables of an `eval.py robustness --json` file (one parameter's with "parameter")."""
  path = ROOT / spec["file"]
  data = json.loads(path.read_text())
  partial = spec.get("partial", False)  # the cells an interrupted run finished, said so in the page
  if (data.get("complete") is not True and not partial) or "defaults" not in data:
    raise RuntimeError(
      f"{spec['file']}: not a complete `eval.py robustness --json` file (interrupted runs write "
      'NAME.partial.json with "complete": false); run the command again to its end'
    )
  if str(ROOT) not in sys.path:  # the package of this checkout, installed or not
    sys.path.insert(0, str(ROOT))
  from dockgrasp_mjx.evaluation import tables

  if "parameter" in spec:
    return tables.robustness_table(data["rows"], data["defaults"], spec["parameter"]).rstrip("\n")
  return tables.robustness_tables(data["rows"], data["defaults"]).rstrip("\n")


KINDS = {"comparison": comparison, "ablation": ablation, "motion": motion, "robustness": robustness}


def render(name: str) -> str:
  """The markdown table of one TABLES entry."""
  spec = TABLES[name]
  return KINDS[spec["kind"]](spec)


# Pages whose blocks another script owns (same markers, other names): left alone here.
OTHER_GENERATORS = {"docs/benchmarks.md": "benchmarks/make_tables.py"}


def pages() -> list[Path]:
  """README.md and docs/*.md, less the pages of OTHER_GENERATORS."""
  found = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
  return [page for page in found if page.relative_to(ROOT).as_posix() not in OTHER_GENERATORS]


def main() -> int:
  parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
  parser.add_argument("--check", action="store_true", help="only report out-of-date blocks")
  args = parser.parse_args()
  stale, unknown, used, cache = [], [], set(), {}

  def replace(match: re.Match, page: Path) -> str:
    name = match["name"]
    if name not in TABLES:
      unknown.append(f"{page.relative_to(ROOT)}: {name}")
      return match[0]
    used.add(name)
    if name not in cache:
      cache[name] = render(name)
    body = f"\n{cache[name]}\n\n"
    if match["body"] != body:
      stale.append(f"{page.relative_to(ROOT)}: {name}")
    return match["open"] + body + match["close"]

  for page in pages():
    text = page.read_text()
    new = BLOCK.sub(lambda m, page=page: replace(m, page), text)
    if new != text and not args.check:
      page.write_text(new)
  for name in sorted(set(TABLES) - used):
    print(f"warning: table {name} is in TABLES but on no page", file=sys.stderr)
  for item in unknown:
    print(f"unknown table (not in TABLES): {item}", file=sys.stderr)
  verb = "out of date" if args.check else "rewritten"
  for item in stale:
    print(f"{verb}: {item}")
  return 1 if unknown or (args.check and stale) else 0


if __name__ == "__main__":
  sys.exit(main())
