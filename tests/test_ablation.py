"""Ablation tables (dockgrasp_mjx/evaluation/tables.py, `dockgrasp eval table`) against hand-worked
values."""

import json
import math

import pytest

from dockgrasp_mjx.cli import eval as eval_cli
from dockgrasp_mjx.evaluation import plots, tables


def _row(agent, ss, successes, episodes=1000, **kw):
  return {
    "agent": agent,
    "scene": "dock",
    "wave_model": "mbzirc",
    "sea_state": ss,
    "current_m_s": 0.0,
    "seconds": 30.0,
    "successes": successes,
    "episodes": episodes,
    **kw,
  }


def test_group_stats_by_hand():
  # three static seeds at mbzirc 0: 888, 883, 950 of 1000 (docs/paper_reproduction.md: 0.907 +- 0.037)
  rows = [_row("seed_00", 0, 888), _row("seed_01", 0, 883), _row("seed_02", 0, 950)]
  [(label, stats)] = tables.table_rows(rows, {"static": "seed_*"})
  s = stats["static"]
  assert label == "mbzirc 0"
  assert s.rates == (0.888, 0.883, 0.950)
  assert (s.successes, s.episodes) == (2721, 3000)
  assert s.mean == pytest.approx(2.721 / 3)
  dev = [0.888 - 0.907, 0.883 - 0.907, 0.950 - 0.907]
  assert s.std == pytest.approx(math.sqrt(sum(d * d for d in dev) / 2))
  assert s.std == pytest.approx(0.0373, abs=5e-4)
  lo, hi = s.ci95
  assert (round(lo, 3), round(hi, 3)) == (0.896, 0.917)


def test_one_agent_has_no_spread_and_conditions_keep_their_order():
  rows = [
    _row("policy", 2, 958),
    _row("policy", 0, 991),
    _row("policy", 0, 20, 64, current_m_s=0.5),
  ]
  body = tables.table_rows(rows, {"shipped": "policy"})
  assert [b[0] for b in body] == ["mbzirc 2", "mbzirc 0", "mbzirc 0 + 0.5 m/s current"]
  s = body[0][1]["shipped"]
  assert s.std == 0.0 and s.mean == 0.958
  assert s.cell() == "0.958 [0.944, 0.969]"


def test_buoyancy_points_make_another_condition():
  rows = [_row("policy", 1, 72, 100), _row("policy", 1, 95, 100, buoyancy_samples=24)]
  body = tables.table_rows(rows, {"p": "policy"})
  assert [b[0] for b in body] == ["mbzirc 1", "mbzirc 1 (24 buoyancy points per hull)"]
  assert [b[1]["p"].successes for b in body] == [72, 95]


def test_a_current_s_drift_counts_only_where_there_is_a_current():
  # eval.py writes the policy's training drift even at 0 m/s (wave-trained policies: 0.5 rad)
  rows = [
    _row("a", 2, 90, 100, current_drift_rad=0.5),
    _row("b", 2, 98, 100),
    _row("a", 2, 80, 100, current_m_s=0.5, current_drift_rad=0.5),
    _row("b", 2, 70, 100, current_m_s=0.5),
  ]
  body = tables.table_rows(rows, {"a": "a", "b": "b"})
  assert [sorted(b[1]) for b in body] == [["a", "b"], ["a"], ["b"]]


def test_markdown_leaves_a_group_out_where_it_did_not_run():
  rows = [
    _row("seed_00", 3, 0, wave_model="spectral"),
    _row("member_00", 3, 10, 100, wave_model="spectral"),
    _row("seed_00", 0, 990),
  ]
  md = tables.ablation_table(rows, {"static": "seed_*", "waves": "member_*"}).splitlines()
  assert len(md) == 4
  assert md[2].startswith("| spectral 3 | 0.000 [0.000, 0.004] | 0.100 [")
  assert md[3].endswith("| - |")


