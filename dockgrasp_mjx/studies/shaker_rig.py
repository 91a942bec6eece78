"""Shaker test of the grip: the held cube under a sinusoidally accelerated arm base (C MuJoCo).

The static scene is copied with its fixed arm base (the `pedestal` body) put on one driven joint:
a vertical slide ("heave") or a horizontal hinge through the calm hull's origin ("roll" about
the hull's x axis, "pitch" about its y axis). The joint carries a large armature and follows the
displacement -A/w^2 sin(w t) by computed torque (armature x commanded acceleration + the bias
forces it carries + a stiff PD on the tracking error), so the 59 kg arm's reaction changes the
base's acceleration by ~1e-4 of itself: the base's motion is prescribed. A hinge is driven so
that the grasp centre's tangential acceleration has the amplitude A (alpha = A / lever).

The held state is set directly, not by the scripted controller: the arm at its home pose (grasp
centre 0.25 m above the cube's rest height), the cube centred between the pads and aligned with
the gripper, the fingers just touching it with their servo targets at 0 (closed, the env's
g = -1), settled first without gravity (the pads squeeze) and then with it. The supports' contact
pairs are removed, so the base may travel freely. With `rigid_arm` the six arm joints are frozen
into their home angles, so the gripper moves exactly with the base (the grip alone); without it
the arm's own position servos (assets/mjcf/oberon7_actuators.xml) carry the gripper.

The Coulomb bound: each pad presses with normal force N; the friction of the two pads holds at
most 2 mu_eff N along the approach axis, where mu_eff = mu for an elliptic cone and, for
MuJoCo's pyramidal cone (|f_t1| + |f_t2| <= mu N), mu / (|c1| + |c2|) with (c1, c2) the demand's
direction in each contact's tangent frame. The base's acceleration a (up) asks m (g + a) of it.
The fingers are rotary and their centres of mass lie inboard of their axes, so the same
acceleration also opens them: N(a) = N0 - k a, with k from the fingers' mass and geometry
(`grip`). The cube slips when m (g + a) > 2 mu_eff (N0 - k a), i.e. at
  a_slip = (2 mu_eff N0 - m g) / (m + 2 mu_eff k)         (k = 0: the naive 2 mu N / m - g).

  build(scene, motion, rigid_arm, contact)  the shaker model (a Shaker)
  hold(sh, settle_s)                        the settled held state (mujoco.MjData)
  grip(sh, d)                               pad forces, finger torque, lever arm, k (a Grip)
  coulomb_slip_accel(g, mass_kg)            the bound above, m/s^2 (naive and with k)
  shake(sh, d0, accel, freq_hz, cycles)     one sinusoidal run (a ShakeResult)
  slip_accel(sh, d0, freq_hz, ...)          the smallest amplitude that slips (bisection)
"""

from __future__ import annotations

import copy
import dataclasses

import mujoco
import numpy as np

from dockgrasp_mjx.physics import kinematics, scene as scene_lib
from dockgrasp_mjx.physics.scene_params import CONE_TYPES, CUBE_GRIPPER_PAIRS

MOTIONS = ("heave", "roll", "pitch")
PAD_PAIRS = ("pad_left_cube", "pad_right_cube")
SUPPORT_PAIRS = ("cube_support", "tip_left_support", "tip_right_support")
BASE_JOINT = "shaker"
BASE_ARMATURE = 1e6  # kg (slide) or kg m^2 (hinge): the prescribed base's inertia
TRACK_HZ = 5.0  # bandwidth of the base's tracking PD, Hz (the feed-forward does the rest)
HULL_AXES = {"roll": (1.0, 0.0, 0.0), "pitch": (0.0, 1.0, 0.0)}
SLIP_M = 0.005  # the cube counts as slipped when it moves this far from the static hold's path, m
DROP_M = 0.03  # ... and as dropped this far (or with no pad contact left), m


