"""Fixed pads against hinged pads: how the gripper's pads meet the cube, and what that does to a
contact stiff enough to hold without creeping.

The Oberon7's pads are fixed to its rotary fingers, so on a 10 cm cube (fingers at ~0.38 rad) each
meets the cube's face ~22 deg off, along one edge: 2 contact points. A passive hinge between each
fingertip and its pad (axis parallel to the finger joint, at the centre of the pad's inner face,
a weak spring to its open pose) lets the pad lie flat on the face: 4 points. For each pad model
and each gripper-cube contact ("shipped": the MJCF's; "stiff": elliptic cone, solimp 0.95 0.995
with a 0.1 mm width, cold-started solver), this writes:
  C MuJoCo static hold (the shaker's rigid-arm hold, shaker_rig.py): contact points and normal
    force per pad, the held cube's creep along the approach axis over 5 s (mm/s);
  MJX scripted grasp (static scene, `--episodes` episodes of 10 s): success at the end, the
    gripper-to-cube distance when the cube first passes 20 cm (median, mm) and at the end.

  dockgrasp study pad_hinge --episodes 32 --json docs/data/pad_hinge/pad_hinge.jsonl

The hinged model is the repository's MJCF with the pad geoms of assets/mjcf/oberon7.xml replaced
(`hinged_mjcf`), written to a temporary folder and loaded with physics/scene.mjcf_from.
"""

from __future__ import annotations

import argparse
import dataclasses
import pathlib
import shutil
import sys
import tempfile

from dockgrasp_mjx import xla_flags
from dockgrasp_mjx.studies import report

# The pad geoms of assets/mjcf/oberon7.xml (the same line on both fingertips).
PAD_GEOM = (
  '<geom name="pad_{side}" class="collision" type="box" size="0.015 0.0025 0.019" '
  'pos="0.073 0.0348 0" material="pad" group="1"/>'
)
PAD_HALF_THICKNESS_M = 0.0025
STIFF_SOLIMP = (0.95, 0.995, 1e-4)  # dmin, dmax, width (m): d reaches dmax within 0.1 mm


@dataclasses.dataclass(frozen=True)
class Hinge:
  """The passive pad hinge: spring (N m/rad), damping (N m s/rad), range (+-rad), armature
  (kg m^2; 1e-4 is unstable at the 5 ms step) and the pad body's mass (kg)."""

  stiffness: float = 0.5
  damping: float = 0.05
  range_rad: float = 0.6
  armature: float = 1e-3
  mass_kg: float = 0.02


def hinged_mjcf(out: pathlib.Path, src: pathlib.Path, hinge: Hinge = Hinge()) -> pathlib.Path:
  """A copy of the MJCF folder `src` in `out` whose pads hang on passive hinges (see the module
  docstring); ValueError if a pad geom is not the one this study knows."""
  out = pathlib.Path(out)
  shutil.copytree(src, out, dirs_exist_ok=True)
  xml = (out / "oberon7.xml").read_text()
  y_face = 0.0348 - PAD_HALF_THICKNESS_M  # the pad's inner face: the hinge axis goes through it
  for side in ("left", "right"):
    old = PAD_GEOM.format(side=side)
    if xml.count(old) != 1:
      raise ValueError(f"oberon7.xml has no single pad_{side} geom as this study expects")
    h = hinge
    new = (
      f'<body name="pad_body_{side}" pos="0.073 {y_face:.4f} 0">'
      f'<joint name="pad_hinge_{side}" type="hinge" axis="0 0 1" stiffness="{h.stiffness}" '
      f'springref="0" damping="{h.damping}" range="{-h.range_rad} {h.range_rad}" '
      f'armature="{h.armature}"/>'
      f'<inertial pos="0 {PAD_HALF_THICKNESS_M} 0" mass="{h.mass_kg}" '
      'diaginertia="1e-5 1e-5 1e-5"/>'
      f'<geom name="pad_{side}" class="collision" type="box" size="0.015 0.0025 0.019" '
      f'pos="0 {PAD_HALF_THICKNESS_M} 0" material="pad" group="1"/></body>'
    )
    xml = xml.replace(old, new)
  (out / "oberon7.xml").write_text(xml)
  return out


def contacts():
  """name -> (shaker_rig.ContactParams, config.SolverConfig, warm start) of the contacts."""
  from dockgrasp_mjx import config
  from dockgrasp_mjx.studies import shaker_rig

  stiff_imp = (*STIFF_SOLIMP, 0.5, 2.0)
  return {
    "shipped": (shaker_rig.ContactParams(), config.SolverConfig(), True),
    "stiff": (
      shaker_rig.ContactParams(cone="elliptic", solimp=stiff_imp),
      config.SolverConfig(cone="elliptic", grip_solimp=STIFF_SOLIMP, warmstart=False),
      False,
    ),
  }


