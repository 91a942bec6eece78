"""The benchmark tools' own logic on hand-made inputs (what they compute, how they fail)."""

import json

import pytest
from benchmark_scripts import load as _load


def test_plot_curves_draws_each_label_from_its_metrics_files(tmp_path):
  """benchmarks/plot_curves.py: LABEL=GLOB groups its files per label, names the fix for a bad
  argument, and writes the figure (rows of epochs without an evaluation are skipped)."""
  from dockgrasp_mjx.run import reporting

  plot_curves = _load("plot_curves")
  for name, succ in (("a1", [0.1, 0.5]), ("a2", [0.2, 0.9]), ("b1", [0.0, 0.3])):
    rows = [
      {"wall_s": 5.0 * (i + 1), "env_steps": 1000 * (i + 1), "eval_success": s}
      for i, s in enumerate(succ)
    ]
    rows.insert(1, {"wall_s": 7.0, "env_steps": 1500})  # an epoch without evaluation
    (tmp_path / f"{name}.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
  groups = plot_curves.parse_groups([f"A={tmp_path}/a*.jsonl", f"B={tmp_path}/b*.jsonl"])
  assert [len(v) for v in groups.values()] == [2, 1] and list(groups) == ["A", "B"]
  with pytest.raises(SystemExit, match="LABEL=GLOB"):
    plot_curves.parse_groups([f"{tmp_path}/a1.jsonl"])
  with pytest.raises(SystemExit, match="matches no file"):
    plot_curves.parse_groups([f"C={tmp_path}/none*.jsonl"])
  runs = {k: [reporting.read_metrics(f) for f in v] for k, v in groups.items()}
  out = reporting.plot_learning_curves(runs, tmp_path / "c.png", target=0.95)
  assert out.stat().st_size > 1000
  assert plot_curves.main([f"A={tmp_path}/a*.jsonl", "--out", str(tmp_path / "d.png")]) == 0
  assert (tmp_path / "d.png").stat().st_size > 1000


def test_time_to_target_reads_the_first_evaluation_at_the_target_and_the_static_row():
  ttt = _load("time_to_target")
  rows = [
    {"epoch": 1, "env_steps": 100, "grad_steps": 10, "wall_s": 5.0, "eval_success": float("nan")},
    {"epoch": 2, "env_steps": 200, "grad_steps": 20, "wall_s": 9.0, "eval_success": 0.89},
    {"epoch": 3, "env_steps": 300, "grad_steps": 30, "wall_s": 12.0, "eval_success": 0.9},
    {"epoch": 4, "env_steps": 400, "grad_steps": 40, "wall_s": 15.0, "eval_success": 0.97},
  ]
  assert ttt.first_at_target(rows, 0.9) == {
    "epoch": 3,
    "env_steps": 300,
    "grad_steps": 30,
    "wall_s": 12.0,
  }
  assert ttt.first_at_target(rows, 0.98) is None
  static = {"scene": "static", "success_rate": 0.5}
  assert ttt.static_row([{"scene": "dock"}, static]) is static
  with pytest.raises(SystemExit, match="one static row"):
    ttt.static_row([{"scene": "dock"}])
