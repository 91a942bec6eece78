"""Buoyancy convergence: the hull's RAO in regular waves for N buoyancy points per pontoon.

For each N (and the strip integral, N -> infinity) and heading (head / beam seas), the rigid hull
with the arm at home (hull_rao.py) is
  - solved in the frequency domain, linearised about the calm equilibrium, on a dense grid of
    angular frequencies covering the `spectral` model's band (sea states 1-4), and
  - simulated in regular waves of `--amplitude-m` at the periods `--periods` (a check on the
    linearisation; skip with --no-sim).
It prints, per N, the largest deviation from the strip integral over each sea state's band
(|RAO_N - RAO_strip| relative to the strip integral's largest value in the band, the worst of
heave in head and beam seas, pitch in head seas and roll in beam seas; RAOs as heave / A and
rotation / (k A)), the relative error of the heave and pitch std in a long-crested
Pierson-Moskowitz sea at each band's Hs, and the smallest N within `--tolerance` everywhere.
Writes hull_response.json and hull_response.png into `--out-dir`.

  dockgrasp study hull_response --out-dir docs/data/hull_response
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys
import time

import numpy as np

from dockgrasp_mjx import xla_flags
from dockgrasp_mjx.studies import report

HEADINGS = ("head", "beam")
RESPONSES = ("heave", "roll", "pitch")
# The responses a heading excites directly (the others only through the arm's small asymmetry).
PRIMARY = {"head": ("heave", "pitch"), "beam": ("heave", "roll")}
STRIP = "strip"


def build_parser() -> argparse.ArgumentParser:
  p = argparse.ArgumentParser(
    description=__doc__.split("\n\n")[0], formatter_class=argparse.ArgumentDefaultsHelpFormatter
  )
  p.add_argument("--points", type=int, nargs="+", default=[2, 4, 8, 16, 32, 48, 64])
  p.add_argument(
    "--periods",
    type=float,
    nargs="+",
    default=[1, 1.5, 2, 2.5, 3, 4, 5, 6, 8, 10, 12],
    help="wave periods of the time simulations, s",
  )
  p.add_argument("--sea-states", type=int, nargs="+", default=[1, 2, 3, 4])
  p.add_argument("--tolerance", type=float, default=0.05, help="relative deviation allowed")
  p.add_argument("--amplitude-m", type=float, default=0.05, help="simulated wave amplitude, m")
  p.add_argument("--settle-s", type=float, default=30.0, help="simulated time before the fit, s")
  p.add_argument("--window-s", type=float, default=20.0, help="fit window (whole periods), s")
  p.add_argument("--frequencies", type=int, default=600, help="points of the dense linear grid")
  p.add_argument("--long-period-s", type=float, default=100.0, help="period of the long-wave limit")
  p.add_argument("--no-sim", action="store_true", help="linear model only")
  p.add_argument("--out-dir", default="docs/data/hull_response")
  return p


def label(n: int | None) -> str:
  return STRIP if n is None else str(n)


def pm_shape(omega, hs_m):
  """Pierson-Moskowitz spectral shape (arbitrary scale) at significant height hs_m."""
  from dockgrasp_mjx.physics import waves  # noqa: PLC0415

  wp = waves.pm_peak_omega(hs_m)
  return omega**-5 * np.exp(-1.25 * (wp / omega) ** 4)


def deviations(lin: dict, omega, bands: dict, sea_states) -> tuple[dict, dict]:
  """Per model label: {code: max relative RAO deviation over the band} and {code: largest
  relative error of the heave / pitch std in a long-crested PM sea (head seas)}."""
  from dockgrasp_mjx.physics import waves  # noqa: PLC0415

  ref = lin[STRIP]
  rao_dev, std_dev = {}, {}
  for name, per_heading in lin.items():
    rao_dev[name], std_dev[name] = {}, {}
    for code in sea_states:
      lo, hi = bands[code]
      m = (omega >= lo) & (omega <= hi)
      worst = 0.0
      for h in HEADINGS:
        for r in PRIMARY[h]:
          a, b = per_heading[h]["normalized"][r][m], ref[h]["normalized"][r][m]
          worst = max(worst, float(np.max(np.abs(a - b)) / np.max(b)))
      rao_dev[name][code] = worst
      s = waves.SEA_STATES[code]
      weight = pm_shape(omega, 0.5 * (s.height_min_m + s.height_max_m)) * np.gradient(omega) * m
      # heave / A and pitch / A = (pitch / (k A)) k: the ratio of stds needs no k.
      errs = [
        np.sqrt(np.sum(per_heading["head"]["normalized"][r] ** 2 * weight * scale))
        / np.sqrt(np.sum(ref["head"]["normalized"][r] ** 2 * weight * scale))
        - 1.0
        for r, scale in (("heave", 1.0), ("pitch", (omega**2 / waves.G) ** 2))
      ]
      std_dev[name][code] = float(max(abs(e) for e in errs))
  return rao_dev, std_dev


def plot(path, lin, sim, omega, bands, periods):
  import matplotlib  # noqa: PLC0415

  matplotlib.use("Agg")
  import matplotlib.pyplot as plt  # noqa: PLC0415

  fig, axes = plt.subplots(2, 3, figsize=(13, 7), sharex=True)
  period = 2 * np.pi / omega
  lo = min(b[0] for b in bands.values())
  hi = max(b[1] for b in bands.values())
  colors = plt.cm.viridis(np.linspace(0, 0.9, len(lin) - 1))
  styles = {
    name: {"color": c, "lw": 1.2} for name, c in zip([k for k in lin if k != STRIP], colors)
  }
  styles[STRIP] = {"color": "k", "lw": 2.0, "ls": "--"}
  for i, h in enumerate(HEADINGS):
    for j, r in enumerate(RESPONSES):
      ax = axes[i, j]
      ax.axvspan(2 * np.pi / hi, 2 * np.pi / lo, color="0.92", zorder=0)
      for name, per in lin.items():
        ax.plot(period, per[h]["normalized"][r], label=f"N = {name}", **styles[name])
        if sim and name in sim:
          ax.plot(periods, sim[name][h]["normalized"][r], "o", ms=3, color=styles[name]["color"])
      ax.set_xscale("log")
      ax.set_yscale("log")
      ax.set_ylim(1e-3, 30)
      unit = "heave / A" if r == "heave" else f"{r} / (k A)"
      ax.set_title(f"{r}, {h} seas")
      ax.set_ylabel(unit)
      ax.grid(True, which="both", alpha=0.3)
      if i == 1:
        ax.set_xlabel("wave period (s)")
  axes[0, 0].legend(fontsize=7, ncol=2)
  fig.suptitle(
    "Hull RAO per buoyancy points per pontoon (lines: linearised; dots: simulated; "
    "grey: spectral band, sea states 1-4)",
    fontsize=10,
  )
  fig.tight_layout()
  fig.savefig(path, dpi=110)
  plt.close(fig)


def main(argv: list[str] | None = None) -> int:
  argv = sys.argv[1:] if argv is None else list(argv)
  args = build_parser().parse_args(argv)
  xla_flags.set_cpu_flags()
  from dockgrasp_mjx import config  # noqa: PLC0415
  from dockgrasp_mjx.physics import sim as sim_lib  # noqa: PLC0415
  from dockgrasp_mjx.studies import hull_rao as hr  # noqa: PLC0415

  t_start = time.time()
  body = hr.rigid_hull()
  p = sim_lib.hull_params(config.HullConfig())
  models = [*args.points, None]
  heading = {"head": hr.HEAD, "beam": hr.BEAM}
  bands = {c: hr.spectral_band(c) for c in args.sea_states}
  lo = min(b[0] for b in bands.values())
  hi = max(b[1] for b in bands.values())
  omega = np.geomspace(
    min(lo, 2 * np.pi / 14) * 0.9, max(hi, 2 * np.pi / 0.3) * 1.1, args.frequencies
  )
  periods = np.asarray(args.periods, np.float64)

  def pack(rao):  # the dimensionless RAOs: heave / A, roll and pitch / (k A)
    return {"normalized": rao.normalized()}

  lin, sim, long_wave = {}, {}, {}
  for n in models:
    name = label(n)
    lin[name] = {h: pack(hr.linear_rao(body, p, n, omega, b)) for h, b in heading.items()}
    w_long = 2 * np.pi / args.long_period_s
    long_wave[name] = {
      h: {k: float(v[0]) for k, v in hr.linear_rao(body, p, n, w_long, b).normalized().items()}
      for h, b in heading.items()
    }
    if not args.no_sim:
      sim[name] = {
        h: pack(
          hr.simulated_rao(body, p, n, periods, b, args.amplitude_m, args.settle_s, args.window_s)
        )
        for h, b in heading.items()
      }
    report.eprint(f"N = {name}: done at {time.time() - t_start:.0f} s")

  rao_dev, std_dev = deviations(lin, omega, bands, args.sea_states)
  passing = [n for n in args.points if max(rao_dev[label(n)].values()) <= args.tolerance]
  # The smallest N from which every larger studied N passes too.
  recommended = None
  for n in sorted(args.points):
    if all(m in passing for m in args.points if m >= n):
      recommended = n
      break
  sim_vs_lin = {}
  for name, per in sim.items():
    n = None if name == STRIP else int(name)
    diffs = []
    for h in HEADINGS:
      at = hr.linear_rao(body, p, n, 2 * np.pi / periods, heading[h]).normalized()
      diffs += [np.max(np.abs(per[h]["normalized"][r] - at[r])) for r in PRIMARY[h]]
    sim_vs_lin[name] = float(max(diffs))

  rows = []
  for name in lin:
    row = {"N": name}
    for c in args.sea_states:
      row[f"rao_{c}"] = rao_dev[name][c]
      row[f"std_{c}"] = std_dev[name][c]
    row["sim_vs_linear"] = sim_vs_lin.get(name)
    rows.append(row)
  cols = [("N", "N", "s")]
  cols += [(f"rao_{c}", f"RAO dev SS{c}", ".3f") for c in args.sea_states]
  cols += [(f"std_{c}", f"std err SS{c}", ".3f") for c in args.sea_states]
  cols += [("sim_vs_linear", "sim - linear", ".3f")]
  print(report.format_table(rows, cols))
  for c in args.sea_states:
    b = bands[c]
    print(
      f"spectral sea state {c}: band {b[0]:.2f}-{b[1]:.2f} rad/s "
      f"(periods {2 * np.pi / b[1]:.2f}-{2 * np.pi / b[0]:.2f} s)"
    )
  print(f"long-wave limit (T = {args.long_period_s:g} s), strip: {long_wave[STRIP]}")
  print(
    f"smallest N within {args.tolerance:.0%} of the strip integral over the spectral band "
    f"(sea states {', '.join(map(str, args.sea_states))}): {recommended}"
  )

  def tolist(x):
    if isinstance(x, dict):
      return {str(k): tolist(v) for k, v in x.items()}
    return [float(f"{v:.5g}") for v in np.ravel(x)] if np.ndim(x) else float(f"{x:.5g}")

  dev = report.device_info()
  out = pathlib.Path(args.out_dir)
  out.mkdir(parents=True, exist_ok=True)
  record = {
    **report.row_head("hull_response", dev, report.study_command("hull_response", argv)),
    "config": {
      "points": args.points,
      "periods_s": args.periods,
      "sea_states": args.sea_states,
      "tolerance": args.tolerance,
      "amplitude_m": args.amplitude_m,
      "settle_s": args.settle_s,
      "window_s": args.window_s,
      "strip_nodes": hr.STRIP_NODES,
      "long_period_s": args.long_period_s,
    },
    "body": {
      "mass_kg": body.mass_kg,
      "com_body_m": body.com_body.tolist(),
      "inertia_com_kg_m2": body.inertia_com.tolist(),
    },
    "bands_rad_s": tolist(bands),
    "omega_rad_s": tolist(omega),
    "linear": tolist(lin),
    "simulated": tolist(sim),
    "long_wave": long_wave,
    "rao_deviation": tolist(rao_dev),
    "std_deviation": tolist(std_dev),
    "sim_vs_linear": sim_vs_lin,
    "recommended_points": recommended,
    "run_s": round(time.time() - t_start, 1),
  }
  (out / "hull_response.json").write_text(json.dumps(record) + "\n")
  plot(out / "hull_response.png", lin, sim, omega, bands, periods)
  print(f"wrote {out / 'hull_response.json'} and {out / 'hull_response.png'} ({record['run_s']} s)")
  return 0


if __name__ == "__main__":
  sys.exit(main())
