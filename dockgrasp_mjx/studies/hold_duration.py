"""How long a grasp holds: success at the end of 30 / 60 / 120 s dock episodes for a policy and the
scripted baseline at mbzirc sea states 0 / 1 / 2, on the same episodes (`dockgrasp eval policy` per
length, in one process). A contact whose held cube creeps turns successes into drops as the episode
grows; one that agrees with Coulomb keeps them (docs/physics_validation.md#a-hold-that-lasts).

  dockgrasp study hold_duration --episodes 256 --out docs/data/hold_duration

Writes into --out each length's evaluation as it finishes (eval_<L>s.json, the rows of `dockgrasp
eval policy --json`; eval_<L>s.partial.json for a length cut short by Ctrl-C or SIGTERM), and at
the end, or after the lengths done when one is cut short, hold_duration.jsonl (one row per agent,
sea state and length: success, 95% interval, device, versions, commit), hold_duration.md (the
table) and hold_duration.png.
Extra arguments after `--` go to every `dockgrasp eval policy` call (e.g. `-- --checkpoint DIR`).
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys
import time

from dockgrasp_mjx.studies import report

SECONDS = (30.0, 60.0, 120.0)


def table(rows: list[dict], seconds: tuple[float, ...]) -> str:
  """Markdown: one line per agent and sea state, success [95% interval] per episode length."""
  head = "| agent | sea state | " + " | ".join(f"{s:g} s" for s in seconds) + " | longest - 30 s |"
  lines = [head, "|" + "---|" * (len(seconds) + 3)]
  keys = sorted({(r["agent"], r["sea_state"]) for r in rows}, key=lambda k: (k[0] != "policy", k))
  for agent, ss in keys:
    by_s = {r["seconds"]: r for r in rows if r["agent"] == agent and r["sea_state"] == ss}
    cells = []
    for s in seconds:
      r = by_s.get(s)
      lo, hi = r["success_ci95"] if r else (0, 0)
      cells.append(f"{r['success_rate']:.3f} [{lo:.2f}, {hi:.2f}]" if r else "")
    delta = ""
    if seconds[0] in by_s and seconds[-1] in by_s:
      d = by_s[seconds[-1]]["success_rate"] - by_s[seconds[0]]["success_rate"]
      delta = f"{100 * d:+.1f} points"
    lines.append(f"| {agent} | {ss} | " + " | ".join(cells) + f" | {delta} |")
  return "\n".join(lines) + "\n"


def plot(rows: list[dict], path: pathlib.Path) -> None:
  import matplotlib  # noqa: PLC0415

  matplotlib.use("Agg")
  import matplotlib.pyplot as plt  # noqa: PLC0415

  fig, ax = plt.subplots(figsize=(6.5, 4.0))
  for agent, ss in sorted({(r["agent"], r["sea_state"]) for r in rows}):
    rs = sorted(
      (r for r in rows if r["agent"] == agent and r["sea_state"] == ss), key=lambda r: r["seconds"]
    )
    x = [r["seconds"] for r in rs]
    y = [r["success_rate"] for r in rs]
    err = [  # >= 0: a Wilson bound at a rate of 0 or 1 can miss it by a rounding
      [max(r["success_rate"] - r["success_ci95"][0], 0.0) for r in rs],
      [max(r["success_ci95"][1] - r["success_rate"], 0.0) for r in rs],
    ]
    ax.errorbar(
      x,
      y,
      yerr=err,
      marker="o",
      capsize=3,
      ls="-" if agent == "policy" else "--",
      label=f"{agent}, mbzirc {ss}",
    )
  ax.set_xlabel("episode length (s)")
  ax.set_ylabel("success at the end")
  ax.set_xticks([r["seconds"] for r in rows])
  ax.grid(True, alpha=0.3)
  ax.legend(fontsize=8)
  fig.tight_layout()
  fig.savefig(path, dpi=120)
  plt.close(fig)


def main(argv: list[str] | None = None) -> int:
  argv = sys.argv[1:] if argv is None else list(argv)
  command = report.study_command("hold_duration", argv)
  extra = argv[argv.index("--") + 1 :] if "--" in argv else []
  argv = argv[: argv.index("--")] if "--" in argv else argv
  p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
  p.add_argument("--episodes", type=int, default=256, help="episodes per sea state and length")
  p.add_argument(
    "--seconds", type=float, nargs="+", default=list(SECONDS), help="episode lengths, s"
  )
  p.add_argument("--sea-states", type=int, nargs="+", default=[0, 1, 2])
  p.add_argument("--out", default="docs/data/hold_duration", help="output folder")
  args = p.parse_args(argv)
  out = pathlib.Path(args.out)
  out.mkdir(parents=True, exist_ok=True)
  from dockgrasp_mjx.cli import eval as eval_cli  # noqa: PLC0415 (sets XLA flags before jax)

  rows: list[dict] = []
  for s in args.seconds:
    t0 = time.perf_counter()
    js = out / f"eval_{s:g}s.json"
    cmd = ["policy", "--episodes", str(args.episodes), "--seconds", f"{s:g}", "--no-static"]
    cmd += ["--sea-states", *map(str, args.sea_states), "--json", str(js), *extra]
    code = eval_cli.main(cmd)
    if code != 0:  # the lengths done stay written; this one's partial file is eval's
      if rows:
        write_outputs(rows, out, tuple(dict.fromkeys(r["seconds"] for r in rows)))
      print(f"dockgrasp eval {' '.join(cmd)} exited {code}", file=sys.stderr)
      return code
    result = json.loads(js.read_text())
    dev = {"device": result["device"], "cpu_count": report.cpu_count()}
    for r in result["rows"]:
      rows.append(
        {
          **report.row_head("hold_duration", dev, command),
          "agent": r["agent"],
          "sea_state": r["sea_state"],
          "wave_model": r.get("wave_model"),
          "seconds": s,
          "episodes": r["episodes"],
          "success_rate": r["success_rate"],
          "success_ci95": r["success_ci95"],
          "success_within_rate": r.get("success_within_rate"),
          "policy": result["policy"],
          "solver": {k: v for k, v in r.items() if k.startswith("solver_")},
          "wall_s": round(time.perf_counter() - t0, 1),
        }
      )
  write_outputs(rows, out, tuple(args.seconds))
  print(table(rows, tuple(args.seconds)))
  return 0


def write_outputs(rows: list[dict], out: pathlib.Path, seconds: tuple[float, ...]) -> None:
  """hold_duration.jsonl (appended), .md and .png of `rows` (lengths `seconds`) into `out`."""
  report.append_jsonl(out / "hold_duration.jsonl", rows)
  (out / "hold_duration.md").write_text(table(rows, seconds))
  plot(rows, out / "hold_duration.png")


if __name__ == "__main__":
  sys.exit(main())