@dataclasses.dataclass(frozen=True)
class ContactParams:
  """Overrides of the gripper-cube contacts (None = the shipped MJCF's value).

  Attributes:
    solref: (timeconst s, dampratio) of the pad/palm-cube pairs.
    solimp: (dmin, dmax, width m, midpoint, power) of those pairs.
    solreffriction: solref of those pairs' friction rows (elliptic cone only).
    cone: "pyramidal" or "elliptic" (the model's option).
    impratio: frictional-to-normal impedance ratio (the model's option).
    noslip_iterations: iterations of MuJoCo's no-slip post-solver (the model's option).
  """

  solref: tuple[float, float] | None = None
  solimp: tuple[float, float, float, float, float] | None = None
  solreffriction: tuple[float, float] | None = None
  cone: str | None = None
  impratio: float | None = None
  noslip_iterations: int | None = None

  def label(self) -> str:
    parts = [f"{f.name}={getattr(self, f.name)}" for f in dataclasses.fields(self)]
    kept = [p for p in parts if not p.endswith("=None")]
    return ", ".join(kept) if kept else "shipped"


@dataclasses.dataclass(frozen=True)
class Shaker:
  """A shaker model and its lookups.

  Attributes:
    m: the C model (the static scene's copy with the driven base joint).
    motion: "heave", "roll" or "pitch".
    rigid_arm: whether the arm joints are frozen at the home pose.
    base_dof: dof (= qpos) address of the driven base joint.
    lever_m: distance from the hinge axis to the grasp centre, m (1 for heave).
    ee_body, cube_body: body ids of the end effector (palm) and the cube.
    grasp_site: site id of the grasp centre.
    cube_qpos, cube_dof: the cube free joint's addresses.
    finger_dof: (2,) dof addresses of the finger joints.
    finger_act: (2,) actuator ids of the finger servos.
    pad_geoms: (2,) geom ids of the left and right pads; cube_geom: the cube's.
    home_q: (6,) the arm's home angles, rad.
  """

  m: mujoco.MjModel
  motion: str
  rigid_arm: bool
  base_dof: int
  lever_m: float
  ee_body: int
  cube_body: int
  grasp_site: int
  cube_qpos: int
  cube_dof: int
  finger_dof: np.ndarray
  finger_act: np.ndarray
  pad_geoms: np.ndarray
  cube_geom: int
  home_q: np.ndarray


@dataclasses.dataclass(frozen=True)
class Grip:
  """The static grip's forces.

  Attributes:
    normal_n: (2,) summed normal force of the left and right pad contacts, N.
    tangential_n: (2,) magnitude of each pad's summed friction force, N.
    contacts: (2,) number of contact points per pad.
    finger_torque_nm: (2,) the finger servos' torque (actuator force), N m.
    lever_m: (2,) moment arm of each pad's normal force about its finger axis, m.
    friction: sliding friction coefficient of the pad pairs.
    mu_eff: friction the cone allows along the approach axis (pyramid: mu / (|c1|+|c2|)).
    opening_n_per_ms2: k, the drop of each pad's normal force per m/s^2 of upward base
      acceleration from the fingers' own inertia, N s^2/m.
  """

  normal_n: np.ndarray
  tangential_n: np.ndarray
  contacts: np.ndarray
  finger_torque_nm: np.ndarray
  lever_m: np.ndarray
  friction: float
  mu_eff: float
  opening_n_per_ms2: float


@dataclasses.dataclass(frozen=True)
class ShakeResult:
  """One sinusoidal run.

  Attributes:
    accel: commanded amplitude of the grasp centre's acceleration, m/s^2.
    freq_hz: frequency, Hz.
    peak_grasp_accel: measured peak acceleration of the grasp centre along the approach axis
      (vertical at the start), m/s^2.
    slip_m: largest distance of the cube (in the gripper's frame) from where the unshaken hold
      has it at the same time, m.
    net_slip_m: that distance at the end of the run, along the approach axis (+ = out of the
      fingers, down), m.
    dropped: whether the cube left the grip (no pad contact or slip_m > DROP_M).
    min_normal_n: smallest total pad normal force during the run, N.
    peak_utilisation: largest sum |f_t| / (mu sum N) over the pad contacts during the run (1 =
      every contact at an elliptic cone's edge); nan once dropped.
    t_s, disp_m: time (s) and the cube's displacement along the approach axis from the unshaken
      hold's (m), per step.
  """

  accel: float
  freq_hz: float
  peak_grasp_accel: float
  slip_m: float
  net_slip_m: float
  dropped: bool
  min_normal_n: float
  peak_utilisation: float
  t_s: np.ndarray
  disp_m: np.ndarray

  def slipped(self, threshold_m: float = SLIP_M) -> bool:
    """Whether the cube dropped or moved more than threshold_m from the unshaken hold's path."""
    return self.dropped or self.slip_m > threshold_m


