"""Shaker test of the grip (the shaker rig: shaker_rig.py), C MuJoCo on the CPU.

  1. the static grip of the shipped pads and contacts: pad normal forces, the servo torque over the lever
     arm, the fingers' inertia coefficient k, the Coulomb bounds;
  2. heave sweeps (rigid arm) at several frequencies: the cube's displacement from the unshaken
     hold against the amplitude, and the amplitudes at which it moves 5 mm and is lost;
  3. the same measures for variants of the gripper-cube contact parameters;
  4. the arm on its own servos at sea-like amplitudes: heave, and roll / pitch about the calm
     hull's axes.

Writes rig.json and rig.png into --out.

  dockgrasp study shaker --out docs/data/shaker
"""

from __future__ import annotations

import argparse
import json
import math
import os
import pathlib
import sys
import time
from typing import TYPE_CHECKING

import numpy as np

from dockgrasp_mjx import xla_flags
from dockgrasp_mjx.studies import report

if TYPE_CHECKING:
  from dockgrasp_mjx.studies import shaker_rig as rig

FREQS_HZ = (0.2, 1.0, 5.0)
SWEEP_MS2 = (2, 5, 10, 20, 50, 100, 150, 175, 200, 225, 250)
SEA_HZ = 0.4  # the hull's motion at spectral sea state 2 (docs/waves_and_currents.md)
SEA_HEAVE_MS2 = (1.0, 2.0, 5.0)
SEA_ANGLE_DEG = (2.0, 5.0, 10.0)
CUBE_MASS_KG = 1.0
FINGERS = ("finger_left", "finger_right")


def variants() -> dict:
  """The gripper-cube contact variants of part 3, by name (shaker_rig.ContactParams)."""
  from dockgrasp_mjx.studies import shaker_rig as rig

  return {
    "shipped (elliptic, solimp 0.95/0.995/0.3 mm, friction rows damped 350 /s)": (
      rig.ContactParams()
    ),
    "before 0.11 (pyramidal, solimp 0.95/0.99/1 mm)": rig.ContactParams(
      cone="pyramidal", solimp=(0.95, 0.99, 0.001, 0.5, 2.0), solreffriction=(0.0, 0.0)
    ),
    "elliptic, solimp 0.95/0.99/1 mm": rig.ContactParams(
      solimp=(0.95, 0.99, 0.001, 0.5, 2.0), solreffriction=(0.0, 0.0)
    ),
    "elliptic, solimp 0.95/0.995/0.3 mm (no friction-row damping)": rig.ContactParams(
      solreffriction=(0.0, 0.0)
    ),
    "elliptic, solimp 0.95/0.995/0.1 mm": rig.ContactParams(
      solimp=(0.95, 0.995, 1e-4, 0.5, 2.0), solreffriction=(0.0, 0.0)
    ),
    "elliptic, solimp 0.99/0.995/0.3 mm": rig.ContactParams(
      solimp=(0.99, 0.995, 3e-4, 0.5, 2.0), solreffriction=(0.0, 0.0)
    ),
    "noslip_iterations 10": rig.ContactParams(noslip_iterations=10),
  }


def _finite(x: float):
  return None if not math.isfinite(x) else round(float(x), 2)


def grip_record(g: rig.Grip) -> dict:
  from dockgrasp_mjx.studies import shaker_rig as rig

  b = rig.coulomb_slip_accel(g, CUBE_MASS_KG)
  b1 = rig.coulomb_slip_accel(g, CUBE_MASS_KG, mu=g.friction)
  return {
    "normal_n": g.normal_n.round(2).tolist(),
    "tangential_n": g.tangential_n.round(3).tolist(),
    "contacts_per_pad": g.contacts.astype(int).tolist(),
    "finger_torque_nm": g.finger_torque_nm.round(3).tolist(),
    "lever_m": g.lever_m.round(5).tolist(),
    "normal_from_torque_n": (np.abs(g.finger_torque_nm) / g.lever_m).round(2).tolist(),
    "friction": g.friction,
    "mu_eff_pyramid": round(g.mu_eff, 4),
    "k_n_per_ms2": round(g.opening_n_per_ms2, 4),
    "bound_mu_eff_ms2": {k: _finite(v) for k, v in b.items()},
    "bound_mu_ms2": {k: _finite(v) for k, v in b1.items()},
  }


