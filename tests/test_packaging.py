"""The wheel: built from the checkout, installed into a temporary folder and used from outside the
checkout, it holds the scenes and the default policy (package data found with importlib.resources),
and its start is quiet (no notes about mujoco-mjx's optional Warp backend)."""

from __future__ import annotations

import os
import pathlib
import subprocess
import sys
import zipfile

import pytest

from dockgrasp_mjx import resources

ROOT = pathlib.Path(__file__).resolve().parents[1]

CHECK = """
import pathlib, sys
import dockgrasp_mjx
from dockgrasp_mjx import resources
from dockgrasp_mjx.physics import scene
from dockgrasp_mjx.run import checkpoints
from dockgrasp_mjx.envs.grasp.env import ACTION_SIZE, OBS_SIZE
site = pathlib.Path(sys.argv[1]).resolve()
assert pathlib.Path(dockgrasp_mjx.__file__).resolve().is_relative_to(site), dockgrasp_mjx.__file__
assert resources.mjcf_dir().resolve().is_relative_to(site), resources.mjcf_dir()
for name in ("static", "dock"):
  s = scene.load_scene(name)
  print(name, s.m.nbody, round(s.cube_half_m, 4))
nets, params, meta = checkpoints.load_policy(resources.policy_dir(), OBS_SIZE, ACTION_SIZE)
print("policy", meta["obs_size"], meta["action_size"], resources.policy_dir().relative_to(site))
for name in resources.SHIPPED[1:]:
  checkpoints.load_policy(resources.policy_dir(name), OBS_SIZE, ACTION_SIZE)
"""


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> pathlib.Path:
  out = tmp_path_factory.mktemp("wheel")
  p = subprocess.run(
    [
      sys.executable,
      "-m",
      "pip",
      "wheel",
      str(ROOT),
      "--no-deps",
      "--no-build-isolation",
      "-q",
      "-w",
      str(out),
    ],
    capture_output=True,
    text=True,
    timeout=300,
  )
  assert p.returncode == 0, p.stderr[-3000:]
  (whl,) = out.glob("dockgrasp_mjx-*.whl")
  return whl


def test_wheel_holds_the_scenes_and_the_shipped_policies(wheel):
  names = set(zipfile.ZipFile(wheel).namelist())
  for xml in (
    "scene_static.xml",
    "scene_dock.xml",
    "oberon7.xml",
    "usv.xml",
    "usv_hull.xml",
    "cube.xml",
    "common.xml",
    "contacts.xml",
    "oberon7_actuators.xml",
  ):
    assert f"dockgrasp_mjx/assets/mjcf/{xml}" in names
  for folder in resources.SHIPPED:
    assert f"dockgrasp_mjx/policies/{folder}/policy.msgpack" in names
    assert f"dockgrasp_mjx/policies/{folder}/policy.json" in names
  # Every module of the source tree is in the wheel (a subpackage missing from pyproject's
  # packages list would be left out silently).
  pkg = ROOT / "dockgrasp_mjx"
  for py in pkg.rglob("*.py"):
    assert f"dockgrasp_mjx/{py.relative_to(pkg).as_posix()}" in names, py
  # Only the exported policies travel, not training checkpoints or metrics.
  assert not [n for n in names if "/checkpoints/" in n or n.endswith("metrics.jsonl")]
  entry = next(n for n in names if n.endswith("entry_points.txt"))
  scripts = zipfile.ZipFile(wheel).read(entry).decode()
  for script in ("dockgrasp =", "dockgrasp-train =", "dockgrasp-eval ="):
    assert script in scripts


def test_installed_wheel_loads_scenes_and_policy_from_outside_the_checkout(wheel, tmp_path):
  site = tmp_path / "site"
  p = subprocess.run(
    [sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(site), str(wheel)],
    capture_output=True,
    text=True,
    timeout=300,
  )
  assert p.returncode == 0, p.stderr[-3000:]
  env = {**os.environ, "PYTHONPATH": str(site), "JAX_PLATFORMS": "cpu"}
  run = subprocess.run(
    [sys.executable, "-c", CHECK, str(site)],
    capture_output=True,
    text=True,
    timeout=600,
    cwd=tmp_path,
    env=env,
  )
  assert run.returncode == 0, run.stderr[-3000:]
  lines = run.stdout.splitlines()
  assert lines[0].startswith("static ") and lines[1].startswith("dock ")
  assert lines[0].split()[2] == "0.05" == lines[1].split()[2]  # the cube's half edge, from cube.xml
  assert lines[2] == "policy 30 5 dockgrasp_mjx/policies/wave_sac_cpu_randomized"
  # The command line starts from the installed package.
  cli = subprocess.run(
    [sys.executable, "-m", "dockgrasp_mjx", "train", "--preset", "smoke", "--help"],
    capture_output=True,
    text=True,
    timeout=300,
    cwd=tmp_path,
    env=env,
  )
  assert cli.returncode == 0, cli.stderr[-3000:]
  assert "The defaults shown are those of --preset smoke --conditions static" in " ".join(
    cli.stdout.split()
  )
  # A quiet start: mujoco-mjx's notes about its optional Warp backend are filtered at the import.
  assert "Failed to import warp" not in run.stdout + run.stderr
  assert "Failed to import mujoco_warp" not in run.stdout + run.stderr
