"""benchmarks/with_solver_options.py: a CLI run with the scenes' MJX solver options overridden,
and the line-search cap lowered from 8 to 4 on 2026-12-16 (assets/mjcf/common.xml, docs/solver.md)."""

import subprocess
import sys
from pathlib import Path

import mujoco
import pytest

ROOT = Path(__file__).resolve().parents[1]
TOOL = ROOT / "benchmarks" / "with_solver_options.py"

PROBE = """
from dockgrasp_mjx import config
from dockgrasp_mjx.physics.sim import Sim
sim = Sim(config.SimConfig(scene="static"))
print("opt", int(sim.mx.opt.iterations), int(sim.mx.opt.ls_iterations), float(sim.mx.opt.tolerance))
"""


PAIRS_PROBE = """
from dockgrasp_mjx import config
from dockgrasp_mjx.physics.sim import Sim
sim = Sim(config.SimConfig(scene="static", scene_params=config.SceneParamsConfig(cube_friction=0.6)))
for i in range(sim.scene.m.npair):
  print("pair", sim.scene.m.pair(i).name, *sim.mx.pair_solimp[i, :2].tolist(), float(sim.mx.pair_solref[i, 0]))
"""


def _run(options, tmp_path, probe=PROBE):
  script = tmp_path / "probe.py"
  script.write_text(probe)
  return subprocess.run(
    [sys.executable, str(TOOL), options, str(script)],
    cwd=ROOT,
    capture_output=True,
    text=True,
    timeout=300,
  )


def test_the_scene_has_the_solver_caps_of_common_xml():
  m = mujoco.MjModel.from_xml_path(str(ROOT / "assets" / "mjcf" / "scene_dock.xml"))
  assert (m.opt.iterations, m.opt.ls_iterations) == (8, 4)


def test_options_reach_the_mjx_model_of_a_run(tmp_path):
  out = _run("iterations=5,ls_iterations=3,tolerance=1e-6", tmp_path)
  assert out.returncode == 0, out.stderr[-2000:]
  line = [ln for ln in out.stdout.splitlines() if ln.startswith("opt ")][-1].split()
  assert (int(line[1]), int(line[2])) == (5, 3)
  assert float(line[3]) == pytest.approx(1e-6)


def _pairs(out) -> dict[str, tuple[float, ...]]:
  assert out.returncode == 0, out.stderr[-2000:]
  rows = [ln.split() for ln in out.stdout.splitlines() if ln.startswith("pair ")]
  return {r[1]: tuple(float(x) for x in r[2:]) for r in rows}


def test_matched_pad_softness_moves_the_cube_gripper_pairs_only(tmp_path):
  """pad_softness=matched: at friction 0.6 the pad and palm pairs get friction_grip.pad_softness's
  solimp and time constant; the support pairs keep theirs."""
  from dockgrasp_mjx.studies import friction_grip

  plain = _pairs(_run("iterations=8", tmp_path, PAIRS_PROBE))
  matched = _pairs(_run("pad_softness=matched", tmp_path, PAIRS_PROBE))
  assert set(plain) == set(matched) and len(plain) == 6
  for name in plain:
    if name.endswith("_cube") and not name.startswith("cube_"):
      want = friction_grip.pad_softness(*plain[name], 1.0, 0.6)
      assert matched[name] == pytest.approx(want, rel=1e-6), name
      assert matched[name][1] < plain[name][1]  # softer
    else:
      assert matched[name] == plain[name], name


@pytest.mark.parametrize(
  "options, message",
  [
    ("ls_iterations", "NAME=VALUE"),
    ("no_such_field=3", "unknown mjOption"),
    ("pad_softness=soft", "the only value is 'matched'"),
  ],
)
def test_bad_options_name_the_fix(options, message, tmp_path):
  out = _run(options, tmp_path)
  assert out.returncode != 0 and message in out.stderr
