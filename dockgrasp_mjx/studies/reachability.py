"""Where the task stops being possible: the share of each episode in which the cube's grasp pose
and its hold pose 20 cm up are reachable by the arm (arm_reach.py).

Per condition (wave model x sea state; default spectral 0-4 and mbzirc 0-2) it records the hull
of `--episodes` dock episodes of `--seconds` with the arm held at home, then solves top-grasp IK
at every 0.1 s sample for the cube at rest at each `--cube-xy` (default the reset region's
centre) and at the hold heights `--heights` above it (default the success lift 0.20 m and the
scripted controller's lift target). Hull motion (`--hull-motion`, one or both):

  scene   the dock scene in MJX with the arm's servos holding home (evaluation/motion.py record)
  rigid   the floating body (hull + arm at home) as one rigid body under the same hull forcing
          (hydro.hull_wrench, sim.hull_params; the inertia of hull_rao.py),
          integrated at sim_dt: ~1000x cheaper on a CPU; both on the same keys see the same waves

Writes reachability.json (one record: config, provenance, one row per condition and hull motion)
and reachability.png (shares vs sea state; a spectral sea state 4 episode's heave and flags) to
`--out-dir`, and appends the rows to `--jsonl` if given.

  dockgrasp study reachability --episodes 64 --hull-motion rigid --out-dir /tmp/reach
  dockgrasp study reachability --episodes 1000 --out-dir docs/data/reachability_gpu
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import pathlib
import sys
import time

import numpy as np

from dockgrasp_mjx import config, xla_flags
from dockgrasp_mjx.studies import report

MOTIONS = ("scene", "rigid")
SAMPLE_DT = 0.1  # s, the control period: one reachability check per sample


def build_parser() -> argparse.ArgumentParser:
  p = argparse.ArgumentParser(
    description=__doc__.split("\n\n")[0], formatter_class=argparse.ArgumentDefaultsHelpFormatter
  )
  p.add_argument("--episodes", type=int, default=64, help="episodes per condition")
  p.add_argument("--seconds", type=float, default=30.0, help="episode length, s")
  p.add_argument("--spectral", type=int, nargs="*", default=[0, 1, 2, 3, 4])
  p.add_argument("--mbzirc", type=int, nargs="*", default=[0, 1, 2])
  p.add_argument(
    "--buoyancy-samples",
    type=int,
    default=config.BUOYANCY_SAMPLES["spectral"],
    help="buoyancy points per hull, spectral waves (default: the spectral model's)",
  )
  p.add_argument(
    "--mbzirc-buoyancy-samples",
    type=int,
    default=config.BUOYANCY_SAMPLES["mbzirc"],
    help="buoyancy points per hull, mbzirc (default: the mbzirc model's)",
  )
  p.add_argument("--hull-motion", nargs="+", choices=MOTIONS, default=["scene"])
  p.add_argument(
    "--cube-xy",
    nargs="+",
    default=None,
    help="cube positions 'x,y' in the task frame, m (default: the reset region's centre)",
  )
  p.add_argument(
    "--heights",
    type=float,
    nargs="+",
    default=None,
    help="hold heights above the cube's rest centre, m (default: success lift, scripted lift)",
  )
  p.add_argument("--yaw", type=float, default=0.0, help="gripper yaw of the grasp, rad")
  p.add_argument("--position-tol-m", type=float, default=0.01)
  p.add_argument("--rotation-tol-rad", type=float, default=0.1)
  p.add_argument("--iterations", type=int, default=20, help="IK iterations per seed")
  p.add_argument(
    "--speed-scales",
    type=float,
    nargs="+",
    default=[1.0, 2.0],
    help="joint velocity limit multipliers of the rate check (1: the real arm; 2: the env's)",
  )
  p.add_argument(
    "--close-s",
    type=float,
    default=None,
    help="time the grasp pose must be followed to close the fingers at 1x speed, s (default: "
    "the scripted controller's opening to its squeeze angle at the finger speed limit)",
  )
  p.add_argument("--sim-dt", type=float, default=0.005, help="physics step, s")
  p.add_argument("--seed", type=int, default=0)
  p.add_argument("--example-episode", type=int, default=0, help="episode of the time series")
  p.add_argument("--out-dir", default="/tmp/reachability")
  p.add_argument("--jsonl", default=None, help="also append the rows to this JSON-lines file")
  p.add_argument(
    "--replot",
    default=None,
    help="only redraw the figure and tables of this reachability.json into --out-dir",
  )
  return p


def rigid_record(cfg, seconds: float, envs: int, key, sample_dt: float = SAMPLE_DT):
  """motion.Record of the floating body as one rigid body (see the module docstring): the
  episodes of motion.record(cfg, seconds, envs, key) (same keys, so the same waves), from the
  calm pose at rest, semi-implicit Euler at cfg.sim_dt about the centre of mass."""
  import jax  # noqa: PLC0415
  import jax.numpy as jnp  # noqa: PLC0415

  from dockgrasp_mjx.evaluation import motion  # noqa: PLC0415
  from dockgrasp_mjx.physics import hydro, scene as scene_lib, sim as sim_lib, waves  # noqa: PLC0415
  from dockgrasp_mjx.studies import arm_reach, hull_rao  # noqa: PLC0415

  s = scene_lib.load_scene("dock")
  body = hull_rao.rigid_hull()
  hp = sim_lib.hull_params(cfg.hull)
  dt = cfg.sim_dt
  n_sub = max(1, int(round(sample_dt / dt)))
  n_steps = int(round(seconds / (n_sub * dt)))
  mass, cb = body.mass_kg, jnp.asarray(body.com_body, jnp.float32)
  i_com = jnp.asarray(body.inertia_com, jnp.float32)
  weight = jnp.array([0.0, 0.0, -mass * hp.gravity])
  qpos0 = jnp.asarray(s.home_qpos[s.hull_qpos : s.hull_qpos + 7], jnp.float32)
  p_base = jnp.asarray(arm_reach.ArmMount.from_scene(s).base_pos_hull, jnp.float32)

  def quat_mul(a, b):
    w1, v1, w2, v2 = a[0], a[1:], b[0], b[1:]
    return jnp.concatenate([jnp.stack([w1 * w2 - v1 @ v2]), w1 * v2 + w2 * v1 + jnp.cross(v1, v2)])

  def episode(k):
    wave = sim_lib.sample_waves(cfg.waves, k)

    def step(state, _):
      c, v, quat, om, t = state  # COM position, COM velocity, orientation, world angular velocity
      rot = hydro.quat_to_mat(quat)
      arm_c = rot @ cb
      qvel6 = jnp.concatenate([v - jnp.cross(om, arm_c), rot.T @ om])
      w = hydro.hull_wrench(hp, wave, jnp.concatenate([c - arm_c, quat]), qvel6, t)
      i_w = rot @ i_com @ rot.T
      v = v + dt * (w[:3] + weight) / mass
      torque = w[3:] - jnp.cross(arm_c, w[:3])
      om = om + dt * jnp.linalg.solve(i_w, torque - jnp.cross(om, i_w @ om))
      quat = quat + 0.5 * dt * quat_mul(jnp.concatenate([jnp.zeros(1), om]), quat)
      return (c + dt * v, v, quat / jnp.linalg.norm(quat), om, t + dt), None

    def sample(state, _):
      state, _ = jax.lax.scan(step, state, None, length=n_sub)
      c, _, quat, _, t = state
      rot = hydro.quat_to_mat(quat)
      hq = jnp.concatenate([c - rot @ cb, quat])
      return state, (t, waves.elevation(wave, hq[:2], t), hq, hq[:3] + rot @ p_base)

    rot0 = hydro.quat_to_mat(qpos0[3:])
    z3 = jnp.zeros(3)
    state0 = (qpos0[:3] + rot0 @ cb, z3, qpos0[3:], z3, jnp.zeros((), jnp.float32))
    _, out = jax.lax.scan(sample, state0, None, length=n_steps)
    return out

  t, eta, hq, base = jax.jit(jax.vmap(episode))(jax.random.split(key, envs))
  return motion.Record(np.asarray(t[0]), np.asarray(eta), np.asarray(hq), np.asarray(base))


def rate_stats(k: int, n: int) -> dict:
  """A rate k / n with its Wilson 95% interval."""
  from dockgrasp_mjx.evaluation import rollouts  # noqa: PLC0415

  lo, hi = rollouts.wilson_interval(int(k), int(n))
  return {"rate": round(k / n, 4), "k": int(k), "n": int(n), "ci95": [round(lo, 4), round(hi, 4)]}


def share_stats(x: np.ndarray) -> dict:
  """Mean and quartiles over episodes of a per-episode share (or duration)."""
  q = np.percentile(x, [10, 50, 90])
  r = lambda v: round(float(v), 4)
  return {"mean": r(np.mean(x)), "p10": r(q[0]), "median": r(q[1]), "p90": r(q[2])}


def ratio_p95(rate: np.ndarray, mask: np.ndarray, limits: np.ndarray) -> float | None:
  """95th percentile over the masked (episode, step) pairs of the largest joint's |rate| / limit
  (None when no step is masked)."""
  worst = np.max(np.abs(rate) / limits, axis=-1)[mask]
  return round(float(np.percentile(worst, 95)), 3) if worst.size else None


def condition_row(reach, rec, heights, xy, vmax, args) -> tuple[dict, dict]:
  """(JSON row, example time series) of one condition from its Reach (B, T, P) and Record."""
  from dockgrasp_mjx.studies import arm_reach as rl  # noqa: PLC0415

  b, t_len = rec.hull_qpos.shape[:2]
  ok = np.asarray(reach.reachable).reshape(b, t_len, len(xy), len(heights) + 1)
  q = np.asarray(reach.q).reshape(b, t_len, len(xy), len(heights) + 1, 6)
  rates = rl.joint_rates(q, SAMPLE_DT)
  positions = []
  for i, (x, y) in enumerate(xy):
    grasp = ok[:, :, i, 0]
    per_h = []
    for j, h in enumerate(heights):
      hold = ok[:, :, i, j + 1]
      s = rl.episode_summary(grasp, hold, SAMPLE_DT)
      entry = {
        "height_m": h,
        "grasp_share": share_stats(s["grasp_share"]),
        "hold_share": share_stats(s["hold_share"]),
        "longest_both_s": share_stats(s["longest_both_s"]),
        "hold_end": rate_stats(s["hold_end"].sum(), b),
        "ideal": rate_stats(s["ideal"].sum(), b),
        "grasp_ever": rate_stats(grasp.any(1).sum(), b),
        "rates": {},
      }
      for scale in args.speed_scales:
        vmax_s = np.asarray(vmax) * scale
        rate_g, rate_h = rates[:, :, i, 0], rates[:, :, i, j + 1]
        g_tr = rl.tracked(grasp, rate_g, vmax_s)
        h_tr = rl.tracked(hold, rate_h, vmax_s)
        close_steps = max(1, int(np.ceil(args.close_s / scale / SAMPLE_DT - 1e-9)))
        bound = rl.ideal_with_rates(g_tr, s["hold_end"], close_steps)
        entry["rates"][f"{scale:g}"] = {
          "close_s": round(close_steps * SAMPLE_DT, 2),
          "grasp_tracked_share": share_stats(g_tr.mean(1)),
          "hold_tracked_share": share_stats(h_tr.mean(1)),
          "ideal_tracked": rate_stats(bound.sum(), b),
          "grasp_rate_ratio_p95": ratio_p95(rate_g, rl.tracked(grasp, rate_g, np.inf), vmax_s),
          "hold_rate_ratio_p95": ratio_p95(rate_h, rl.tracked(hold, rate_h, np.inf), vmax_s),
        }
      per_h.append(entry)
    positions.append({"cube_xy_m": [x, y], "holds": per_h})
  z = rec.hull_qpos[:, :, 2]
  row = {
    "heave_std_m": round(float(np.mean(np.std(z, axis=1))), 4),
    "heave_p2p_m": round(float(np.mean(np.ptp(z, axis=1))), 4),
    "arm_base_p2p_m": round(
      float(np.mean(np.linalg.norm(np.ptp(rec.arm_base, axis=1), axis=-1))), 4
    ),
    "positions": positions,
  }
  e = min(args.example_episode, b - 1)
  example = {
    "episode": e,
    "t_s": [round(float(v), 2) for v in rec.t],
    "heave_m": [round(float(v), 4) for v in z[e] - z[e, 0]],
    "eta_m": [round(float(v), 4) for v in rec.eta[e]],
    "grasp": ok[e, :, 0, 0].astype(int).tolist(),
    "holds": {f"{h:g}": ok[e, :, 0, j + 1].astype(int).tolist() for j, h in enumerate(heights)},
  }
  return row, example


def plot(rows, examples, path: pathlib.Path, motion: str) -> None:
  import matplotlib  # noqa: PLC0415

  matplotlib.use("Agg")
  import matplotlib.pyplot as plt  # noqa: PLC0415

  fig, (ax, bx) = plt.subplots(1, 2, figsize=(12, 4.3), width_ratios=[1, 1.4])
  rows = [r for r in rows if r["hull_motion"] == motion]
  for model, marker, off in (("spectral", "o", 0.0), ("mbzirc", "s", 0.12)):
    sel = [r for r in rows if r["wave_model"] == model]
    if not sel:
      continue
    ss = np.array([r["sea_state"] for r in sel]) + off
    h0 = [r["positions"][0]["holds"][0] for r in sel]
    ls = "-" if model == "spectral" else ":"
    ax.plot(
      ss,
      [h["grasp_share"]["mean"] for h in h0],
      ls,
      marker=marker,
      c="C0",
      label=f"{model}: grasp pose reachable (share of time)",
    )
    ax.plot(
      ss,
      [h["hold_share"]["mean"] for h in h0],
      ls,
      marker=marker,
      c="C1",
      label=f"{model}: hold {h0[0]['height_m']:.2f} m reachable (share of time)",
    )
    ideal = np.array([h["ideal"]["rate"] for h in h0])
    ci = np.array([h["ideal"]["ci95"] for h in h0])
    ax.errorbar(
      ss,
      ideal,
      yerr=[ideal - ci[:, 0], ci[:, 1] - ideal],
      fmt=ls,
      marker=marker,
      c="C3",
      capsize=3,
      label=f"{model}: ideal-controller success (95% CI)",
    )
    if model == "spectral":
      for scale, c in zip(h0[0]["rates"], ("C4", "C5")):
        ax.plot(
          ss,
          [h["rates"][scale]["ideal_tracked"]["rate"] for h in h0],
          "--",
          marker=marker,
          c=c,
          label=f"{model}: bound with {scale}x joint speed limits",
        )
  ax.set_xlabel("sea state (WMO code)")
  ax.set_ylabel("share")
  ax.set_ylim(-0.03, 1.03)
  ax.set_title(f"Kinematic reachability ({motion} hull motion)")
  ax.legend(fontsize=6.5, loc="lower left")
  ax.grid(alpha=0.3)
  ex = examples.get((motion, "spectral", 4))
  if ex is not None:
    t = np.array(ex["t_s"])
    bx.plot(t, ex["heave_m"], c="k", lw=1.2, label="hull heave from rest, m")
    bx.plot(t, ex["eta_m"], c="C9", lw=0.8, alpha=0.7, label="wave elevation at hull, m")
    lo = min(min(ex["heave_m"]), min(ex["eta_m"]))
    bands = [("grasp pose", ex["grasp"], "C0")]
    bands += [(f"hold {h} m", f, c) for (h, f), c in zip(ex["holds"].items(), ("C1", "C2"))]
    for k, (name, flags, c) in enumerate(bands):
      y = lo - 0.15 * (k + 1)
      f = np.array(flags, bool)
      bx.fill_between(
        t, y - 0.05, y + 0.05, where=f, color=c, step="mid", label=f"{name} reachable"
      )
    bx.set_xlabel("time, s")
    bx.set_title(f"spectral sea state 4, episode {ex['episode']}")
    bx.legend(fontsize=7, loc="upper right", ncol=2)
    bx.grid(alpha=0.3)
  fig.tight_layout()
  fig.savefig(path, dpi=110)
  plt.close(fig)


def pct(stat: dict) -> str:
  """A rate with its Wilson 95% interval, in percent."""
  lo, hi = stat["ci95"]
  return f"{100 * stat['rate']:.0f} [{100 * lo:.0f}, {100 * hi:.0f}]"


def markdown(record: dict, motion: str) -> str:
  """The doc's tables (docs/rough_seas.md) of one hull motion, first cube position."""
  rows = [r for r in record["rows"] if r["hull_motion"] == motion]
  scales = record["config"]["speed_scales"]
  head = (
    "| waves, sea state | buoyancy points | heave p2p, m | grasp reachable, share of time "
    "(mean / p10) | hold {h} m reachable, share of time | hold {h} m reachable at 30 s, % "
    "| ideal-controller bound, % | longest window with both, s (median) | "
    + " | ".join(f"bound with {g:g}x joint speed limits, %" for g in scales)
    + " |"
  )
  out = []
  for j, h in enumerate(record["config"]["heights"]):
    out.append(f"{motion} hull motion, hold {h:.2f} m above the cube's rest centre:\n")
    out.append(head.format(h=f"{h:.2f}"))
    out.append("|" + "---|" * (8 + len(scales)))
    for r in rows:
      e = r["positions"][0]["holds"][j]
      g, hs = e["grasp_share"], e["hold_share"]
      cells = [
        f"{r['wave_model']} {r['sea_state']}",
        str(r["buoyancy_samples"]),
        f"{r['heave_p2p_m']:.2f}",
        f"{g['mean']:.3f} / {g['p10']:.2f}",
        f"{hs['mean']:.3f} / {hs['p10']:.2f}",
        pct(e["hold_end"]),
        pct(e["ideal"]),
        f"{e['longest_both_s']['median']:.1f}",
        *(pct(e["rates"][f"{g_:g}"]["ideal_tracked"]) for g_ in scales),
      ]
      out.append("| " + " | ".join(cells) + " |")
    out.append("")
  return "\n".join(out)