def _quat(axis, angle: float) -> np.ndarray:
  q = np.zeros(4)
  mujoco.mju_axisAngle2Quat(q, np.asarray(axis, np.float64), float(angle))
  return q


def build(
  scene: scene_lib.Scene,
  motion: str = "heave",
  rigid_arm: bool = True,
  contact: ContactParams = ContactParams(),
) -> Shaker:
  """The shaker model: the static scene `scene` with its arm base on a driven joint.

  Args:
    scene: the loaded static scene (scene.load_scene("static")): its base pose and home pose.
    motion: "heave" (vertical slide), "roll" or "pitch" (hinges about the calm hull's x / y
      axes through its origin, the dock scene's hull frame).
    rigid_arm: freeze the arm joints at the home pose (the gripper then moves with the base).
    contact: overrides of the gripper-cube contact parameters.
  Returns:
    the Shaker (the shipped MJCF files are read, never written).
  """
  if motion not in MOTIONS:
    raise ValueError(f"unknown motion {motion!r}; valid: {', '.join(MOTIONS)}")
  if scene.name != "static":
    raise ValueError("the shaker copies the static scene")
  m0 = scene.m
  spec = mujoco.MjSpec.from_file(str(scene_lib.ASSETS / scene_lib.SCENES["static"].file))
  # The placement scene.py gives the compiled static model.
  pedestal = spec.body("pedestal")
  pedestal.pos = m0.body_pos[m0.body("pedestal").id]
  slot = spec.body("arm_slot_0")
  slot.quat = m0.body_quat[m0.body("arm_slot_0").id]
  slot.pos = [0.0, 0.0, 0.0]
  for p in list(spec.pairs):
    if p.name in SUPPORT_PAIRS:
      spec.delete(p)
  if motion == "heave":
    pedestal.add_joint(
      name=BASE_JOINT, type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 0, 1], armature=BASE_ARMATURE
    )
  else:
    # The calm hull's origin: below the arm base by the mount's height (scene_dock: arm_slot_0).
    hull_origin = np.array([0.0, 0.0, scene.equilibrium[0]])
    pedestal.add_joint(
      name=BASE_JOINT,
      type=mujoco.mjtJoint.mjJNT_HINGE,
      axis=HULL_AXES[motion],
      pos=hull_origin - np.asarray(pedestal.pos),
      armature=BASE_ARMATURE,
    )
  if rigid_arm:
    for name, q in zip(kinematics.ARM_JOINTS, scene.home_q):
      j = spec.joint(name)
      body = j.parent
      new = np.zeros(4)
      mujoco.mju_mulQuat(new, np.asarray(body.quat, np.float64), _quat(j.axis, q))
      body.quat = new  # the joints sit at their bodies' origins (oberon7.xml)
      spec.delete(spec.actuator(name))
      spec.delete(j)
  for name in CUBE_GRIPPER_PAIRS:
    pair = spec.pair(name)
    if contact.solref is not None:
      pair.solref = list(contact.solref)
    if contact.solimp is not None:
      pair.solimp = list(contact.solimp)
    if contact.solreffriction is not None:
      pair.solreffriction = list(contact.solreffriction)
  if contact.cone is not None:
    spec.option.cone = CONE_TYPES[contact.cone]
  if contact.impratio is not None:
    spec.option.impratio = contact.impratio
  if contact.noslip_iterations is not None:
    spec.option.noslip_iterations = contact.noslip_iterations
  m = spec.compile()

  base_dof = int(m.joint(BASE_JOINT).dofadr[0])
  lever = 1.0
  if motion != "heave":
    d = _initial(m, scene, rigid_arm)
    mujoco.mj_kinematics(m, d)
    axis = d.xaxis[m.joint(BASE_JOINT).id]
    r = d.site_xpos[m.site("grasp_center").id] - d.xanchor[m.joint(BASE_JOINT).id]
    lever = float(np.linalg.norm(r - (r @ axis) * axis))
  cube = m.joint("cube")
  return Shaker(
    m=m,
    motion=motion,
    rigid_arm=rigid_arm,
    base_dof=base_dof,
    lever_m=lever,
    ee_body=m.body("end_effector").id,
    grasp_site=m.site("grasp_center").id,
    cube_body=m.body("cube").id,
    cube_qpos=int(cube.qposadr[0]),
    cube_dof=int(cube.dofadr[0]),
    finger_dof=np.array([m.joint(j).dofadr[0] for j in kinematics.FINGER_JOINTS]),
    finger_act=np.array([m.actuator(j).id for j in kinematics.FINGER_JOINTS]),
    pad_geoms=np.array([m.geom("pad_left").id, m.geom("pad_right").id]),
    cube_geom=m.geom("cube").id,
    home_q=np.asarray(scene.home_q),
  )