def static_hold(contact: str, seconds: float = 5.0) -> dict:
  """The C MuJoCo static hold of the scenes now loaded: points, forces, creep."""
  import mujoco

  from dockgrasp_mjx.physics import scene as scene_lib
  from dockgrasp_mjx.studies import shaker_rig

  cp, _, warm = contacts()[contact]
  s = scene_lib.load_scene("static")
  sh = shaker_rig.build(s, contact=cp)
  if not warm:
    sh.m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_WARMSTART)
  d0 = shaker_rig.hold(sh, s)
  g = shaker_rig.grip(sh, d0)
  out = {
    "points_per_pad": g.contacts.tolist(),
    "pad_normal_n": g.normal_n.round(1).tolist(),
    "held": bool(g.contacts.min() > 0),
  }
  if out["held"]:
    ref = shaker_rig.reference(sh, d0, 1.0 / seconds, cycles=1.0)
    out["creep_mm_s"] = round(float(ref[-1, 0] - ref[0, 0]) / seconds * 1e3, 3)
  return out


def scripted(contact: str, episodes: int) -> dict:
  """The scripted grasp in MJX on the static scene of the scenes now loaded."""
  import jax
  import numpy as np

  from dockgrasp_mjx import config
  from dockgrasp_mjx.envs import registry

  _, solver, _ = contacts()[contact]
  base = config.EnvConfig()
  cfg = dataclasses.replace(base, sim=dataclasses.replace(base.sim, solver=solver))
  env = registry.make(cfg)
  policy = registry.of(cfg).baseline("scripted")

  def episode(key):
    def step(s, _):
      s = env.step(s, policy(None, env, s))
      return s, (s.metrics["lift_m"], s.metrics["distance"], s.metrics["success"])

    return jax.lax.scan(step, env.reset(key), None, length=cfg.horizon)[1]

  keys = jax.random.split(jax.random.PRNGKey(0), episodes)
  lift, dist, succ = map(np.asarray, jax.jit(jax.vmap(episode))(keys))
  lifted = lift.max(1) > cfg.reward.success_lift_m
  first = np.argmax(lift > cfg.reward.success_lift_m, axis=1)
  at_lift = dist[np.arange(episodes), first][lifted]
  return {
    "episodes": episodes,
    "success_end": float(succ[:, -1].mean()),
    "lifted_within": float(lifted.mean()),
    "distance_at_lift_mm_median": round(float(np.median(at_lift)) * 1e3, 2)
    if lifted.any()
    else None,
    "distance_end_mm_median": round(float(np.median(dist[:, -1])) * 1e3, 2),
  }


def main(argv: list[str] | None = None) -> int:
  p = argparse.ArgumentParser(
    prog="dockgrasp study pad_hinge", description=__doc__.split("\n\n")[0]
  )
  p.add_argument("--episodes", type=int, default=32, help="scripted MJX episodes per case")
  p.add_argument("--json", type=pathlib.Path, default=None, help="append one JSON line per case")
  p.add_argument("--no-mjx", action="store_true", help="the C MuJoCo static holds only")
  args = p.parse_args(sys.argv[1:] if argv is None else argv)
  if args.episodes < 1:
    p.error(f"--episodes must be >= 1, got {args.episodes}")
  xla_flags.set_cpu_flags()  # before jax is imported
  from dockgrasp_mjx import resources
  from dockgrasp_mjx.physics import scene as scene_lib

  rows = []
  with tempfile.TemporaryDirectory() as tmp:
    models = {
      "fixed": resources.mjcf_dir(),
      "hinged": hinged_mjcf(pathlib.Path(tmp), resources.mjcf_dir()),
    }
    for pads, path in models.items():
      with scene_lib.mjcf_from(path):
        for contact in contacts():
          row = {"pads": pads, "contact": contact, **static_hold(contact)}
          if not args.no_mjx:
            row.update(scripted(contact, args.episodes))
          rows.append(row)
  columns = [
    ("pads", "pads", "s"),
    ("contact", "contact", "s"),
    ("points", "points", "s"),
    ("creep_mm_s", "creep mm/s", ".3f"),
    ("success_end", "scripted success", ".3f"),
    ("distance_at_lift_mm_median", "at 20 cm mm", ".2f"),
    ("distance_end_mm_median", "at end mm", ".2f"),
  ]
  shown = [{**r, "points": "/".join(str(int(x)) for x in r["points_per_pad"])} for r in rows]
  print(report.format_table(shown, columns))
  if args.json is not None:
    dev = report.device_info()
    command = report.study_command("pad_hinge", sys.argv[1:] if argv is None else list(argv))
    report.finish(
      args.json, [{**report.row_head("pad_hinge", dev, command), **r} for r in rows], dev
    )
  return 0


if __name__ == "__main__":
  sys.exit(main())