def sweep(sh, d0, freq_hz: float) -> dict:
  from dockgrasp_mjx.studies import shaker_rig as rig

  ref = rig.reference(sh, d0, freq_hz)
  rows = []
  for a in SWEEP_MS2:
    r = rig.shake(sh, d0, a, freq_hz, ref=ref)
    rows.append(
      {
        "accel_ms2": a,
        "peak_grasp_accel_ms2": round(r.peak_grasp_accel, 2),
        "slip_mm": round(min(r.slip_m, 1.0) * 1e3, 3),
        "net_slip_mm": round(float(np.clip(r.net_slip_m, -1.0, 1.0)) * 1e3, 3),
        "dropped": r.dropped,
        "min_normal_n": round(r.min_normal_n, 1),
      }
    )
  return {
    "freq_hz": freq_hz,
    "rows": rows,
    "slip_5mm_ms2": _finite(rig.slip_accel(sh, d0, freq_hz, hi=400.0)),
    "drop_ms2": _finite(rig.slip_accel(sh, d0, freq_hz, rig.DROP_M, hi=400.0)),
  }


def variant(s, cp: rig.ContactParams) -> dict:
  from dockgrasp_mjx.studies import shaker_rig as rig

  sh = rig.build(s, contact=cp)
  d0 = rig.hold(sh, s)
  g = rig.grip(sh, d0)
  if g.contacts.min() == 0:
    return {"contact": cp.label(), "held": False}
  ref = rig.reference(sh, d0, 1.0, cycles=5.0)
  out = {
    "contact": cp.label(),
    "held": True,
    "grip": grip_record(g),
    "static_creep_mm_s": round((ref[-1, 0] - ref[0, 0]) / 5.0 * 1e3, 3),
  }
  for f in (0.2, 1.0, 5.0):
    key = f"{f:g}hz"
    out[f"slip_at_10ms2_{key}_mm"] = round(rig.shake(sh, d0, 10.0, f).slip_m * 1e3, 3)
    out[f"slip_5mm_{key}_ms2"] = _finite(rig.slip_accel(sh, d0, f, hi=400.0, tol=4.0))
    out[f"drop_{key}_ms2"] = _finite(rig.slip_accel(sh, d0, f, rig.DROP_M, hi=400.0, tol=4.0))
  return out


def sea(s) -> list[dict]:
  from dockgrasp_mjx.studies import shaker_rig as rig

  rows = []
  w2 = (2.0 * math.pi * SEA_HZ) ** 2
  for motion in rig.MOTIONS:
    sh = rig.build(s, motion=motion, rigid_arm=False)
    d0 = rig.hold(sh, s)
    ref = rig.reference(sh, d0, SEA_HZ, cycles=2.0)
    if motion == "heave":
      amps = [(a, None) for a in SEA_HEAVE_MS2]
    else:  # angle amplitude th: tangential acceleration th w^2 lever at the grasp centre
      amps = [(math.radians(th) * w2 * sh.lever_m, th) for th in SEA_ANGLE_DEG]
    for a, th in amps:
      r = rig.shake(sh, d0, a, SEA_HZ, cycles=2.0, ref=ref)
      rows.append(
        {
          "motion": motion,
          "angle_deg": th,
          "accel_ms2": round(a, 3),
          "peak_grasp_accel_ms2": round(r.peak_grasp_accel, 3),
          "slip_mm": round(min(r.slip_m, 1.0) * 1e3, 3),
          "net_slip_mm": round(float(np.clip(r.net_slip_m, -1.0, 1.0)) * 1e3, 3),
          "dropped": r.dropped,
        }
      )
  return rows


