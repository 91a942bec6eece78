"""Where on and around the vessel the arm can put things: its top-grasp reach maps in calm water.

The reachability tool (arm_reach.py: top-grasp IK clipped to the Oberon7's joint limits, seeded
from home and from a calm-water solve) over a task-frame grid at a few grasp-centre heights, for
gripper yaws around the circle: where a bin or a rack on the hull can go. `dockgrasp study
reach_maps OUT` writes the maps (reach_maps.json, reach_maps.md);
`reachable` asks it of given points.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys

import numpy as np

from dockgrasp_mjx import xla_flags

XS = np.round(np.arange(-0.8, 1.01, 0.1), 2)  # task x (outboard, toward the dock), m
YS = np.round(np.arange(-1.1, 1.11, 0.1), 2)  # task y (along the hull, toward its stern), m
HEIGHTS = (-0.48, -0.30, -0.18)  # grasp-centre heights in the task frame, m (a cube on the
# hull's top; in a box 0.23 m above the dock; over its 7 cm walls)
YAWS = tuple(np.linspace(-np.pi, np.pi, 8, endpoint=False))


def reachable(points: np.ndarray, yaws=YAWS) -> np.ndarray:
  """(P, Y) bool: task-frame points (P, 3) in top-grasp reach at each gripper yaw (rad), the
  hull at its calm-water pose (the dock scene's)."""
  import jax.numpy as jnp

  from dockgrasp_mjx.physics import scene as scene_lib
  from dockgrasp_mjx.studies import arm_reach

  mount = arm_reach.ArmMount.from_scene(scene_lib.load_scene("dock"))
  hull = jnp.asarray(mount.hull_qpos0, jnp.float32)[None, None]
  cols = [
    np.asarray(arm_reach.make_solver(mount, points, yaw=float(y))(hull).reachable)[0, 0]
    for y in yaws
  ]
  return np.stack(cols, axis=-1)


def reach_maps(xs=XS, ys=YS, heights=HEIGHTS) -> dict[float, np.ndarray]:
  """height -> (len(xs), len(ys)) bool: reachable at some yaw of YAWS."""
  out = {}
  for z in heights:
    pts = np.array([[x, y, z] for x in xs for y in ys])
    out[z] = reachable(pts).any(axis=-1).reshape(len(xs), len(ys))
  return out


def markdown(maps: dict[float, np.ndarray], xs=XS, ys=YS) -> str:
  lines = []
  for z, g in maps.items():
    lines.append(f"grasp centre at task z = {z:+.2f} m ('#' reachable; rows x, columns y)\n")
    lines.append("```")
    for i, x in enumerate(xs):
      lines.append(f"{x:+5.1f}  " + "".join("#" if v else "." for v in g[i]))
    lines.append("```\n")
  lines.append(f"columns: y from {ys[0]:+.1f} to {ys[-1]:+.1f} m in steps of 0.1 m")
  return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
  p = argparse.ArgumentParser(
    prog="dockgrasp study reach_maps", description=__doc__.split("\n\n")[0]
  )
  p.add_argument("out", type=pathlib.Path, help="folder for reach_maps.json and reach_maps.md")
  out = p.parse_args(sys.argv[1:] if argv is None else argv).out
  xla_flags.set_cpu_flags()  # before jax is imported
  out.mkdir(parents=True, exist_ok=True)
  maps = reach_maps()
  record = {
    "xs": XS.tolist(),
    "ys": YS.tolist(),
    "yaws_rad": [float(y) for y in YAWS],
    "maps": {f"{z:+.2f}": g.astype(int).tolist() for z, g in maps.items()},
  }
  (out / "reach_maps.json").write_text(json.dumps(record) + "\n")
  (out / "reach_maps.md").write_text(markdown(maps))
  print(f"wrote {out}/reach_maps.json, reach_maps.md")
  return 0


if __name__ == "__main__":
  raise SystemExit(main())