def test_bad_groups_name_the_fix():
  with pytest.raises(ValueError, match="NAME=PATTERN"):
    tables.parse_groups(["static"])
  with pytest.raises(ValueError, match="no agent matches 'wave_\\*'; agents: seed_00"):
    tables.table_rows([_row("seed_00", 0, 1)], {"w": "wave_*"})
  with pytest.raises(ValueError, match="appears twice"):
    tables.table_rows([_row("seed_00", 0, 1), _row("seed_00", 0, 2)], {"s": "seed_*"})


def test_cli_table(tmp_path, capsys):
  path = tmp_path / "r.json"
  path.write_text(json.dumps({"rows": [_row("seed_00", 1, 900), _row("seed_01", 1, 800)]}))
  out = tmp_path / "t.md"
  png = tmp_path / "t.png"
  assert (
    eval_cli.table.run(eval_cli.table.Table(results=(path,), group=("s=seed_*",), md=out, plot=png))
    == 0
  )
  assert "0.850 ± 0.071 (0.900 / 0.800; pooled 1700/2000" in out.read_text()
  assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
  assert eval_cli.table.run(eval_cli.table.Table(results=(tmp_path / "none.json",))) == 2
  assert "no such file" in capsys.readouterr().err


def test_cli_table_keeps_alike_folders_of_two_files_apart(tmp_path):
  """Two files whose agents share a folder name (a wave set's seed_00 and a static set's seed_00)
  on the same condition: `eval.py table` names them by the paths the files record, and groups
  pick them by path."""

  def write(name, set_name, successes):
    rows = [_row(f"seed_0{i}", 2, s, episodes=100) for i, s in enumerate(successes)]
    pols = {f"seed_0{i}": {"path": f"policies/{set_name}/seed_0{i}"} for i in range(len(successes))}
    (tmp_path / name).write_text(json.dumps({"rows": rows, "policies": pols}))
    return tmp_path / name

  files = (write("w.json", "wave_set", [90, 80]), write("s.json", "static_set", [50, 30]))
  out = tmp_path / "t.md"
  groups = ("waves=*wave_set/seed_*", "static=*static_set/*")
  assert eval_cli.table.run(eval_cli.table.Table(results=files, group=groups, md=out)) == 0
  line = out.read_text().splitlines()[2]
  assert "pooled 170/200" in line and "pooled 80/200" in line
  # a pattern on the last folder alone takes both sets' seeds
  assert eval_cli.table.run(eval_cli.table.Table(results=files, group=("all=seed_*",), md=out)) == 0
  assert "pooled 250/400" in out.read_text()


def test_success_plots_write_pngs(tmp_path):
  """Both success figures (per sea state; per ablation condition) write PNG files."""
  rows = [{"sea_state": s, "success_rate": 0.9, "success_ci95": [0.8, 0.95]} for s in (0, 1, 2)]
  a = plots.plot_success_vs_sea_state(
    {"policy": rows}, tmp_path / "s.png", paper={0: 0.933, 1: 0.87, 2: 0.80}
  )
  body = tables.table_rows([_row("seed_00", 2, 900), _row("seed_01", 2, 800)], {"s": "seed_*"})
  b = plots.plot_ablation(body, tmp_path / "a.png", names=["s"])
  for png in (a, b):
    assert png.read_bytes()[:4] == b"\x89PNG"


def test_cli_table_prints_what_it_writes(tmp_path, capsys):
  """`eval.py table` (the shim) prints the grouped table and writes the same to --md."""
  path = tmp_path / "r.json"
  path.write_text(json.dumps({"rows": [_row("seed_00", 0, 990), _row("seed_01", 0, 970)]}))
  out = tmp_path / "t.md"
  assert eval_cli.main(["table", str(path), "--group", "s=seed_*", "--md", str(out)]) == 0
  printed = capsys.readouterr().out
  assert out.read_text() in printed and "0.980 ± 0.014" in printed
  assert eval_cli.main(["table", str(path), "--group", "s"]) == 2
  assert capsys.readouterr().err.startswith("error: --group wants NAME=PATTERN")
