"""Physics throughput of the dock (or static) scene: batched MJX against C MuJoCo.

MJX: `jit(vmap(Sim.step))` over a batch of `--envs` environments reset from split keys, home
controls, `--substeps` physics substeps per call (one control step), state donated. Compiled ahead
of time; the compile time is reported apart from the timed calls.

C MuJoCo: the same compiled model (`Sim.m`, same timestep and options) in one `MjData` per
environment, the same hull forcing (a vectorised numpy mirror of `Sim.hull_xfrc`, evaluated for a
chunk of environments before every substep), then `mj_step` per environment; chunks of
environments run on a thread pool (`mj_step` releases the GIL).

Before timing, env 0 is stepped by both backends for `--check-substeps` substeps from the same
state and waves, and the trajectories (and the numpy forcing against `Sim.hull_xfrc`) are checked
to agree, so the two backends do the same work.

  python benchmarks/physics_throughput.py --envs 1 64 512 --json benchmarks/results.jsonl

What it measures and the results so far: docs/benchmarks.md.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import copy
import math
import os
import sys
import time
import types

import _common

XLA_CPU_FLAG = "--xla_cpu_use_fusion_emitters=false"
_FLAG_NAME = "xla_cpu_use_fusion_emitters"


def build_parser() -> argparse.ArgumentParser:
  p = argparse.ArgumentParser(
    description=__doc__.split("\n\n")[0], formatter_class=argparse.ArgumentDefaultsHelpFormatter
  )
  p.add_argument(
    "--envs",
    type=int,
    nargs="+",
    default=[1, 64, 512],
    help="batch sizes (number of parallel environments)",
  )
  p.add_argument(
    "--substeps", type=int, default=20, help="physics substeps per jitted call (one control step)"
  )
  p.add_argument(
    "--steps",
    type=int,
    default=None,
    help="timed MJX calls per batch size (default: enough for about --target-s)",
  )
  p.add_argument(
    "--target-s",
    type=float,
    default=6.0,
    help="wall time aimed at per batch size and backend when the step count is automatic",
  )
  p.add_argument("--scene", choices=("dock", "static"), default="dock")
  p.add_argument("--wave-model", default="mbzirc", help="wave model (mbzirc, regular, spectral)")
  p.add_argument("--sea-state", type=int, default=2, help="WMO sea-state code")
  p.add_argument("--seed", type=int, default=0, help="PRNG seed of the resets")
  p.add_argument(
    "--cpu-mujoco",
    action=argparse.BooleanOptionalAction,
    default=True,
    help="also measure C MuJoCo (mj_step on the host CPU)",
  )
  p.add_argument(
    "--cpu-steps",
    type=int,
    default=None,
    help="timed C MuJoCo control steps per batch size (default: enough for about --target-s)",
  )
  p.add_argument(
    "--threads",
    type=int,
    default=_common.cpu_count(),
    help="C MuJoCo worker threads (default: the cores this process may use)",
  )
  p.add_argument(
    "--c-forcing",
    choices=("numpy", "jax"),
    default="numpy",
    help="C MuJoCo hull forcing: vectorised numpy mirror, or jit(vmap(Sim.hull_xfrc)) on "
    "the CPU, once per substep and thread chunk",
  )
  p.add_argument(
    "--check-substeps",
    type=int,
    default=50,
    help="substeps of the MJX-vs-C trajectory check of env 0 (0: skip)",
  )
  p.add_argument(
    "--json",
    default="benchmarks/results.jsonl",
    help="JSON-lines file to append one record per (backend, envs) to ('' : none)",
  )
  p.add_argument(
    "--pin-xla-cpu",
    choices=("auto", "on", "off"),
    default="auto",
    help="run the MJX part on one core (CPU affinity set before jax starts, so XLA:CPU "
    "makes one worker thread; C MuJoCo then gets all cores again). With jaxlib 0.10.2 "
    "on a 2-core VM, MJX calls at >= 256 envs otherwise hung in XLA:CPU. auto: on "
    "unless an accelerator plugin for jax is installed and JAX_PLATFORMS allows it",
  )
  p.add_argument(
    "--no-xla-flag",
    action="store_true",
    help=f"do not set XLA_FLAGS={XLA_CPU_FLAG} (and strip it from XLA_FLAGS): "
    "measures XLA:CPU with its fusion emitters on",
  )
  return p


def setup_xla_flags(use_flag: bool) -> None:
  """Must run before jax is imported. The flag only affects XLA:CPU; on GPU it is inert."""
  flags = os.environ.get("XLA_FLAGS", "")
  from dockgrasp_mjx import xla_flags  # noqa: PLC0415 (does not import jax)

  if use_flag and not xla_flags.cpu_flag_supported():
    return  # jaxlib >= 0.11 aborts on the unknown flag
  if use_flag:
    os.environ.setdefault("XLA_FLAGS", XLA_CPU_FLAG)
    if _FLAG_NAME not in os.environ["XLA_FLAGS"]:  # XLA_FLAGS was set, to other flags
      os.environ["XLA_FLAGS"] = f"{flags} {XLA_CPU_FLAG}".strip()
  else:
    kept = " ".join(f for f in flags.split() if _FLAG_NAME not in f)
    if kept:
      os.environ["XLA_FLAGS"] = kept
    else:
      os.environ.pop("XLA_FLAGS", None)


def _accelerator_plugin_installed() -> bool:
  platforms = os.environ.get("JAX_PLATFORMS", "").replace(" ", "")
  if platforms and set(platforms.lower().split(",")) <= {"cpu"}:
    return False
  import importlib.metadata  # noqa: PLC0415

  names = ((d.metadata["Name"] or "").lower() for d in importlib.metadata.distributions())
  return any(
    n.startswith(("jax-cuda", "jax_cuda", "jax-rocm", "jax_rocm", "libtpu")) for n in names
  )


FULL_AFFINITY = None  # the CPU set to restore for C MuJoCo when pinned


def pin_xla_cpu(mode: str) -> bool:
  """Must run before jax is imported: restricts the process to one core so that XLA:CPU's
  client, created later, sizes its thread pool to 1 (see --pin-xla-cpu)."""
  global FULL_AFFINITY
  if mode == "off" or (mode == "auto" and _accelerator_plugin_installed()):
    return False
  if not hasattr(os, "sched_setaffinity"):
    return False
  FULL_AFFINITY = os.sched_getaffinity(0)
  os.sched_setaffinity(0, {min(FULL_AFFINITY)})
  return True


def unpin() -> None:
  """Gives the calling thread (and the threads it starts later) all cores back."""
  if FULL_AFFINITY is not None:
    os.sched_setaffinity(0, FULL_AFFINITY)


ARGS = build_parser().parse_args() if __name__ == "__main__" else None
setup_xla_flags(ARGS is None or not ARGS.no_xla_flag)
PINNED = pin_xla_cpu(ARGS.pin_xla_cpu) if ARGS is not None else False

# pylint: disable=wrong-import-position
import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from dockgrasp_mjx import config  # noqa: E402
from dockgrasp_mjx.physics import hydro, scene as scene_lib, sim as sim_lib

# -------------------------------------------------------------------------------------------------
# Hull forcing for C MuJoCo.


class NumpyHullForcing:
  """Vectorised numpy float64 mirror of `Sim.hull_xfrc` (hydro.hull_wrench + gravcomp cancel).

  Called with a chunk of k environments: qpos (k, nq), qvel (k, nv), xipos (k, nbody, 3), the
  common time t, and `prepare(wave)`'s arrays; returns the hull rows of xfrc_applied, (k, 6).
  Written for few, whole-array numpy operations: at small k the per-call overhead dominates.
  """

  def __init__(self, sim: sim_lib.Sim):
    p, s, m = sim.hull, sim.scene, sim.m
    f64 = lambda x: np.asarray(x, dtype=np.float64)  # noqa: E731
    self.pts = f64(hydro.sample_points(p, xp=np))  # (P, 3) hull frame
    self.fluid_level = float(p.fluid_level_m)
    self.radius = float(p.hull_radius_m)
    self.seg = float(p.length_m) / p.n_samples * float(p.density) * float(p.gravity)
    self.drag_lin, self.drag_quad = f64(p.drag_linear), f64(p.drag_quadratic)
    self.keep_k, self.keep_c, self.target = (
      f64(p.keep_stiffness),
      f64(p.keep_damping),
      f64(p.keep_target),
    )
    cur = f64(p.current_velocity)
    self.current = np.array([cur[0], cur[1], 0.0])
    self.hq, self.hd, self.hb = s.hull_qpos, s.hull_dof, s.hull_body
    # Rotation matrix as a quadratic form of the (unit) quaternion: vec(R) = vec(q q^T) @ quat_to_rot.
    eye = np.eye(4)
    rot_of = lambda q: np.asarray(hydro.quat_to_mat(q), dtype=np.float64).reshape(9)  # noqa: E731
    lin_part = lambda q: rot_of(q) - rot_of(np.zeros(4))  # drop the constant 1 of "1 - 2(...)"  # noqa: E731
    t = np.zeros((4, 4, 9))
    for a in range(4):
      for b in range(4):
        # polarisation of the quadratic part; the diagonal of R gets w^2+x^2+y^2+z^2 (= 1) added
        t[a, b] = 0.5 * (lin_part(eye[a] + eye[b]) - lin_part(eye[a]) - lin_part(eye[b]))
    t[np.arange(4), np.arange(4)] += np.eye(3).reshape(9)
    self.quat_to_rot = t.reshape(16, 9)
    # Gravcomp cancellation: force -sum f_b; torque -sum_b (xipos_b - xipos_hull) x f_b, linear in
    # the flattened xipos: torque = -(xipos.reshape(k, 3 nbody) @ gc_torque).
    gc = np.asarray(sim.gc_bodies)
    gc_force = f64(sim.gc_force)  # (G, 3)
    self.gc_force_sum = gc_force.sum(0)
    mt = np.zeros((m.nbody, 3, 3))
    for b, f in zip(gc, gc_force):
      mt[b] += np.cross(np.eye(3), f)  # row j: e_j x f
    mt[self.hb] -= np.cross(np.eye(3), self.gc_force_sum)
    self.gc_torque = mt.reshape(3 * m.nbody, 3)

  def prepare(self, wave) -> dict:
    w = {
      k: np.asarray(getattr(wave, k), dtype=np.float64)
      for k in ("amplitude", "omega", "wavenumber", "direction", "phase", "ramp_tau_s")
    }
    w["kx"] = (w["wavenumber"] * np.cos(w["direction"]))[:, None, :]
    w["ky"] = (w["wavenumber"] * np.sin(w["direction"]))[:, None, :]
    w["amp"] = w["amplitude"][:, None, :]
    tau = w["ramp_tau_s"]  # ramp(t) = 1 - exp(-t / tau) for tau > 0, else 1
    w["ramp_on"] = (tau > 0).astype(np.float64)
    w["inv_tau"] = 1.0 / np.where(tau > 0, tau, 1.0)
    return w

  def __call__(self, qpos, qvel, xipos, t, w) -> np.ndarray:
    k = qpos.shape[0]
    q = qpos[:, self.hq : self.hq + 7]
    pos, quat = q[:, :3], q[:, 3:]
    rot = ((quat[:, :, None] * quat[:, None, :]).reshape(k, 16) @ self.quat_to_rot).reshape(k, 3, 3)
    v = qvel[:, self.hd : self.hd + 6]
    lin, ang = v[:, :3], v[:, 3:]

    # Buoyancy against the wave elevation at the sample points.
    arm = self.pts @ rot.transpose(0, 2, 1)  # (k, P, 3) world lever arms
    pts = pos[:, None, :] + arm
    arg = (
      pts[..., 0, None] * w["kx"]
      + pts[..., 1, None] * w["ky"]
      + (w["phase"] - w["omega"] * t)[:, None, :]
    )
    ramp = 1.0 - w["ramp_on"] * np.exp(-max(t, 0.0) * w["inv_tau"])
    eta = ramp[:, None] * (w["amp"] * np.cos(arg)).sum(-1)  # (k, P)
    r = self.radius
    h = np.minimum(np.maximum(self.fluid_level + eta - pts[..., 2], 0.0), r)
    rh = r - h
    fz = (r**2 * np.arccos(rh / r) - rh * np.sqrt(np.maximum(2 * r * h - h * h, 0.0))) * self.seg
    mom = (fz[:, None, :] @ arm)[:, 0]  # sum_p fz_p arm_p; torque = (mom_y, -mom_x, 0)

    # Body-frame drag relative to the current, back to the world frame.
    nu = np.concatenate([((lin - self.current)[:, None, :] @ rot)[:, 0], ang], -1)  # rot^T v
    fb = -(self.drag_lin + self.drag_quad * np.abs(nu)) * nu
    drag = rot @ fb.reshape(k, 2, 3).transpose(0, 2, 1)  # (k, 3, [force, torque])

    # Station keeping in x, y, yaw.
    dyaw = np.arctan2(rot[:, 1, 0], rot[:, 0, 0]) - self.target[2]
    yaw_err = np.arctan2(np.sin(dyaw), np.cos(dyaw))  # = angle(exp(i dyaw)), as hydro.py
    yaw_rate = (rot[:, 2, :] * ang).sum(-1)

    out = np.empty((k, 6))
    out[:, :3] = drag[..., 0]
    out[:, 3:] = drag[..., 1] - xipos.reshape(k, -1) @ self.gc_torque
    out[:, :2] -= self.keep_k[:2] * (pos[:, :2] - self.target[:2]) + self.keep_c[:2] * lin[:, :2]
    out[:, 2] += fz.sum(1)
    out[:, :3] -= self.gc_force_sum
    out[:, 3] += mom[:, 1]
    out[:, 4] -= mom[:, 0]
    out[:, 5] -= self.keep_k[2] * yaw_err + self.keep_c[2] * yaw_rate
    return out


class JaxHullForcing:
  """`Sim.hull_xfrc` itself, jit(vmap) on the CPU backend; same call signature as NumpyHullForcing."""

  def __init__(self, sim: sim_lib.Sim):
    self.cpu = jax.devices("cpu")[0]
    hb = sim.scene.hull_body
    sim = copy.copy(sim)  # host constants, so the CPU computation closes over no accelerator array
    sim.hull = jax.tree.map(np.asarray, sim.hull)

    def one(qpos, qvel, xipos, t, wave):
      d = types.SimpleNamespace(qpos=qpos, qvel=qvel, xipos=xipos, time=t)
      return sim.hull_xfrc(d, wave)[hb]

    self.fn = jax.jit(jax.vmap(one, in_axes=(0, 0, 0, None, 0)))

  def prepare(self, wave):
    return jax.device_put(wave, self.cpu)

  def __call__(self, qpos, qvel, xipos, t, w) -> np.ndarray:
    args = jax.device_put((qpos, qvel, xipos, np.float64(t)), self.cpu)
    return np.asarray(self.fn(*args, w), dtype=np.float64)


# -------------------------------------------------------------------------------------------------
# C MuJoCo batch.


class _Chunk:
  """Environments stepped in sequence by one worker; the hull forcing is vectorised over them."""

  def __init__(self, m, datas, wave, forcing, hull_body: int):
    self.m, self.datas, self.forcing = m, datas, forcing
    self.floating = forcing is not None
    self.forcing_s = 0.0  # time spent in the forcing and the state gathering for it
    self.ctrl_v = [d.ctrl for d in datas]
    if self.floating:
      self.wave = forcing.prepare(wave)
      self.qpos_v = [d.qpos for d in datas]
      self.qvel_v = [d.qvel for d in datas]
      self.xipos_v = [d.xipos for d in datas]
      self.xfrc_v = [d.xfrc_applied[hull_body] for d in datas]
      self.qpos = np.stack(self.qpos_v)
      self.qvel = np.stack(self.qvel_v)
      self.xipos = np.stack(self.xipos_v)

  def run(self, ctrl: np.ndarray, n_substeps: int) -> None:
    m, step = self.m, mujoco.mj_step
    for c in self.ctrl_v:
      c[:] = ctrl
    if not self.floating:
      for _ in range(n_substeps):
        for d in self.datas:
          step(m, d)
      return
    clock = time.perf_counter
    for _ in range(n_substeps):
      t0 = clock()
      x = self.forcing(self.qpos, self.qvel, self.xipos, self.datas[0].time, self.wave)
      self.forcing_s += clock() - t0
      for d, xf, xi in zip(self.datas, self.xfrc_v, x):
        xf[:] = xi
        step(m, d)
      t0 = clock()
      np.stack(self.qpos_v, out=self.qpos)
      np.stack(self.qvel_v, out=self.qvel)
      np.stack(self.xipos_v, out=self.xipos)
      self.forcing_s += clock() - t0


class CMujocoBatch:
  """n MjData of `sim.m` at the home state with the given waves, split into `threads` chunks."""

  def __init__(self, sim: sim_lib.Sim, wave_np, n: int, threads: int, forcing_kind: str):
    m = sim.m
    self.m = m
    self.ctrl = scene_lib.home_ctrl(sim.scene)
    self.datas = []
    for _ in range(n):
      d = mujoco.MjData(m)
      d.qpos[:] = sim.scene.home_qpos
      d.ctrl[:] = self.ctrl
      mujoco.mj_forward(m, d)
      self.datas.append(d)
    forcing = None
    if sim.scene.floating:
      forcing = NumpyHullForcing(sim) if forcing_kind == "numpy" else JaxHullForcing(sim)
    parts = [idx for idx in np.array_split(np.arange(n), max(1, min(threads, n))) if len(idx)]
    self.chunks = [
      _Chunk(
        m,
        [self.datas[i] for i in idx],
        jax.tree.map(lambda a, idx=idx: a[idx], wave_np),
        forcing,
        sim.scene.hull_body,
      )
      for idx in parts
    ]
    self.pool = (
      concurrent.futures.ThreadPoolExecutor(len(self.chunks)) if len(self.chunks) > 1 else None
    )

  def step(self, n_substeps: int) -> None:
    """One control step: home ctrl, n_substeps physics steps of every environment."""
    if self.pool is None:
      self.chunks[0].run(self.ctrl, n_substeps)
    else:
      for f in [self.pool.submit(c.run, self.ctrl, n_substeps) for c in self.chunks]:
        f.result()

  def close(self) -> None:
    if self.pool is not None:
      self.pool.shutdown()


# -------------------------------------------------------------------------------------------------
# Measurements.


def _auto_steps(call, target_s: float, minimum: int) -> int:
  """Number of calls of `call` (already warm) that take about target_s, from a few timed calls."""
  n, t0 = 0, time.perf_counter()
  while True:
    call()
    n += 1
    elapsed = time.perf_counter() - t0
    if elapsed >= min(1.0, 0.1 * target_s):
      return max(minimum, math.ceil(target_s * n / elapsed))


def reset_batch(sim: sim_lib.Sim, n: int, seed: int):
  keys = jax.random.split(jax.random.PRNGKey(seed), n)
  return jax.jit(jax.vmap(sim.reset))(keys)


def bench_mjx(sim: sim_lib.Sim, n: int, args) -> dict:
  states = reset_batch(sim, n, args.seed)
  ctrl = jnp.asarray(np.tile(scene_lib.home_ctrl(sim.scene), (n, 1)), dtype=states.data.ctrl.dtype)
  substeps = args.substeps
  fn = jax.jit(jax.vmap(lambda s, c: sim.step(s, c, substeps)), donate_argnums=0)
  t0 = time.perf_counter()
  step = fn.lower(states, ctrl).compile()
  compile_s = time.perf_counter() - t0
  states = jax.block_until_ready(step(states, ctrl))  # first call: allocation, warm-up
  if args.steps:
    steps = args.steps
  else:
    box = [states]

    def call():
      box[0] = jax.block_until_ready(step(box[0], ctrl))

    steps = _auto_steps(call, args.target_s, minimum=3)
    states = box[0]
  t0 = time.perf_counter()
  for _ in range(steps):
    states = step(states, ctrl)
  jax.block_until_ready(states)
  run_s = time.perf_counter() - t0
  finite = bool(jnp.all(jnp.isfinite(states.data.qpos)) & jnp.all(jnp.isfinite(states.data.qvel)))
  return dict(
    backend="mjx",
    envs=n,
    steps=steps,
    compile_s=compile_s,
    run_s=run_s,
    control_steps_per_s=n * steps / run_s,
    physics_steps_per_s=n * substeps * steps / run_s,
    finite=finite,
    sim_time_s=float(states.data.time[0]),
  )


def bench_c(sim: sim_lib.Sim, n: int, args) -> dict:
  wave_np = jax.tree.map(np.asarray, reset_batch(sim, n, args.seed).wave)
  t0 = time.perf_counter()
  batch = CMujocoBatch(sim, wave_np, n, args.threads, args.c_forcing)
  setup_s = time.perf_counter() - t0
  try:
    batch.step(args.substeps)  # warm-up (and jit of the jax forcing)
    steps = args.cpu_steps or _auto_steps(
      lambda: batch.step(args.substeps), args.target_s, minimum=2
    )
    for c in batch.chunks:
      c.forcing_s = 0.0
    t0 = time.perf_counter()
    for _ in range(steps):
      batch.step(args.substeps)
    run_s = time.perf_counter() - t0
  finally:
    batch.close()
  finite = all(np.isfinite(d.qpos).all() and np.isfinite(d.qvel).all() for d in batch.datas)
  forcing_frac = float(np.mean([c.forcing_s for c in batch.chunks])) / run_s
  return dict(
    backend="mujoco-c",
    envs=n,
    steps=steps,
    compile_s=None,
    setup_s=setup_s,
    run_s=run_s,
    control_steps_per_s=n * steps / run_s,
    physics_steps_per_s=n * args.substeps * steps / run_s,
    finite=bool(finite),
    threads=len(batch.chunks),
    c_forcing=args.c_forcing if sim.scene.floating else None,
    sim_time_s=float(batch.datas[0].time),
    forcing_frac=forcing_frac,
  )


def check_same_work(sim: sim_lib.Sim, n_sub: int, seed: int) -> dict:
  """Steps env 0 with MJX (one substep per call) and with C MuJoCo + numpy forcing from the same
  state and waves; asserts the trajectories and the forcing agree. Returns the errors.

  The MJX side runs at "highest" matmul precision: on GPUs JAX's default float32 matmuls use TF32
  (the timed runs keep the default); on the CPU this changes nothing.
  """
  with jax.default_matmul_precision("highest"):
    return _check_same_work(sim, n_sub, seed)


def _check_same_work(sim: sim_lib.Sim, n_sub: int, seed: int) -> dict:
  state = jax.tree.map(lambda a: a[0], reset_batch(sim, 1, seed))
  ctrl = jnp.asarray(scene_lib.home_ctrl(sim.scene), dtype=state.data.ctrl.dtype)
  one = jax.jit(lambda s, c: sim.step(s, c, 1))
  batch = CMujocoBatch(sim, jax.tree.map(lambda a: np.asarray(a)[None], state.wave), 1, 1, "numpy")
  chunk, d = batch.chunks[0], batch.datas[0]
  xfrc_ref = jax.jit(
    lambda q, v, xi, t, w: sim.hull_xfrc(
      types.SimpleNamespace(qpos=q, qvel=v, xipos=xi, time=t), w
    )[sim.scene.hull_body]
  )
  qpos_err = qvel_err = force_rel_err = 0.0
  qpos_scale = 0.0
  for _ in range(n_sub):
    if chunk.floating:  # forcing the C side is about to apply vs Sim.hull_xfrc on the same state
      x_np = chunk.forcing(chunk.qpos, chunk.qvel, chunk.xipos, d.time, chunk.wave)[0]
      x_jx = np.asarray(xfrc_ref(d.qpos, d.qvel, d.xipos, d.time, state.wave), dtype=np.float64)
      force_rel_err = max(
        force_rel_err, float(np.abs(x_np - x_jx).max() / max(np.abs(x_jx).max(), 1.0))
      )
    batch.step(1)
    state = one(state, ctrl)
    dq = np.abs(np.asarray(state.data.qpos, np.float64) - d.qpos).max()
    dv = np.abs(np.asarray(state.data.qvel, np.float64) - d.qvel).max()
    qpos_err, qvel_err = max(qpos_err, float(dq)), max(qvel_err, float(dv))
    qpos_scale = max(qpos_scale, float(np.abs(d.qpos - sim.scene.home_qpos).max()))
  batch.close()
  res = dict(
    substeps=n_sub,
    matmul_precision="highest",
    max_qpos_err=qpos_err,
    max_qvel_err=qvel_err,
    max_qpos_motion=qpos_scale,
    max_force_rel_err=force_rel_err,
  )
  assert force_rel_err < 1e-4, f"numpy hull forcing differs from Sim.hull_xfrc: {res}"
  assert qpos_err < 1e-3 and qvel_err < 2e-2, (
    f"MJX and C MuJoCo trajectories of env 0 diverge: {res}"
  )
  return res


# -------------------------------------------------------------------------------------------------


def main(args) -> int:
  if args.substeps < 1 or any(n < 1 for n in args.envs) or args.threads < 1:
    raise SystemExit("--substeps, --envs and --threads must be >= 1")
  dev = _common.device_info()
  if PINNED:
    dev["cpu_count"] = len(FULL_AFFINITY)
  vers = _common.versions()
  sha = _common.git_sha()
  xla_flags = os.environ.get("XLA_FLAGS")
  fusion = "off (flag set)" if xla_flags and f"{XLA_CPU_FLAG}" in xla_flags else "on (XLA default)"
  cfg = config.SimConfig(
    scene=args.scene, waves=config.WaveConfig(model=args.wave_model, sea_state=args.sea_state)
  )
  t0 = time.perf_counter()
  sim = sim_lib.Sim(cfg)
  _common.eprint(f"Sim built in {time.perf_counter() - t0:.1f} s")

  print(f"physics_throughput  git {sha}  {_common.timestamp()}")
  print(
    f"device: {dev['platform']} / {dev['device_kind']} (x{dev['device_count']});  host CPU: "
    f"{dev['cpu_model']}, {dev['cpu_count']} cores, load average {dev['loadavg_1min']}"
  )
  print("versions: " + ", ".join(f"{k} {v}" for k, v in vers.items()))
  where = "" if dev["platform"] == "cpu" else f"; irrelevant to MJX on {dev['platform']}"
  print(
    f"scene {args.scene}, waves {args.wave_model} sea state {args.sea_state}, sim_dt "
    f"{sim.m.opt.timestep} s, {args.substeps} substeps per control step;  XLA_FLAGS="
    f"{xla_flags!r} (XLA:CPU fusion emitters {fusion}{where})"
  )
  if PINNED:
    print(
      f"MJX part pinned to one core (--pin-xla-cpu {args.pin_xla_cpu}); C MuJoCo gets "
      f"{len(FULL_AFFINITY)} cores"
    )
  sys.stdout.flush()

  check = None
  if args.check_substeps > 0:
    t0 = time.perf_counter()
    check = check_same_work(sim, args.check_substeps, args.seed)
    print(
      f"check (env 0, {check['substeps']} substeps, MJX vs C MuJoCo): max |dqpos| "
      f"{check['max_qpos_err']:.2e} (motion {check['max_qpos_motion']:.2e}), max |dqvel| "
      f"{check['max_qvel_err']:.2e}, numpy-vs-JAX hull forcing rel. err "
      f"{check['max_force_rel_err']:.1e}  [ok, {time.perf_counter() - t0:.1f} s]",
      flush=True,
    )

  base = dict(
    benchmark="physics_throughput",
    git_sha=sha,
    device=dev,
    versions=vers,
    command=_common.command(),
  )
  conf = dict(
    scene=args.scene,
    wave_model=args.wave_model,
    sea_state=args.sea_state,
    substeps=args.substeps,
    sim_dt=float(sim.m.opt.timestep),
    xla_flags=xla_flags,
    xla_cpu_fusion_emitters=fusion.split()[0],
    x64=bool(jax.config.jax_enable_x64),
    matmul_precision=jax.config.jax_default_matmul_precision or "default",
    donate=True,
    mjx_pinned_one_core=PINNED,
    seed=args.seed,
    nq=int(sim.m.nq),
    nv=int(sim.m.nv),
  )
  rows = []

  def record(r: dict) -> None:
    rows.append(r)
    c = dict(conf, envs=r["envs"], steps=r["steps"])
    if r["backend"] == "mujoco-c":
      c.update(threads=r["threads"], c_forcing=r["c_forcing"])
    rec = dict(
      base,
      timestamp=_common.timestamp(),
      backend=r["backend"],
      config=c,
      compile_s=r["compile_s"],
      run_s=r["run_s"],
      control_steps_per_s=r["control_steps_per_s"],
      physics_steps_per_s=r["physics_steps_per_s"],
      finite=r["finite"],
      sim_time_s=r["sim_time_s"],
      check=check,
    )
    for key in ("setup_s", "forcing_frac"):
      if key in r:
        rec[key] = r[key]
    if args.json:
      _common.append_jsonl(args.json, [rec])
    _common.eprint(
      f"  {r['backend']:8s} envs {r['envs']:6d}: {r['steps']} steps in {r['run_s']:.2f} s, "
      f"{r['physics_steps_per_s']:,.0f} physics steps/s"
    )

  for n in args.envs:
    record(bench_mjx(sim, n, args))
  if args.cpu_mujoco:
    unpin()  # C MuJoCo's worker threads, started from here, may use every core
    for n in args.envs:
      record(bench_c(sim, n, args))

  cols = [
    ("backend", "backend", "s"),
    ("envs", "envs", "d"),
    ("steps", "steps", "d"),
    ("threads", "threads", "d"),
    ("compile_s", "compile_s", ".2f"),
    ("run_s", "run_s", ".2f"),
    ("control_steps_per_s", "control_steps/s", ",.1f"),
    ("physics_steps_per_s", "physics_steps/s", ",.0f"),
    ("forcing_pct", "forcing%", ".0f"),
  ]
  for r in rows:
    if r.get("forcing_frac") is not None:
      r["forcing_pct"] = 100 * r["forcing_frac"]
  print()
  print(_common.format_table(rows, cols))
  by = {(r["backend"], r["envs"]): r["physics_steps_per_s"] for r in rows}
  ratios = [
    f"{n}: {by[('mjx', n)] / by[('mujoco-c', n)]:.2f}x" for n in args.envs if ("mujoco-c", n) in by
  ]
  if ratios:
    print("MJX / C MuJoCo physics steps/s at equal envs: " + ", ".join(ratios))
  bad = [f"{r['backend']}@{r['envs']}" for r in rows if not r["finite"]]
  if bad:
    print("WARNING: non-finite state after the timed steps: " + ", ".join(bad))
  if args.json:
    print(f"appended {len(rows)} records to {args.json}")
  return 0


if __name__ == "__main__":
  sys.exit(main(ARGS))
