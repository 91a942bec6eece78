"""Regenerates the tables of docs/benchmarks.md from the benchmark results (JSON lines).

  python benchmarks/make_tables.py           # rewrite the tables in docs/benchmarks.md
  python benchmarks/make_tables.py --check   # exit 1 if any table is out of date

A table is the block between `<!-- table:NAME -->` and `<!-- /table:NAME -->` in the document;
NAME is one of TABLES below (blocks of other names are left as they are). Every row is one JSON
line of `--results` (default benchmarks/results.jsonl) and ends with the device, the commit and
the UTC date of that line.
The lines carry what the script of their day recorded; a field an older line lacks prints as
"-" (or, for the solver options, comes from the scenes' MJCF at the line's date: MJCF_SOLVER).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import pathlib
import re
import sys
from collections.abc import Callable

REPO = pathlib.Path(__file__).resolve().parents[1]

# The scenes' solver options (assets/mjcf/common.xml): (from this commit's UTC time, Newton
# iterations, line-search iterations). For lines that do not record their own.
MJCF_SOLVER = (
  ("2026-12-14T00:00:00", 4, 8),  # ed4fcdd
  ("2026-12-15T06:21:21", 8, 8),  # df21450: 4 iterations launched tilted cubes
  ("2026-12-16T22:13:32", 8, 4),  # d00e22d: line search 8 -> 4
)
# The env's physics matrix products on GPUs: XLA's default (TF32) until ec935fa made them float32.
FLOAT32_PHYSICS_SINCE = "2026-12-14T21:17:45"


def when(r: dict) -> str:
  return r.get("time") or r.get("timestamp") or ""


def cfg(r: dict, key: str, default=None):
  return r.get("config", {}).get(key, default)


def fmt(v, spec: str = ",.0f") -> str:
  return "-" if v is None else format(v, spec)


def device(r: dict) -> str:
  d = r.get("device", {})
  model = (d.get("cpu_model") or "CPU").replace("(R)", "").replace(" Processor", "")
  if d.get("platform") == "cpu":
    load = d.get("loadavg_1min")
    cores = d.get("cpu_count")
    plural = "" if cores == 1 else "s"
    return f"CPU ({model}, {cores} core{plural}{'' if load is None else f', load {load:g}'})"
  n = d.get("device_count") or 1
  kind = d.get("device_kind", "?")
  return f"{f'{n} x ' if n > 1 else ''}{kind} ({d.get('cpu_count')}-core host)"


def commit(r: dict) -> str:
  sha = r.get("git_sha") or "unknown"
  return "not recorded" if sha == "unknown" else f"`{sha}`"


def solver(r: dict) -> str:
  it, ls = cfg(r, "iterations"), cfg(r, "ls_iterations")
  if it is None or ls is None:
    t = when(r)
    it, ls = next(((i, s) for since, i, s in reversed(MJCF_SOLVER) if t >= since), (None, None))
  return f"{it} / {ls}"


def gpu_products(r: dict) -> str:
  if r.get("device", {}).get("platform") == "cpu":
    return "-"
  p = cfg(r, "precision")
  if p is not None:
    return {"highest": "float32", "default": "TF32 (XLA default)"}.get(p, p)
  return "float32" if when(r) >= FLOAT32_PHYSICS_SINCE else "TF32 (XLA default)"


STAMP = [
  ("device", device),
  ("commit", commit),
  ("date", lambda r: when(r)[:10]),
]


@dataclasses.dataclass(frozen=True)
class Table:
  """A table of one benchmark's lines.

  Attributes:
    benchmark: the lines' `benchmark` field.
    columns: (header, cell) pairs; the device, commit and date columns follow them.
    sort: key of the rows' order (default: the file's).
    where: which lines of the benchmark are rows.
  """

  benchmark: str
  columns: list[tuple[str, Callable[[dict], str]]]
  sort: Callable[[dict], tuple] | None = None
  where: Callable[[dict], bool] = lambda r: True

  def render(self, lines: list[dict]) -> str:
    rows = [r for r in lines if r.get("benchmark") == self.benchmark and self.where(r)]
    if self.sort is not None:
      rows.sort(key=self.sort)
    if not rows:
      return f"_No `{self.benchmark}` lines in the results yet._"
    cols = [*self.columns, *STAMP]
    out = ["| " + " | ".join(h for h, _ in cols) + " |", "|" + "---|" * len(cols)]
    for r in rows:
      out.append("| " + " | ".join(str(cell(r)) for _, cell in cols) + " |")
    return "\n".join(out)


def _run_key(r: dict) -> tuple:
  """Lines of one step_breakdown call: same commit, host and config (all parts share it)."""
  return (r.get("git_sha"), r.get("device", {}).get("hostname"), json.dumps(r.get("config")))


def with_step_share(lines: list[dict]) -> list[dict]:
  """Adds `_share`: each step_breakdown part's time over its call's env_step time."""
  out, group = [], []

  def flush():
    base = next((g["ms_per_call"] for g in group if g.get("part") == "env_step"), None)
    for g in group:
      out.append({**g, "_share": None if not base else g["ms_per_call"] / base})
    group.clear()

  for r in lines:
    if r.get("benchmark") != "step_breakdown":
      flush()
      out.append(r)
      continue
    if group and _run_key(group[-1]) != _run_key(r):
      flush()
    group.append(r)
  flush()
  return out


PARTS = {
  "env_step": "`DockGraspEnv.step`",
  "sim_step": "`Sim.step` (20 substeps + hull forcing)",
  "mjx_steps": "20 x `mjx.step`",
  "forward": "20 x `mjx.forward`",
  "smooth": "20 x stages before the solver",
  "position": "20 x `mjx.fwd_position`",
  "collision": "20 x kinematics + collision",
  "control": "IK + rate limits (`control`)",
  "hull_xfrc": "20 x `Sim.hull_xfrc`",
}


def autotune(r: dict) -> str:
  if r.get("device", {}).get("platform") == "cpu":
    return "-"
  flags = cfg(r, "xla_flags")
  if flags is None:
    return "not recorded"
  m = re.search(r"--xla_gpu_autotune_level=(\d+)", flags)
  return f"level {m.group(1)}" if m else "XLA default"


def cache(r: dict) -> str:
  if not cfg(r, "compile_cache"):
    return "none"
  n = cfg(r, "compile_cache_entries_before")
  return "empty" if not n else f"{n} entr{'y' if n == 1 else 'ies'}"


def compile_parts(r: dict) -> str:
  p = r.get("cold_compile_parts")
  if not p:
    return "-"
  return f"{p['trace_s']:.1f} / {p['lower_s']:.1f} / {p['backend_compile_s']:.1f}"


def reached(r: dict) -> str:
  """`target` at `wall_s` s, `env_steps` env steps of the first in-training eval at the target."""
  hit = r.get("first_at_target")
  if hit is None:
    return f"not {cfg(r, 'target')}"
  return f"{cfg(r, 'target')} at {hit['wall_s']:,.0f} s, {hit['env_steps']:,} steps"


def static_success(r: dict) -> str:
  lo, hi = r["static_success_ci95"]
  return f"{r['static_success']:.3f} [{lo:.3f}, {hi:.3f}] ({r['static_episodes']} ep.)"


def threshold(r: dict, thr: str) -> str:
  hit = (r.get("thresholds") or {}).get(thr)
  return "-" if hit is None else f"{hit['wall_s']:.0f} s, {hit['env_steps'] / 1e6:.2f}M"


TABLES = {
  "physics": Table(
    "physics_throughput",
    [
      ("backend", lambda r: {"mjx": "MJX", "mujoco-c": "C MuJoCo"}.get(r["backend"], r["backend"])),
      ("envs", lambda r: fmt(cfg(r, "envs"))),
      ("threads", lambda r: fmt(cfg(r, "threads"))),
      (
        "XLA:CPU fusion emitters",
        lambda r: (
          cfg(r, "xla_cpu_fusion_emitters", "-")
          if r["backend"] == "mjx" and r["device"]["platform"] == "cpu"
          else "-"
        ),
      ),
      ("solver it / ls", solver),
      ("compile s", lambda r: fmt(r.get("compile_s"), ".1f")),
      ("physics steps/s", lambda r: fmt(r.get("physics_steps_per_s"))),
      ("control steps/s", lambda r: fmt(r.get("control_steps_per_s"))),
      ("forcing share", lambda r: fmt(r.get("forcing_frac"), ".0%")),
    ],
    sort=lambda r: (
      when(r)[:10],
      r.get("git_sha"),
      cfg(r, "xla_cpu_fusion_emitters") == "on",
      cfg(r, "envs"),
      r["backend"],
    ),
  ),
  "env": Table(
    "env_throughput",
    [
      ("envs", lambda r: fmt(cfg(r, "envs"))),
      ("solver it / ls", solver),
      ("GPU products", gpu_products),
      ("compile s", lambda r: fmt(r.get("compile_s"), ".1f")),
      ("control steps/s", lambda r: fmt(r.get("control_steps_per_s"))),
      ("physics steps/s", lambda r: fmt(r.get("physics_steps_per_s"))),
    ],
    sort=lambda r: (r["device"]["platform"] == "cpu", when(r)[:10], cfg(r, "envs")),
  ),
  "step_breakdown": Table(
    "step_breakdown",
    [
      ("envs", lambda r: fmt(cfg(r, "envs"))),
      ("part", lambda r: PARTS.get(r["part"], r["part"])),
      ("solver it / ls", solver),
      ("tolerance", lambda r: fmt(cfg(r, "tolerance", 1e-8), "g").replace("e-0", "e-")),
      ("GPU products", gpu_products),
      ("ms per call", lambda r: fmt(r.get("ms_per_call"), ",.1f")),
      (
        "share of the step",
        lambda r: fmt(r.get("_share"), ".1%" if (r.get("_share") or 1) < 0.1 else ".0%"),
      ),
    ],
  ),
  "train": Table(
    "train_throughput",
    [
      ("preset", lambda r: f"`{cfg(r, 'preset')}`"),
      ("envs", lambda r: fmt(cfg(r, "num_envs"))),
      ("updates / step", lambda r: fmt(cfg(r, "updates_per_step"))),
      ("batch", lambda r: fmt(cfg(r, "batch_size"))),
      ("scene", lambda r: cfg(r, "scene", "-")),
      ("solver it / ls", solver),
      ("XLA devices", lambda r: fmt(cfg(r, "devices", 1))),
      ("compile s", lambda r: fmt(r.get("compile_s"), ".1f")),
      ("env steps/s", lambda r: fmt(r.get("env_steps_per_s"))),
      ("gradient steps/s", lambda r: fmt(r.get("grad_steps_per_s"), ",.1f")),
    ],
    sort=lambda r: (r["device"]["platform"] == "cpu", when(r)[:10], cfg(r, "num_envs")),
  ),
  "eval": Table(
    "eval_throughput",
    [
      (
        "episodes",
        lambda r: (
          f"{len(cfg(r, 'sea_states'))} x {cfg(r, 'episodes_per_sea_state')} of "
          f"{cfg(r, 'seconds'):g} s"
        ),
      ),
      ("compile cache", cache),
      ("GPU autotuning", autotune),
      ("cold call s", lambda r: fmt(r.get("cold_s"), ".1f")),
      ("trace / lower / XLA compile s", compile_parts),
      ("programs", lambda r: fmt((r.get("cold_compile_parts") or {}).get("compiles"))),
      ("compiled call s", lambda r: fmt(r.get("compiled_s"), ".2f")),
      ("control steps/s compiled", lambda r: fmt(r.get("control_steps_per_s_compiled"))),
      ("repeats agree", lambda r: {True: "yes", False: "no"}.get(r.get("repeats_agree"), "-")),
    ],
    sort=lambda r: (r["device"]["platform"] == "cpu", when(r)),
  ),
  "learn": Table(
    "time_to_target",
    [
      ("preset", lambda r: f"`{cfg(r, 'preset')}`"),
      ("seed", lambda r: fmt(cfg(r, "seed"))),
      ("envs x updates / step", lambda r: f"{cfg(r, 'num_envs')} x {cfg(r, 'updates_per_step')}"),
      ("eval during training", lambda r: f"{cfg(r, 'eval_envs')} ep. every {cfg(r, 'eval_every')}"),
      ("first eval >= target", reached),
      ("env steps", lambda r: fmt(r.get("env_steps"))),
      ("gradient steps", lambda r: fmt(r.get("grad_steps"))),
      ("run wall s", lambda r: fmt(r.get("wall_s"), ",.0f")),
      ("compile s", lambda r: fmt(r.get("compile_s"), ",.0f")),
      ("eval share", lambda r: fmt((r.get("eval_s") or 0) / r["wall_s"], ".0%")),
      ("static success, 1000 ep. [95% CI]", static_success),
      ("trained at", lambda r: f"`{cfg(r, 'train_git_sha')}`"),
    ],
    sort=lambda r: (r["device"]["platform"] == "cpu", cfg(r, "preset"), when(r)[:10]),
  ),
  "brax": Table(
    "brax_sac",
    [
      ("impl", lambda r: r.get("impl", "-")),
      ("preset", lambda r: f"`{cfg(r, 'preset')}`"),
      ("envs", lambda r: fmt(cfg(r, "num_envs"))),
      ("updates / step", lambda r: fmt(cfg(r, "updates_per_step"))),
      ("env steps", lambda r: fmt(r.get("env_steps"))),
      ("wall s", lambda r: fmt(r.get("wall_s"), ",.0f")),
      ("compile s", lambda r: fmt(r.get("compile_s"), ",.0f")),
      ("to 50%", lambda r: threshold(r, "0.5")),
      ("to 80%", lambda r: threshold(r, "0.8")),
      ("to 93%", lambda r: threshold(r, "0.93")),
      ("final success", lambda r: fmt(r.get("final_success"), ".3f")),
    ],
  ),
}

BLOCK = re.compile(r"(<!-- table:([\w-]+) -->\n)(.*?)(<!-- /table:\2 -->)", re.S)


def load(path: pathlib.Path) -> list[dict]:
  lines = []
  with open(path, encoding="utf-8") as f:
    for i, line in enumerate(f, 1):
      if line.strip():
        try:
          lines.append(json.loads(line))
        except json.JSONDecodeError as e:
          raise SystemExit(f"{path}:{i}: not JSON ({e})") from None
  return with_step_share(lines)


def regenerate(doc: str, lines: list[dict]) -> tuple[str, list[str]]:
  """The document with every table block rewritten, and the names of the blocks that changed."""
  changed = []

  def block(m: re.Match) -> str:
    name = m.group(2)
    if name not in TABLES:  # another generator's block (docs/generate_tables.py): left alone
      return m.group(0)
    body = "\n" + TABLES[name].render(lines) + "\n\n"
    if body != m.group(3):
      changed.append(name)
    return m.group(1) + body + m.group(4)

  return BLOCK.sub(block, doc), changed


def main(argv: list[str] | None = None) -> int:
  p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
  p.add_argument("--results", type=pathlib.Path, default=REPO / "benchmarks" / "results.jsonl")
  p.add_argument("--doc", type=pathlib.Path, default=REPO / "docs" / "benchmarks.md")
  p.add_argument("--check", action="store_true", help="change nothing; exit 1 if out of date")
  args = p.parse_args(argv)
  doc = args.doc.read_text(encoding="utf-8")
  new, changed = regenerate(doc, load(args.results))
  if args.check:
    if changed:
      print(f"{args.doc}: out of date: {', '.join(changed)} (run benchmarks/make_tables.py)")
      return 1
    print(f"{args.doc}: tables up to date")
    return 0
  if changed:
    args.doc.write_text(new, encoding="utf-8")
  print(
    f"{args.doc}: {len(changed)} table(s) rewritten{': ' + ', '.join(changed) if changed else ''}"
  )
  return 0


if __name__ == "__main__":
  sys.exit(main())
