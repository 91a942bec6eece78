"""What a trial is scored by, from its in-training evaluations (pure; no optuna).

- `success`: the evaluation's success when the trial's env-step budget is spent (maximised).
- `time`: the trial's cost to its first evaluation at or above the target, in its share of the
  program's wall clock (programs.py; minimised).
- `env_steps`: the env steps to that evaluation (minimised).

A `time` / `env_steps` trial that spends its budget short of the target scores its cost
stretched by how far it fell short, cost * target / max(best success, 0.05) (the cost at which
it would have got there at the same pace): worse than a trial that reached the target at that
cost, and ordered by how close it came, which the sampler learns from. Such a projection can
undercut a costlier trial that did reach the target, so the study's result (report.best_trial)
is the best of the trials that reached it.

Pruners compare intermediate values at equal env steps in the study's direction: `success`
reports the success, the others 1 - success (lower is better there too).
"""

from __future__ import annotations

import dataclasses

OBJECTIVES = ("success", "time", "env_steps")


@dataclasses.dataclass(frozen=True)
class Objective:
  kind: str
  target: float

  def __post_init__(self):
    if self.kind not in OBJECTIVES:
      raise ValueError(f"--objective {self.kind!r}: choose one of {', '.join(OBJECTIVES)}")
    if not 0 < self.target <= 1:
      raise ValueError(f"--target {self.target}: a success rate in (0, 1], e.g. 0.95")

  @property
  def direction(self) -> str:
    return "maximize" if self.kind == "success" else "minimize"

  def intermediate(self, success: float) -> float:
    return success if self.kind == "success" else 1.0 - success

  def reached(self, success: float) -> bool:
    """Whether an evaluation ends the trial early (the target of a time objective)."""
    return self.kind != "success" and success >= self.target

  def cost(self, row: dict) -> float:
    return float(row["cost_s"] if self.kind == "time" else row["env_steps"])

  def final(self, row: dict, best_success: float) -> float:
    """The trial's value at its last evaluation `row` (best_success: its best evaluation)."""
    if self.kind == "success":
      return float(row["success"])
    if best_success >= self.target:
      return self.cost(row)
    return self.cost(row) * self.target / max(best_success, 0.05)
