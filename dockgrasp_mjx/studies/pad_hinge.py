"""Fixed, hinged and linked pads: how the gripper's pads meet the cube, and what that does to a
contact stiff enough to hold without creeping.

Rigid pads on the Oberon7's rotary fingers would meet a 10 cm cube (fingers at ~0.38 rad) ~22 deg
off its faces, along one edge: 2 contact points ("fixed", the model before 0.11). A passive hinge
between each fingertip and its pad (axis parallel to the finger joint, through the centre of the
pad's inner face, a weak spring to its open pose) lets the pad lie flat on the face: 4 points
("hinged"). The shipped model ("linked", assets/mjcf/oberon7.xml and oberon7_actuators.xml) ties
each pad hinge to its finger joint by a joint equality, as a parallel-jaw linkage does: the pads
stay parallel to the palm's closing plane at every opening, and a held cube cannot swivel with
the free pads. For each pad model and gripper-cube contact ("shipped": the MJCF's; "earlier": the
pyramidal cone, solimp 0.95 0.99 with a 1 mm width, warm-started solver, the contact before
0.11), this writes:
  C MuJoCo static hold (the shaker's rigid-arm hold, shaker_rig.py): contact points and normal
    force per pad, the held cube's creep along the approach axis over 5 s (mm/s);
  MJX scripted grasp (static scene, `--episodes` episodes of 10 s): success at the end, the
    gripper-to-cube distance when the cube first passes 20 cm (median, mm) and at the end.

  dockgrasp study pad_hinge --episodes 32 --json docs/data/pad_hinge/pad_hinge.jsonl

The fixed and hinged models are the shipped MJCF with its pad bodies (and the linkage) rewritten
(`variant_mjcf`), written to a temporary folder and loaded with physics/scene.mjcf_from.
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

PAD_MODELS = ("fixed", "hinged", "linked")
# The shipped pad hinge joint and the linkage lines (assets/mjcf/oberon7.xml, oberon7_actuators.xml).
HINGE_JOINT = (
  '<joint name="pad_hinge_{side}" type="hinge" axis="0 0 1" damping="0.05" armature="0.001"/>'
)
LINK = (
  '<joint name="pad_link_{side}" joint1="pad_hinge_{side}" joint2="finger_{side}" '
  'polycoef="0 1 0 0 0"/>'
)
# A rigid pad at the pose the hinged one has at hinge angle 0 (the pad's centre 2.5 mm off the
# hinge axis, which lies in its inner face).
FIXED_PAD = (
  '<geom name="pad_{side}" class="collision" type="box" size="0.015 0.0025 0.019" '
  'pos="0.073 0.0348 0" material="pad" group="1"/>'
)
EARLIER_SOLIMP = (0.95, 0.99, 1e-3)  # dmin, dmax, width (m) of the contact before 0.11


@dataclasses.dataclass(frozen=True)
class Hinge:
  """The passive pad hinge ("hinged"): spring (N m/rad), damping (N m s/rad), range (+-rad)."""

  stiffness: float = 0.5
  damping: float = 0.05
  range_rad: float = 0.6


def _pad_body(xml: str, side: str) -> tuple[int, int]:
  """(start, end) of pad_body_{side}'s element in oberon7.xml; ValueError if not one."""
  tag = f'<body name="pad_body_{side}"'
  if xml.count(tag) != 1:
    raise ValueError(f"oberon7.xml has no single pad_body_{side} as this study expects")
  start = xml.index(tag)
  return start, xml.index("</body>", start) + len("</body>")


def variant_mjcf(
  out: pathlib.Path, src: pathlib.Path, pads: str, hinge: Hinge = Hinge()
) -> pathlib.Path:
  """A copy of the MJCF folder `src` in `out` with the pad model `pads` (PAD_MODELS; see the
  module docstring); ValueError if the pads or the linkage are not the ones this study knows."""
  if pads not in PAD_MODELS:
    raise ValueError(f"pads must be one of {', '.join(PAD_MODELS)}, got {pads!r}")
  out = pathlib.Path(out)
  shutil.copytree(src, out, dirs_exist_ok=True)
  if pads == "linked":
    return out
  arm, act = (out / "oberon7.xml").read_text(), (out / "oberon7_actuators.xml").read_text()
  for side in ("left", "right"):
    link = LINK.format(side=side)
    if act.count(link) != 1:
      raise ValueError(f"oberon7_actuators.xml has no single pad_link_{side} as expected")
    act = act.replace(link, "")
    if pads == "fixed":
      a, b = _pad_body(arm, side)
      arm = arm[:a] + FIXED_PAD.format(side=side) + arm[b:]
    else:
      joint = HINGE_JOINT.format(side=side)
      if arm.count(joint) != 1:
        raise ValueError(f"oberon7.xml has no single pad_hinge_{side} joint as expected")
      h = hinge
      arm = arm.replace(
        joint,
        f'<joint name="pad_hinge_{side}" type="hinge" axis="0 0 1" stiffness="{h.stiffness}" '
        f'springref="0" damping="{h.damping}" range="{-h.range_rad} {h.range_rad}" '
        'armature="0.001"/>',
      )
  if "<joint " not in act.split("<equality>")[-1]:
    act = act.replace("<equality>", "").replace("</equality>", "")
  (out / "oberon7.xml").write_text(arm)
  (out / "oberon7_actuators.xml").write_text(act)
  return out


def contacts():
  """name -> (shaker_rig.ContactParams, config.SolverConfig, warm start) of the contacts."""
  from dockgrasp_mjx import config
  from dockgrasp_mjx.studies import shaker_rig

  return {
    "shipped": (shaker_rig.ContactParams(), config.SolverConfig(), False),
    "earlier": (
      shaker_rig.ContactParams(cone="pyramidal", solimp=(*EARLIER_SOLIMP, 0.5, 2.0)),
      config.SolverConfig(cone="pyramidal", grip_solimp=EARLIER_SOLIMP, warmstart=True),
      True,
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
  bit = int(mujoco.mjtDisableBit.mjDSBL_WARMSTART)
  sh.m.opt.disableflags = (sh.m.opt.disableflags & ~bit) | (0 if warm else bit)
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
    for pads in PAD_MODELS:
      path = variant_mjcf(pathlib.Path(tmp) / pads, resources.mjcf_dir(), pads)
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
