"""The held cube's static creep (C MuJoCo, the shaker's rigid-arm hold; friction_grip.py
`static_creep` at friction 1) for gripper-cube contact variants: the friction cone, the pairs'
solimp (dmin, dmax), solref and the friction rows' solreffriction. One JSON line per variant (--json appends them), and a table.

  dockgrasp study grip_contact_scan --json docs/data/grip_contact_scan.jsonl

The same variants in MJX, for the scripted grasp: `dockgrasp eval scripted --solver.cone elliptic
--solver.grip-solimp DMIN DMAX 0.001` (docs/physics_validation.md#the-contact-in-a-moving-grasp-mjx).
"""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING

from dockgrasp_mjx import xla_flags
from dockgrasp_mjx.studies import friction_grip, report

if TYPE_CHECKING:
  from dockgrasp_mjx.studies import shaker_rig

WIDTH, MID, POWER = 0.001, 0.5, 2.0  # the pairs' solimp tail (assets/mjcf/contacts.xml)
SOLIMPS = ((0.95, 0.99), (0.97, 0.995), (0.98, 0.995), (0.99, 0.995), (0.99, 0.999), (0.995, 0.999))
# solref as (stiffness, damping) given directly (negative): (-1e4, -200) is about the MJCF's
# (0.01, 1); more damping slows the friction creep, in proportion, where the hold stays stable.
SOLREFS = ((0.01, 1.0), (-10000.0, -200.0), (-10000.0, -500.0), (-10000.0, -1000.0))
# solreffriction: the friction rows alone damped directly (elliptic cone; a friction row has no
# position, so the stiffness -1e4 is unused); the normal keeps the pairs' solref 0.01.
FRICTION_DAMPING = (300.0, 400.0, 600.0)


def variants() -> list[shaker_rig.ContactParams]:
  """The contacts scanned: the shipped one, then each cone with each solimp, the elliptic cone
  with each solref and with its friction rows damped."""
  from dockgrasp_mjx.studies import shaker_rig as shaker

  out = [shaker.ContactParams()]
  for cone in ("pyramidal", "elliptic"):
    out += [shaker.ContactParams(cone=cone, solimp=(a, b, WIDTH, MID, POWER)) for a, b in SOLIMPS]
  imp = (0.95, 0.99, WIDTH, MID, POWER)
  out += [shaker.ContactParams(cone="elliptic", solimp=imp, solref=r) for r in SOLREFS[1:]]
  for a, b in ((0.95, 0.99), (0.98, 0.995)):
    out += [
      shaker.ContactParams(
        cone="elliptic", solimp=(a, b, WIDTH, MID, POWER), solreffriction=(-10000.0, -damping)
      )
      for damping in FRICTION_DAMPING
    ]
  return out


def main(argv: list[str] | None = None) -> int:
  argv = sys.argv[1:] if argv is None else list(argv)
  p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
  p.add_argument("--seconds", type=float, default=5.0, help="the hold's length, s")
  p.add_argument("--json", default=None, help="JSON-lines file appended to")
  args = p.parse_args(argv)
  xla_flags.set_cpu_flags()
  dev = {"cpu_model": report.cpu_model(), "cpu_count": report.cpu_count()}
  command = report.study_command("grip_contact_scan", argv)
  rows = []
  for cp in variants():
    r = friction_grip.static_creep(1.0, cp, seconds=args.seconds)
    rows.append({**report.row_head("grip_contact_scan", dev, command), **r})
    print(f"{cp.label():70s} " + (f"{r['creep_mm_s']:.3f} mm/s" if r["held"] else "not held"))
  if args.json:
    report.append_jsonl(args.json, rows)
  return 0


if __name__ == "__main__":
  sys.exit(main())