def _initial(m: mujoco.MjModel, scene: scene_lib.Scene, rigid_arm: bool) -> mujoco.MjData:
  """Home arm, servo targets at home (fingers closed), fingers at the touch angle, cube centred."""
  d = mujoco.MjData(m)
  if not rigid_arm:
    for name, q in zip(kinematics.ARM_JOINTS, scene.home_q):
      d.qpos[m.joint(name).qposadr[0]] = q
      d.ctrl[m.actuator(name).id] = q
  mujoco.mj_kinematics(m, d)
  edge = 2.0 * float(m.geom_size[m.geom("cube").id][0])
  touch = _contact_angle_at(m, d, edge)
  scene_lib.set_fingers(m, d.qpos, touch)
  for name in kinematics.FINGER_JOINTS:
    d.ctrl[m.actuator(name).id] = 0.0
  mujoco.mj_kinematics(m, d)
  ee = m.body("end_effector").id
  adr = m.joint("cube").qposadr[0]
  d.qpos[adr : adr + 3] = d.site_xpos[m.site("grasp_center").id]
  d.qpos[adr + 3 : adr + 7] = d.xquat[ee]
  return d


def _contact_angle_at(m: mujoco.MjModel, d: mujoco.MjData, edge_m: float) -> float:
  """Finger angle (rad) at which the pads' nearest points are edge_m apart, for the arm as posed
  in d (bisection over both fingers' angle; d is left as it was)."""
  left, right = m.geom("pad_left").id, m.geom("pad_right").id
  q0 = d.qpos.copy()

  def gap(q):
    scene_lib.set_fingers(m, d.qpos, q)
    mujoco.mj_kinematics(m, d)
    return mujoco.mj_geomDistance(m, d, left, right, 1.0, None)

  lo, hi = 0.0, kinematics.FINGER_OPEN_RAD
  for _ in range(40):
    mid = 0.5 * (lo + hi)
    lo, hi = (mid, hi) if gap(mid) < edge_m else (lo, mid)
  d.qpos[:] = q0
  return hi


def _drive(sh: Shaker, d: mujoco.MjData, x: float, v: float, a: float) -> None:
  """Computed torque on the base joint towards (x, v, a) (m or rad, per s, per s^2)."""
  i = sh.base_dof
  w = 2.0 * np.pi * TRACK_HZ
  cmd = a + w * w * (x - d.qpos[i]) + 2.0 * w * (v - d.qvel[i])
  d.qfrc_applied[i] = BASE_ARMATURE * cmd + d.qfrc_bias[i] - d.qfrc_passive[i]


def hold(sh: Shaker, scene: scene_lib.Scene, settle_s: float = 2.0) -> mujoco.MjData:
  """The held state: the pads closed on the cube without gravity for 1 s, then settle_s with it.

  Returns:
    MjData at rest (the base still, at its zero), time reset to 0.
  """
  m = sh.m
  d = _initial(m, scene, sh.rigid_arm)
  gravity = m.opt.gravity.copy()
  m.opt.gravity[:] = 0.0
  try:
    for _ in range(int(round(1.0 / m.opt.timestep))):
      _drive(sh, d, 0.0, 0.0, 0.0)
      mujoco.mj_step(m, d)
  finally:
    m.opt.gravity[:] = gravity
  for _ in range(int(round(settle_s / m.opt.timestep))):
    _drive(sh, d, 0.0, 0.0, 0.0)
    mujoco.mj_step(m, d)
  d.time = 0.0
  mujoco.mj_forward(m, d)
  return d