def write_outputs(record: dict, out: pathlib.Path) -> None:
  """reachability.json, reachability.png and reachability.md (tables) into `out`."""
  out.mkdir(parents=True, exist_ok=True)
  (out / "reachability.json").write_text(json.dumps(record, indent=1) + "\n")
  motion = record["config"]["hull_motion"][0]
  examples = {(e["hull_motion"], e["wave_model"], e["sea_state"]): e for e in record["examples"]}
  plot(record["rows"], examples, out / "reachability.png", motion)
  md = "\n".join(markdown(record, m) for m in record["config"]["hull_motion"])
  (out / "reachability.md").write_text(md)
  print(f"wrote reachability.json, .png and .md to {out}")


def main(argv: list[str] | None = None) -> int:
  argv = sys.argv[1:] if argv is None else list(argv)
  args = build_parser().parse_args(argv)
  if args.replot:
    write_outputs(json.loads(pathlib.Path(args.replot).read_text()), pathlib.Path(args.out_dir))
    return 0
  if args.episodes < 1:
    raise SystemExit("--episodes must be >= 1")
  xla_flags.set_cpu_flags()
  import jax  # noqa: PLC0415

  from dockgrasp_mjx.envs.grasp import scripted  # noqa: PLC0415
  from dockgrasp_mjx.evaluation import motion as motion_lib  # noqa: PLC0415
  from dockgrasp_mjx.physics import kinematics, scene as scene_lib  # noqa: PLC0415
  from dockgrasp_mjx.studies import arm_reach as rl  # noqa: PLC0415

  env_cfg = config.EnvConfig()
  if args.close_s is None:
    sc = scripted.ScriptedConfig()
    args.close_s = (sc.open_rad - sc.squeeze_rad) / kinematics.FINGER_VELOCITY_LIMIT
  if args.heights is None:
    args.heights = [env_cfg.reward.success_lift_m, scripted.ScriptedConfig().lift_m]
  if args.cube_xy is None:
    xy = [(float(np.mean(env_cfg.cube_region_x)), float(np.mean(env_cfg.cube_region_y)))]
  else:
    xy = [tuple(float(v) for v in c.split(",")) for c in args.cube_xy]
  mount = rl.ArmMount.from_scene(scene_lib.load_scene("dock"))
  points = rl.points_task(mount, np.array(xy), np.array([0.0, *args.heights]))
  tol = rl.Tolerances(args.position_tol_m, args.rotation_tol_rad, args.iterations)
  t0 = time.time()
  solver = rl.make_solver(mount, points, args.yaw, tol)
  conditions = [("spectral", c) for c in args.spectral] + [("mbzirc", c) for c in args.mbzirc]
  base = config.SimConfig(scene="dock")
  rows, examples = [], {}
  key0 = jax.random.PRNGKey(args.seed)
  for i, (model, code) in enumerate(conditions):
    n_b = args.buoyancy_samples if model == "spectral" else args.mbzirc_buoyancy_samples
    cfg = dataclasses.replace(
      base,
      sim_dt=args.sim_dt,
      waves=dataclasses.replace(base.waves, model=model, sea_state=code),
      hull=dataclasses.replace(base.hull, buoyancy_samples=n_b),
      randomize=config.RandomizationConfig(),
    )
    cfg.validate()
    key = jax.random.fold_in(key0, i)  # the same episodes for every hull motion
    for how in args.hull_motion:
      t1 = time.time()
      if how == "scene":
        rec = motion_lib.record(cfg, args.seconds, args.episodes, key, SAMPLE_DT)
      else:
        rec = rigid_record(cfg, args.seconds, args.episodes, key, SAMPLE_DT)
      t2 = time.time()
      reach = jax.block_until_ready(solver(rec.hull_qpos.astype(np.float32)))
      t3 = time.time()
      row, ex = condition_row(reach, rec, args.heights, xy, kinematics.ARM_VELOCITY_LIMITS, args)
      row = {
        "wave_model": model,
        "sea_state": code,
        "hull_motion": how,
        "buoyancy_samples": n_b,
        "episodes": args.episodes,
        "seconds": args.seconds,
        "motion_s": round(t2 - t1, 1),
        "ik_s": round(t3 - t2, 1),
        **row,
      }
      rows.append(row)
      examples[(how, model, code)] = ex
      h = row["positions"][0]["holds"][0]
      report.eprint(
        f"{model} {code} {how}: heave p2p {row['heave_p2p_m']:.2f} m, grasp "
        f"{h['grasp_share']['mean']:.3f}, hold {h['hold_share']['mean']:.3f}, end "
        f"{h['hold_end']['rate']:.3f}, ideal {h['ideal']['rate']:.3f} "
        f"({t2 - t1:.0f} s motion, {t3 - t2:.0f} s IK)"
      )
  table = []
  for r in rows:
    for p in r["positions"]:
      for h in p["holds"]:
        table.append(
          {
            "cond": f"{r['wave_model']} {r['sea_state']} ({r['hull_motion']})",
            "xy": "{:.2f},{:.2f}".format(*p["cube_xy_m"]),
            "h": h["height_m"],
            "grasp": h["grasp_share"]["mean"],
            "hold": h["hold_share"]["mean"],
            "end": h["hold_end"]["rate"],
            "ideal": h["ideal"]["rate"],
            "win": h["longest_both_s"]["median"],
          }
        )
  cols = [("cond", "condition", "s"), ("xy", "cube xy", "s"), ("h", "hold m", ".2f")]
  cols += [("grasp", "grasp share", ".3f"), ("hold", "hold share", ".3f")]
  cols += [("end", "hold at end", ".3f"), ("ideal", "ideal bound", ".3f")]
  cols += [("win", "median window s", ".1f")]
  print(report.format_table(table, cols))

  dev = report.device_info()
  head = report.row_head("reachability", dev, report.study_command("reachability", argv))
  record = {
    **head,
    "config": {
      **{k: v for k, v in vars(args).items() if k not in ("out_dir", "jsonl", "replot")},
      "cube_xy": [list(p) for p in xy],
      "sample_dt_s": SAMPLE_DT,
      "arm_velocity_limits_rad_s": list(kinematics.ARM_VELOCITY_LIMITS),
      "rest_z_task_m": mount.rest_z,
    },
    "total_s": round(time.time() - t0, 1),
    "rows": rows,
    "examples": [
      {"hull_motion": k[0], "wave_model": k[1], "sea_state": k[2], **v}
      for k, v in examples.items()
      if k[1:] == ("spectral", 4)
    ],
  }
  write_outputs(record, pathlib.Path(args.out_dir))
  if args.jsonl:
    report.finish(args.jsonl, [{**head, **r} for r in rows], dev)
  return 0


if __name__ == "__main__":
  raise SystemExit(main())
