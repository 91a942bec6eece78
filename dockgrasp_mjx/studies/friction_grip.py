"""Why a lower cube-gripper friction loses the scripted controller's cube (static scene, MJX).

MuJoCo's pyramidal cone (the scenes' `cone`, assets/mjcf/common.xml) regularises every edge of a
contact's friction pyramid with R = (1 - d) / d * w, where d is the solimp impedance and the
edge's inverse weight is w = 2 mu^2 (1 + mu^2) / impratio times the two bodies' inverse weights
(mujoco/mjx/_src/constraint.py; C MuJoCo the same: tests/test_friction_grip.py). The pairs'
sliding friction mu so also sets how soft the contact is: at mu = 0.6 the pad-cube edges are
4.1x stiffer than at mu = 1 (factor 0.98 against 4.0). This script runs the scripted controller
on the static scene for each (friction, impratio) and records every physics substep while the
cube is lifted: the normal force of each pad, the cube's position in the gripper frame along
the approach axis and the finger angles. It counts "releases" (substeps where one pad carries
no normal force while the other does: the pads chatter) and the cube's slip speed out of the
fingers, next to the success at the end.

  dockgrasp study friction_grip --episodes 8 --out docs/data/friction_grip_static_cpu

`--configs MU:IMPRATIO ...` picks the cases (default: the grid's frictions at the MJCF's
impratio 1, mu = 0.6 and 0.8 at the impratio that gives their edges mu = 1's weight, and mu = 1
at mu = 0.6's). An impratio override applies to every contact of the model (it is a global
option); the physics defaults are not changed.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import pathlib
import sys
import time
import types
from typing import TYPE_CHECKING

import numpy as np

from dockgrasp_mjx import config, xla_flags
from dockgrasp_mjx.studies import report

if TYPE_CHECKING:
  import jax

  from dockgrasp_mjx.studies import shaker_rig

LIFTED_M = 0.02  # a substep counts once the cube's centre is this far above its rest height, m


def pyramid_edge_weight(mu: float, impratio: float = 1.0) -> float:
  """The factor of the two bodies' inverse weights in a pyramidal contact edge's inverse weight
  (its regulariser R is (1 - d) / d times that): 2 mu^2 (1 + mu^2) / impratio."""
  return 2.0 * mu * mu * (1.0 + mu * mu) / impratio


def matching_impratio(mu: float, mu_ref: float = 1.0, impratio_ref: float = 1.0) -> float:
  """The impratio at which pyramid edges of friction mu weigh what those of mu_ref do at
  impratio_ref (equal R: the same softness, only the friction bound changed)."""
  return impratio_ref * pyramid_edge_weight(mu) / pyramid_edge_weight(mu_ref)


def pad_softness(dmin, dmax, timeconst, mu0, mu):
  """(dmin, dmax, timeconst) of a pyramidal contact pair with friction `mu` that is as soft as
  the pair (dmin, dmax, timeconst) is at friction mu0: the same regulariser R (so the same
  compliance normal to the contact) with only the friction bound changed. Each impedance d is
  moved so that (1 - d) / d times pyramid_edge_weight stays put, and the time constant by
  dmax / dmax' so that the reference acceleration's stiffness and damping (MuJoCo's
  K = 1 / (dmax tc dr)^2, B = 2 / (dmax tc)) stay put too; MuJoCo raises a time constant below
  2 timesteps to that (refsafe). Floats, NumPy or jax arrays (mu may be traced)."""
  scale = pyramid_edge_weight(mu0) / pyramid_edge_weight(mu)

  def moved(d):
    return 1.0 / (1.0 + scale * (1.0 - d) / d)

  dmax_new = moved(dmax)
  return moved(dmin), dmax_new, timeconst * dmax / dmax_new


def releases(fn: np.ndarray, lifted: np.ndarray) -> int:
  """Substeps, among the `lifted` ones, that begin a release: one pad's normal force is 0 and the
  other's positive, where the substep before had both positive. fn: (T, 2) pad normal forces, N;
  lifted: (T,) bool."""
  one = (fn > 0).sum(axis=1) == 1
  both = (fn > 0).all(axis=1)
  start = one[1:] & both[:-1] & lifted[1:]
  return int(start.sum())


def slip_speed_mm_s(x: np.ndarray, ok: np.ndarray, dt: float) -> float:
  """Mean speed (mm/s) of x (the cube's offset along the approach axis, m) over the longest run
  of consecutive `ok` substeps (+ = out of the fingers); nan when there are fewer than 2."""
  best, run_start = (0, 0), None
  for i, v in enumerate(np.append(ok, False)):
    if v and run_start is None:
      run_start = i
    elif not v and run_start is not None:
      if i - run_start > best[1] - best[0]:
        best = (run_start, i)
      run_start = None
  a, b = best
  if b - a < 2:
    return float("nan")
  return float((x[b - 1] - x[a]) / ((b - 1 - a) * dt) * 1e3)


def make_env(horizon: int):
  """The static-scene env (the MJCF's friction; `rollout` sets each case's)."""
  from dockgrasp_mjx.envs import registry

  return registry.make(dataclasses.replace(config.EnvConfig(), horizon=horizon))


def case_model(env, mu, impratio):
  """env's mjx.Model with the cube-gripper pairs' sliding friction mu (scene_params, as a run's
  --scene-params.cube-friction sets it) and the option impratio; both may be traced."""
  import jax.numpy as jnp

  from dockgrasp_mjx.physics import scene_params

  mx = env.sim.mx
  p = types.SimpleNamespace(
    support_offset_m=0.0, cube_edge_m=None, cube_mass_kg=None, cube_friction=mu
  )
  mx = scene_params.set_mjx_fields(mx, scene_params.model_fields(mx, env.sim.scene, p))
  return mx.replace(opt=mx.opt.replace(impratio=jnp.asarray(impratio, mx.opt.impratio.dtype)))


def rollout(env, keys: jax.Array, n_steps: int, mu, impratio):
  """The scripted controller on a batch with the case's model (case_model), with per-substep
  records (B, n_steps * substeps, ...): lift (m), pad normal forces (2, N), cube offset from the
  grasp centre in the gripper frame (3, m; x = the approach axis), finger angles (2, rad); and
  success per control step (B, n_steps). The substeps are stepped as Sim.step does, then env.step
  advances the state on the same model (the same physics). Trace under jit: the case's model is
  the env's Sim model while tracing."""
  import jax
  import jax.numpy as jnp
  from mujoco.mjx._src import support as mjx_support

  from dockgrasp_mjx.envs.grasp import scripted
  from dockgrasp_mjx.physics import precision

  s = env.scene
  pads = (s.geom["pad_left"], s.geom["pad_right"])
  cube = s.geom["cube"]
  ee = s.m.body("end_effector").id
  n_sub = env.cfg.n_substeps
  mx = case_model(env, mu, impratio)

  def rec(d):
    f, idx = mjx_support.contact_force_dim(mx, d, 3)
    g = d._impl.contact.geom[idx]  # pylint: disable=protected-access
    fn = []
    for p in pads:
      hit = ((g[:, 0] == p) & (g[:, 1] == cube)) | ((g[:, 1] == p) & (g[:, 0] == cube))
      fn.append(jnp.sum(jnp.where(hit, f[:, 0], 0.0)))
    r = d.xmat[ee].reshape(3, 3)
    return dict(
      lift=env.measure(d)["lift_m"],
      fn=jnp.stack(fn),
      offset=r.T @ (d.xpos[s.cube_body] - d.site_xpos[s.grasp_site]),
      fingers=d.qpos[s.finger_qpos],
    )

  @precision.physics
  def one(st):
    a = scripted.action(env, st)
    ps = st.pipeline_state
    d = ps.data.replace(ctrl=env.control(ps.data, a, ps.scene))

    def body(d, _):
      d = env.sim.substep(d, ps.wave, ps.current, mx)
      return d, rec(d)

    _, r = jax.lax.scan(body, d, None, length=n_sub)
    st = env.step(st, a)
    return st, (r, st.metrics["success"])

  base = env.sim.mx
  env.sim.mx = mx  # Sim.model (no scene ranges) steps sim.mx: the case's model in env.step
  try:
    _, (r, success) = jax.lax.scan(
      lambda st, _: jax.vmap(one)(st), jax.vmap(env.reset)(keys), None, length=n_steps
    )
  finally:
    env.sim.mx = base
  # r: (n_steps, B, n_sub, ...) -> (B, n_steps * n_sub, ...)
  r = jax.tree.map(lambda a: jnp.swapaxes(a, 0, 1).reshape(a.shape[1], -1, *a.shape[3:]), r)
  return r, jnp.swapaxes(success, 0, 1)


def summarise(r: dict, success: np.ndarray, dt: float) -> dict:
  """Per-episode and pooled measures of one case's records (numpy)."""
  eps = []
  for i in range(success.shape[0]):
    lifted = r["lift"][i] > LIFTED_M
    fn = r["fn"][i]
    held = lifted & (fn > 0).all(axis=1)
    touched = lifted & (fn > 0).any(axis=1)  # releases included: the slide out of the fingers
    f = r["fingers"][i]
    eps.append(
      dict(
        success_at_end=bool(success[i, -1] > 0.5),
        success_within=bool(success[i].max() > 0.5),
        lifted_s=round(float(lifted.sum() * dt), 3),
        releases=releases(fn, lifted),
        slip_mm_s=round(slip_speed_mm_s(r["offset"][i, :, 0], touched, dt), 3),
        finger_range_while_held_rad=round(float(np.ptp(f[held])) if held.any() else 0.0, 4),
        min_pad_normal_while_lifted_n=round(float(fn[lifted].min()) if lifted.any() else 0.0, 1),
      )
    )
  lifted_s = sum(e["lifted_s"] for e in eps)
  slips = [e["slip_mm_s"] for e in eps if np.isfinite(e["slip_mm_s"])]
  return dict(
    success_at_end=float(np.mean([e["success_at_end"] for e in eps])),
    success_within=float(np.mean([e["success_within"] for e in eps])),
    releases_per_lifted_s=round(sum(e["releases"] for e in eps) / lifted_s, 2)
    if lifted_s
    else None,
    median_slip_mm_s=round(float(np.median(slips)), 3) if slips else None,
    episodes=eps,
  )


CREEP_FRICTIONS = (0.6, 0.8, 1.0)


def creep_contacts() -> dict[str, shaker_rig.ContactParams]:
  """The contacts of the static-hold creep, by label: the shipped one and the elliptic cone with
  solimp 0.99/0.999."""
  from dockgrasp_mjx.studies import shaker_rig as shaker

  return {
    "shipped": shaker.ContactParams(),
    "elliptic + solimp 0.99/0.999": shaker.ContactParams(
      cone="elliptic", solimp=(0.99, 0.999, 0.001, 0.5, 2.0)
    ),
  }


def static_creep(mu: float, contact: shaker_rig.ContactParams, seconds: float = 5.0) -> dict:
  """The shaker's static hold (C MuJoCo, rigid arm, no base motion; shaker_rig.py) with the pad
  and palm pairs' sliding friction set to mu: pad normal forces (N) and the cube's creep along
  the approach axis (mm/s, + = out of the fingers) over `seconds`; held False when the settled
  hold has lost a pad."""
  from dockgrasp_mjx.physics import scene as scene_lib, scene_params
  from dockgrasp_mjx.studies import shaker_rig as shaker

  s = scene_lib.load_scene("static")
  sh = shaker.build(s, contact=contact)
  for name in scene_params.CUBE_GRIPPER_PAIRS:
    sh.m.pair_friction[sh.m.pair(name).id, :2] = mu
  d0 = shaker.hold(sh, s)
  g = shaker.grip(sh, d0)
  out = dict(friction=mu, contact=contact.label(), held=bool(g.contacts.min() > 0))
  if out["held"]:
    ref = shaker.reference(sh, d0, 1.0 / seconds, cycles=1.0)
    out.update(
      pad_normal_n=g.normal_n.round(1).tolist(),
      creep_mm_s=round(float(ref[-1, 0] - ref[0, 0]) / seconds * 1e3, 3),
    )
  return out


def write_trace(path: pathlib.Path, r: dict, i: int, dt: float, seconds: float = 2.0) -> None:
  """Episode i's substeps from 0.1 s before its cube is first lifted (LIFTED_M) for `seconds`, as
  CSV: time (s), lift (m), the pads' normal forces (N), the cube's offset in the gripper frame
  along the approach axis and across the pads (m), the finger angles (rad)."""
  lifted = r["lift"][i] > LIFTED_M
  a = max(int(np.argmax(lifted)) - int(round(0.1 / dt)), 0) if lifted.any() else 0
  b = min(a + int(round(seconds / dt)), len(lifted))
  rows = [
    "t_s,lift_m,fn_left_n,fn_right_n,offset_approach_m,offset_across_m,finger_left_rad,finger_right_rad"
  ]
  for k in range(a, b):
    fn, off, f = r["fn"][i, k], r["offset"][i, k], r["fingers"][i, k]
    rows.append(
      f"{(k + 1) * dt:.3f},{r['lift'][i, k]:.5f},{fn[0]:.2f},{fn[1]:.2f},{off[0]:.6f},"
      f"{off[1]:.6f},{f[0]:.5f},{f[1]:.5f}"
    )
  path.write_text("\n".join(rows) + "\n")


def parse_config(text: str) -> tuple[float, float | None]:
  mu, _, imp = text.partition(":")
  return float(mu), (float(imp) if imp else None)


DEFAULT_CONFIGS = (
  "0.6",
  "0.8",
  "1.0",
  "1.2",
  f"0.6:{matching_impratio(0.6):.4f}",
  f"0.8:{matching_impratio(0.8):.4f}",
  f"1.0:{1.0 / matching_impratio(0.6):.4f}",
)


def main(argv: list[str] | None = None) -> int:
  argv = sys.argv[1:] if argv is None else list(argv)
  ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  ap.add_argument("--configs", nargs="+", default=list(DEFAULT_CONFIGS), help="MU[:IMPRATIO]")
  ap.add_argument("--episodes", type=int, default=8)
  ap.add_argument("--steps", type=int, default=100, help="control steps (the static horizon)")
  ap.add_argument("--seed", type=int, default=0)
  ap.add_argument("--trace-episode", type=int, default=0, help="episode written as trace_*.csv")
  ap.add_argument("--no-creep", action="store_true", help="skip the static-hold creep (C MuJoCo)")
  ap.add_argument("--out", type=pathlib.Path, required=True)
  args = ap.parse_args(argv)
  xla_flags.set_cpu_flags()
  import jax
  import jax.numpy as jnp

  keys = jax.random.split(jax.random.PRNGKey(args.seed), args.episodes)
  cases = []
  t0 = time.time()
  env = make_env(args.steps)
  imp0 = float(env.sim.m.opt.impratio)  # the MJCF's (MuJoCo's default 1)
  dt = env.cfg.ctrl_dt / env.cfg.n_substeps
  run = jax.jit(lambda k, mu, imp: rollout(env, k, args.steps, mu, imp))  # one compile
  for text in args.configs:
    mu, imp = parse_config(text)
    imp_used = imp0 if imp is None else imp
    t1 = time.time()
    r, success = run(keys, jnp.float32(mu), jnp.float32(imp_used))
    r, success = jax.tree.map(np.asarray, r), np.asarray(success)
    args.out.mkdir(parents=True, exist_ok=True)
    write_trace(args.out / f"trace_mu{mu:g}_impratio{imp_used:g}.csv", r, args.trace_episode, dt)
    case = dict(
      friction=mu,
      impratio=imp_used,
      pyramid_edge_weight=round(pyramid_edge_weight(mu, imp_used), 4),
      wall_s=round(time.time() - t1, 1),
      **summarise(r, success, dt),
    )
    cases.append(case)
    print(
      f"mu {mu:g} impratio {imp_used:g} (edge weight {case['pyramid_edge_weight']:.2f}): "
      f"success {case['success_at_end']:.2f} (within {case['success_within']:.2f}), "
      f"{case['releases_per_lifted_s']} releases per lifted s, median slip "
      f"{case['median_slip_mm_s']} mm/s ({case['wall_s']:.0f} s)",
      flush=True,
    )
  creep = []
  if not args.no_creep:
    for label, cp in creep_contacts().items():
      for mu in CREEP_FRICTIONS:
        c = static_creep(mu, cp)
        creep.append(c)
        print(f"static hold, {label}, mu {mu:g}: {c}", flush=True)
  out = dict(
    command=report.study_command("friction_grip", argv),
    git=report.git_sha(),
    date=report.timestamp(),
    device=report.device_info(),
    versions=report.versions(),
    scene="static",
    episodes=args.episodes,
    control_steps=args.steps,
    lifted_threshold_m=LIFTED_M,
    cases=cases,
    static_creep=creep,
    wall_s=round(time.time() - t0, 1),
  )
  args.out.mkdir(parents=True, exist_ok=True)
  (args.out / "friction_grip.json").write_text(json.dumps(out, indent=1))
  print(f"wrote {args.out / 'friction_grip.json'}")
  return 0


if __name__ == "__main__":
  sys.exit(main())