def _approach_axis(sh: Shaker, d: mujoco.MjData) -> np.ndarray:
  return d.xmat[sh.ee_body].reshape(3, 3)[:, 0]


def _pad_contacts(sh: Shaker, d: mujoco.MjData):
  """[(pad index 0/1, contact index, force in the contact frame (3,))] of the pad-cube contacts."""
  out = []
  f6 = np.zeros(6)
  for i in range(d.ncon):
    c = d.contact[i]
    for k, pad in enumerate(sh.pad_geoms):
      if {int(c.geom[0]), int(c.geom[1])} == {int(pad), sh.cube_geom}:
        mujoco.mj_contactForce(sh.m, d, i, f6)
        out.append((k, i, f6[:3].copy()))
  return out


def grip(sh: Shaker, d: mujoco.MjData) -> Grip:
  """The grip's forces in the state d (a settled hold), with the finger-inertia coefficient k.

  k: a base acceleration a along the approach axis loads each finger body b (mass m_b, COM
  Jacobian J_b on the finger's dof) with the torque m_b a (J_b . x_approach); divided by the
  pad's lever arm it is the change of that pad's normal force.
  """
  m = sh.m
  normal, tang, count = np.zeros(2), np.zeros(2), np.zeros(2)
  tang_vec = np.zeros((2, 3))
  torque_c = np.zeros(2)
  approach = _approach_axis(sh, d)
  l1 = []
  jacp = np.zeros((3, m.nv))
  for k, i, f in _pad_contacts(sh, d):
    c = d.contact[i]
    frame = c.frame.reshape(3, 3)  # rows: normal, t1, t2 (world)
    normal[k] += f[0]
    tang_vec[k] += f[1] * frame[1] + f[2] * frame[2]
    count[k] += 1
    # The normal force's torque on the finger's dof (J^T n N) at the contact point.
    mujoco.mj_jac(m, d, jacp, None, c.pos, m.geom_bodyid[sh.pad_geoms[k]])
    torque_c[k] += f[0] * (jacp[:, sh.finger_dof[k]] @ frame[0])
    c1, c2 = frame[1] @ approach, frame[2] @ approach
    l1.append((abs(c1) + abs(c2)) / max(np.hypot(c1, c2), 1e-12))
    tang[k] = np.linalg.norm(tang_vec[k])
  lever = np.where(normal > 0, np.abs(torque_c) / np.maximum(normal, 1e-12), np.nan)
  mu = float(m.pair_friction[m.pair(PAD_PAIRS[0]).id][0])
  pyramid = m.opt.cone == mujoco.mjtCone.mjCONE_PYRAMIDAL
  mu_eff = mu / float(np.mean(l1)) if (pyramid and l1) else mu
  # k: torque on each finger dof per m/s^2 of upward base acceleration. In the gripper's frame
  # every finger body b feels m_b a along +approach, and the cube (mass m_c) pushes each pad
  # with m_c a / 2 along +approach at its contact points.
  cube_half_mass = 0.5 * float(m.body_mass[sh.cube_body])
  k_torque = np.zeros(2)
  for k, dof in enumerate(sh.finger_dof):
    for b in range(1, m.nbody):
      if b != sh.cube_body:  # J_b[:, dof] is zero for the bodies the finger does not move
        mujoco.mj_jac(m, d, jacp, None, d.xipos[b], b)
        k_torque[k] += m.body_mass[b] * (jacp[:, dof] @ approach)
    for kk, i, _ in _pad_contacts(sh, d):
      if kk == k:
        mujoco.mj_jac(m, d, jacp, None, d.contact[i].pos, m.geom_bodyid[sh.pad_geoms[k]])
        k_torque[k] += cube_half_mass / count[k] * (jacp[:, dof] @ approach)
  # N = (|servo torque| - a k_torque) / lever for k_torque along the opening direction (the
  # servos squeeze towards q = 0, their torque's sign is `closing`).
  closing = np.sign(d.qfrc_actuator[sh.finger_dof])
  k_normal = -closing * k_torque / lever
  return Grip(
    normal_n=normal,
    tangential_n=tang,
    contacts=count,
    finger_torque_nm=d.actuator_force[sh.finger_act].copy(),
    lever_m=lever,
    friction=mu,
    mu_eff=mu_eff,
    opening_n_per_ms2=float(np.mean(k_normal)),
  )


