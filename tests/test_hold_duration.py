"""studies/hold_duration.py: the table of success at the end per episode length."""

import pathlib

import pytest

from dockgrasp_mjx.studies import hold_duration as hd


def _row(agent, ss, seconds, rate, lo, hi):
  return {
    "agent": agent,
    "sea_state": ss,
    "seconds": seconds,
    "success_rate": rate,
    "success_ci95": [lo, hi],
  }


def test_table_has_one_line_per_agent_and_sea_state_and_the_change_from_the_shortest():
  rows = [
    _row("scripted", 0, 30.0, 1.0, 0.98, 1.0),
    _row("policy", 0, 120.0, 0.95, 0.91, 0.97),
    _row("policy", 0, 30.0, 0.99, 0.97, 1.0),
    _row("scripted", 0, 120.0, 0.5, 0.44, 0.56),
  ]
  lines = hd.table(rows, (30.0, 120.0)).splitlines()
  assert lines[0] == "| agent | sea state | 30 s | 120 s | longest - 30 s |"
  assert lines[2] == "| policy | 0 | 0.990 [0.97, 1.00] | 0.950 [0.91, 0.97] | -4.0 points |"
  assert lines[3] == "| scripted | 0 | 1.000 [0.98, 1.00] | 0.500 [0.44, 0.56] | -50.0 points |"
  assert len(lines) == 4


def test_a_missing_length_leaves_its_cell_and_the_change_empty():
  line = hd.table([_row("policy", 2, 30.0, 0.9, 0.8, 0.95)], (30.0, 60.0)).splitlines()[2]
  assert line == "| policy | 2 | 0.900 [0.80, 0.95] |  |  |"


@pytest.mark.slow
def test_main_writes_the_rows_table_and_figure(tmp_path):
  out = tmp_path / "hold"
  hd.main(["--episodes", "2", "--seconds", "1", "2", "--sea-states", "0", "--out", str(out)])
  rows = [line for line in (out / "hold_duration.jsonl").read_text().splitlines() if line]
  assert len(rows) == 2 * 2  # policy and scripted at two lengths
  assert (out / "eval_1s.json").exists() and (out / "eval_2s.json").exists()
  assert (out / "hold_duration.png").stat().st_size > 0
  assert "| policy | 0 |" in (out / "hold_duration.md").read_text()


def test_plot_takes_rates_of_zero_and_one(tmp_path):
  """A Wilson bound at a rate of exactly 0 or 1 may miss it by a rounding; the plot's error bars
  are then 0, not negative (matplotlib refuses those)."""
  from dockgrasp_mjx.evaluation import rollouts
  from dockgrasp_mjx.studies import hold_duration

  rows = [
    {
      "agent": a,
      "sea_state": 0,
      "seconds": s,
      "success_rate": k / 256,
      "success_ci95": list(rollouts.wilson_interval(k, 256)),
    }
    for a, k in (("policy", 0), ("scripted", 256))
    for s in (30.0, 60.0)
  ]
  hold_duration.plot(rows, tmp_path / "h.png")
  assert (tmp_path / "h.png").stat().st_size > 1000


def test_a_length_cut_short_keeps_the_lengths_done(tmp_path, monkeypatch):
  """Ctrl-C or SIGTERM in the second length: the first one's rows, table and figure are written,
  and the study exits with the evaluation's code."""
  import json

  from dockgrasp_mjx.cli import eval as eval_cli
  from dockgrasp_mjx.signals import INTERRUPTED

  calls = []

  def fake_eval(cmd):
    calls.append(cmd)
    if len(calls) == 2:
      return INTERRUPTED
    rows = [
      {"agent": a, "sea_state": 0, "episodes": 4, "success_rate": 1.0, "success_ci95": [0.5, 1.0]}
      for a in ("policy", "scripted")
    ]
    js = cmd[cmd.index("--json") + 1]
    pathlib.Path(js).write_text(json.dumps({"rows": rows, "device": "cpu", "policy": "p"}))
    return 0

  monkeypatch.setattr(eval_cli, "main", fake_eval)
  out = tmp_path / "hold"
  code = hd.main(["--episodes", "4", "--seconds", "1", "2", "--sea-states", "0", "--out", str(out)])
  assert code == INTERRUPTED and len(calls) == 2
  rows = [line for line in (out / "hold_duration.jsonl").read_text().splitlines() if line]
  assert len(rows) == 2 and all(json.loads(r)["seconds"] == 1.0 for r in rows)
  assert "| policy | 0 | 1.000 [0.50, 1.00] |" in (out / "hold_duration.md").read_text()
