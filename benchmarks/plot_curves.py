"""Learning curves of several runs in one figure: deterministic evaluation success against wall
clock (compile included) and against env steps, one colour per label.

  python benchmarks/plot_curves.py --out curves.png --target 0.95 \
      "old recipe=runs/a/member_*/metrics.jsonl" "n-step 3 + LayerNorm=runs/b/metrics.jsonl"

Each positional argument is LABEL=GLOB; every file the glob matches is one line of that colour
(a run folder or a metrics.jsonl).
"""

from __future__ import annotations

import argparse
import glob
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))


def parse_groups(specs: list[str]) -> dict[str, list[str]]:
  groups = {}
  for spec in specs:
    label, sep, pattern = spec.partition("=")
    if not sep or not label or not pattern:
      raise SystemExit(f"expected LABEL=GLOB, got {spec!r}; e.g. 'old=runs/a/metrics.jsonl'")
    files = sorted(glob.glob(pattern))
    if not files:
      raise SystemExit(f"{pattern!r} matches no file; give a metrics.jsonl or a run folder")
    groups[label] = files
  return groups


def main(argv=None) -> int:
  p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
  p.add_argument("groups", nargs="+", help="LABEL=GLOB of metrics.jsonl files or run folders")
  p.add_argument("--out", required=True, help="figure path (.png)")
  p.add_argument("--target", type=float, default=None, help="draw the target success line")
  p.add_argument("--title", default="")
  args = p.parse_args(argv)
  from dockgrasp_mjx.run import reporting

  runs = {
    label: [reporting.read_metrics(f) for f in files]
    for label, files in parse_groups(args.groups).items()
  }
  print(f"wrote {reporting.plot_learning_curves(runs, args.out, args.title, args.target)}")
  return 0


if __name__ == "__main__":
  sys.exit(main())