def coulomb_slip_accel(
  g: Grip, mass_kg: float, mu: float | None = None, gravity: float = 9.81
) -> dict[str, float]:
  """Amplitude (m/s^2) of a sinusoidal vertical base acceleration at which Coulomb friction lets
  the held cube slip.

  Each pad's normal force is N(a) = N0 - k a at the base acceleration a (up > 0), the pads hold
  at most 2 mu N(a) and the cube needs |m (g + a)|. Upward (a = +A): slip once
  m (g + A) > 2 mu (N0 - k A); downward (a = -A, A > g): once m (A - g) > 2 mu (N0 + k A).

  Args:
    g: the static grip (grip()).
    mass_kg: the cube's mass.
    mu: the friction along the approach axis (default g.mu_eff).
  Returns:
    "naive": 2 mu N0 / m - g (static N, upward); "up", "down": the two phases' amplitudes with
    N(a) (inf where that phase cannot slip); "bound": the smaller of those two.
  """
  mu = g.mu_eff if mu is None else mu
  n0, k = float(np.mean(g.normal_n)), g.opening_n_per_ms2
  hold_n = 2.0 * mu * n0
  den_up, den_down = mass_kg + 2.0 * mu * k, mass_kg - 2.0 * mu * k
  up = (hold_n - mass_kg * gravity) / den_up if den_up > 0 else float("inf")
  down = (hold_n + mass_kg * gravity) / den_down if den_down > 0 else float("inf")
  return {
    "naive": hold_n / mass_kg - gravity,
    "up": float(up),
    "down": float(down),
    "bound": float(min(up, down)),
  }


def _cube_in_ee(sh: Shaker, d: mujoco.MjData) -> np.ndarray:
  r = d.xmat[sh.ee_body].reshape(3, 3)
  return r.T @ (d.xpos[sh.cube_body] - d.xpos[sh.ee_body])


def _start_moving(sh: Shaker, d: mujoco.MjData, v0: float) -> None:
  """Gives the base the velocity v0 and the cube the velocity of the gripper point it sits at."""
  m = sh.m
  d.qvel[sh.base_dof] = v0
  mujoco.mj_forward(m, d)
  jacp, jacr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
  mujoco.mj_jac(m, d, jacp, jacr, d.xpos[sh.cube_body], sh.ee_body)
  qv = d.qvel.copy()
  qv[sh.cube_dof : sh.cube_dof + 6] = 0.0
  r_cube = d.xmat[sh.cube_body].reshape(3, 3)
  d.qvel[sh.cube_dof : sh.cube_dof + 3] = jacp @ qv
  d.qvel[sh.cube_dof + 3 : sh.cube_dof + 6] = r_cube.T @ (jacr @ qv)
  mujoco.mj_forward(m, d)