def plot(result: dict, path: pathlib.Path) -> None:
  import matplotlib  # noqa: PLC0415

  from dockgrasp_mjx.studies import shaker_rig as rig

  matplotlib.use("Agg")
  import matplotlib.pyplot as plt  # noqa: PLC0415

  fig, ax = plt.subplots(figsize=(7.5, 4.5))
  for sw in result["heave"]:
    a = [r["accel_ms2"] for r in sw["rows"]]
    y = [max(r["slip_mm"], 1e-3) for r in sw["rows"]]
    (line,) = ax.plot(a, y, "o-", label=f"heave {sw['freq_hz']:g} Hz")
    drops = [(x, v) for x, v, r in zip(a, y, sw["rows"]) if r["dropped"]]
    if drops:
      ax.plot(*zip(*drops), "x", ms=10, color=line.get_color())
  b = result["grip"]
  ax.axvline(b["bound_mu_ms2"]["bound"], color="k", ls="--", label="Coulomb bound, mu = 1")
  ax.axvline(
    b["bound_mu_eff_ms2"]["bound"],
    color="k",
    ls=":",
    label=f"Coulomb bound, pyramid mu_eff = {b['mu_eff_pyramid']:.2f}",
  )
  ax.axvline(b["bound_mu_ms2"]["naive"], color="grey", ls="-.", label="naive 2 mu N / m - g")
  ax.axhline(rig.SLIP_M * 1e3, color="r", lw=0.8, label="5 mm")
  ax.set_xscale("log")
  ax.set_yscale("log")
  ax.set_xlabel("amplitude of the base's vertical acceleration (m/s^2)")
  ax.set_ylabel("cube displacement from the unshaken hold (mm)")
  ax.set_title("Shaker, static scene, rigid arm, shipped contacts (x = cube lost)")
  ax.legend(fontsize=8, loc="upper left")
  ax.grid(True, which="both", alpha=0.3)
  fig.tight_layout()
  fig.savefig(path, dpi=120)
  plt.close(fig)


def main(argv: list[str] | None = None) -> int:
  argv = sys.argv[1:] if argv is None else list(argv)
  p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
  p.add_argument("--out", default="docs/data/shaker", help="output folder")
  args = p.parse_args(argv)
  os.environ.setdefault("JAX_PLATFORMS", "cpu")
  xla_flags.set_cpu_flags()
  from dockgrasp_mjx.physics import scene as scene_lib
  from dockgrasp_mjx.studies import shaker_rig as rig

  out = pathlib.Path(args.out)
  out.mkdir(parents=True, exist_ok=True)
  t0 = time.perf_counter()
  s = scene_lib.load_scene("static")
  sh = rig.build(s)
  d0 = rig.hold(sh, s)
  g = rig.grip(sh, d0)
  result = {
    "benchmark": "shaker",
    "git_sha": report.git_sha(),
    "time": report.timestamp(),
    "device": {"cpu_model": report.cpu_model(), "cpu_count": report.cpu_count()},
    "versions": report.versions(),
    "timestep_s": float(sh.m.opt.timestep),
    "slip_threshold_m": rig.SLIP_M,
    "drop_threshold_m": rig.DROP_M,
    "finger_kp_nm_per_rad": float(sh.m.actuator_gainprm[sh.finger_act[0], 0]),
    "finger_forcerange_nm": sh.m.actuator_forcerange[sh.finger_act[0]].tolist(),
    "finger_angle_rad": [float(d0.qpos[sh.m.joint(j).qposadr[0]]) for j in FINGERS],
    "grip": grip_record(g),
    "heave": [sweep(sh, d0, f) for f in FREQS_HZ],
  }
  print(f"grip: {json.dumps(result['grip'])}", flush=True)
  for sw in result["heave"]:
    print(f"heave {sw['freq_hz']} Hz: 5 mm at {sw['slip_5mm_ms2']}, lost at {sw['drop_ms2']} m/s^2")
  result["variants"] = []
  for name, cp in variants().items():
    v = variant(s, cp)
    v["name"] = name
    result["variants"].append(v)
    print(json.dumps(v), flush=True)
  result["sea_servo_arm"] = sea(s)
  for r in result["sea_servo_arm"]:
    print(json.dumps(r))
  result["run_s"] = round(time.perf_counter() - t0, 1)
  (out / "shaker.json").write_text(json.dumps(result, indent=1) + "\n")
  plot(result, out / "shaker.png")
  print(f"wrote {out / 'shaker.json'} and shaker.png in {result['run_s']} s")
  return 0


if __name__ == "__main__":
  sys.exit(main())