def _run(sh: Shaker, d0: mujoco.MjData, accel: float, freq_hz: float, cycles: float):
  """Per-step records of one run: time (s), cube position in the gripper frame (m), the grasp
  centre's acceleration along the (initial) approach axis (m/s^2, finite differences), total pad
  normal force (N), friction utilisation sum |f_t| / (mu sum N), pads touching."""
  m = sh.m
  d = copy.copy(d0)
  w = 2.0 * np.pi * freq_hz
  amp = accel / sh.lever_m  # m/s^2 (slide) or rad/s^2 (hinge)
  x0 = float(d.qpos[sh.base_dof])
  if accel != 0.0:
    _start_moving(sh, d, -amp / w)
  mu = float(m.pair_friction[m.pair(PAD_PAIRS[0]).id][0])
  axis = -_approach_axis(sh, d)  # up, for a gripper pointing down
  n = int(round(cycles / freq_hz / m.opt.timestep))
  t, acc, normal, util, touch = (np.zeros(n) for _ in range(5))
  rel = np.zeros((n, 3))
  vel = np.zeros(6)
  mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, sh.grasp_site, vel, 0)
  v_prev = vel[3:] @ axis
  for k in range(n):
    tk = d.time
    s, c = np.sin(w * tk), np.cos(w * tk)
    _drive(sh, d, x0 - amp / w**2 * s, -amp / w * c, amp * s)
    mujoco.mj_step(m, d)
    t[k] = d.time
    rel[k] = _cube_in_ee(sh, d)
    mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, sh.grasp_site, vel, 0)
    acc[k] = (vel[3:] @ axis - v_prev) / m.opt.timestep
    v_prev = vel[3:] @ axis
    contacts = _pad_contacts(sh, d)
    nsum = sum(f[0] for _, _, f in contacts)
    tsum = sum(np.hypot(f[1], f[2]) for _, _, f in contacts)
    normal[k] = nsum
    util[k] = tsum / (mu * nsum) if nsum > 0 else np.nan
    touch[k] = len({p for p, _, _ in contacts})
  return t, rel, acc, normal, util, touch


def shake(
  sh: Shaker, d0: mujoco.MjData, accel: float, freq_hz: float, cycles: float = 3.0, ref=None
) -> ShakeResult:
  """Drives the held state d0 with the base acceleration accel * sin(2 pi f t).

  Args:
    sh: the shaker; d0: its held state (hold()), left unchanged.
    accel: amplitude of the grasp centre's acceleration along the motion, m/s^2 (upward first:
      the first quarter cycle is the strongest upward acceleration).
    freq_hz: frequency, Hz.
    cycles: duration in periods.
    ref: the unshaken run's cube positions (from `reference`); computed when None.
  Returns:
    the ShakeResult (the displacement is measured against the unshaken hold over the same time,
    so that the soft contacts' steady creep is not counted).
  """
  if ref is None:
    ref = reference(sh, d0, freq_hz, cycles)
  t, rel, acc, normal, util, touch = _run(sh, d0, accel, freq_hz, cycles)
  dev = rel - ref
  dist = np.linalg.norm(dev, axis=1)
  dropped = bool(np.any(touch < 2) or np.max(dist) > DROP_M)
  return ShakeResult(
    accel=float(accel),
    freq_hz=float(freq_hz),
    peak_grasp_accel=float(np.max(np.abs(acc))),
    slip_m=float(np.max(dist)),
    net_slip_m=float(dev[-1, 0]),
    dropped=dropped,
    min_normal_n=float(np.min(normal)),
    peak_utilisation=float(np.nanmax(util)) if not dropped else float("nan"),
    t_s=t,
    disp_m=dev[:, 0],
  )


def reference(sh: Shaker, d0: mujoco.MjData, freq_hz: float, cycles: float = 3.0) -> np.ndarray:
  """(steps, 3) cube positions in the gripper frame of the unshaken hold over one run's time, m."""
  return _run(sh, d0, 0.0, freq_hz, cycles)[1]


def slip_accel(
  sh: Shaker,
  d0: mujoco.MjData,
  freq_hz: float,
  threshold_m: float = SLIP_M,
  lo: float = 0.0,
  hi: float = 600.0,
  tol: float = 2.0,
  cycles: float = 3.0,
) -> float:
  """The smallest amplitude (m/s^2, within tol) at which shake() slips by threshold_m (DROP_M:
  the cube is lost), by bisection in [lo, hi]; inf when even hi holds. Assumes slipping is
  monotonic in the amplitude."""
  ref = reference(sh, d0, freq_hz, cycles)
  slips = lambda a: shake(sh, d0, a, freq_hz, cycles, ref).slipped(threshold_m)
  if not slips(hi):
    return float("inf")
  while hi - lo > tol:
    mid = 0.5 * (lo + hi)
    lo, hi = (lo, mid) if slips(mid) else (mid, hi)
  return 0.5 * (lo + hi)
