"""Scene parameters (config.SceneParamsConfig) applied to a loaded scene, each with one owner:

  support_offset_m  the `support` geom's height (and the dock scene's drawn `dock` box)
                    -> Scene.support_z_task, the cube's rest height in qpos0 and home_qpos
  cube_edge_m       the `cube` geom's size, bounding sphere and box, its free joint's rotational
                    dof length, the inertia -> Scene.cube_half_m, the rest height
  cube_mass_kg      the `cube` body's mass and inertia
  cube_friction     the sliding entries of the gripper-cube contact pairs (CUBE_GRIPPER_PAIRS)

A changed mass or edge also sets what compiling the MJCF with it would: the subtree masses, the
cube's inverse weights (which scale its contacts' softness), dof_M0 and the model's mean
inertia (which scales the solver tolerance); tests/test_scene_params.py compares them with a
compiled MjSpec. The MJCF files are never copied or edited.

  model_fields(m, base, p)  the changed model fields, for `m` a mujoco.MjModel (NumPy) or an
                            mjx.Model (jax; the values of `p` may then be traced, so per-episode
                            draws of these parameters can be applied inside jit)
  set_c_fields / set_mjx_fields   write them into a C model copy / return a new mjx.Model
  with_params(base, p)      the Scene with a modified copy of its C model (before
                            mjx.put_model) and its placement moved; `base` itself when every
                            parameter is the MJCF's (bit for bit the scene as loaded)
  check(name, p, ...)       the model-dependent validation (gripper opening, arm reach), one-line
                            errors naming the fix; config.SceneParamsConfig.validate checks the rest
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import mujoco
import numpy as np

from dockgrasp_mjx import config
from dockgrasp_mjx.physics import kinematics, scene as scene_lib

# The gripper-cube pairs of assets/mjcf/contacts.xml whose sliding friction cube_friction sets.
CUBE_GRIPPER_PAIRS = ("pad_left_cube", "pad_right_cube", "palm_cube")
# MuJoCo's friction cones by the names of config.CONES (SolverConfig.cone; the shaker's variants).
CONE_TYPES = {
  "pyramidal": mujoco.mjtCone.mjCONE_PYRAMIDAL,
  "elliptic": mujoco.mjtCone.mjCONE_ELLIPTIC,
}
# MuJoCo's constraint solvers by the names of config.SOLVERS (SolverConfig.solver).
SOLVER_TYPES = {"newton": mujoco.mjtSolver.mjSOL_NEWTON, "cg": mujoco.mjtSolver.mjSOL_CG}
# Gripper geoms that collide (contacts.xml): the lowest of them at the home pose bounds the cube's top.
GRIPPER_GEOMS = ("pad_left", "pad_right", "tip_left", "tip_right", "palm")
# Clearances of the validation (m).
OPEN_CLEARANCE_M = 0.01  # open pads' gap minus the cube edge, at least
HOME_CLEARANCE_M = 0.02  # the home gripper's lowest point above the cube's top, at least
REACH_MARGIN_M = 0.03  # kept from the arm's full reach (wrist to shoulder)
_SQRT3 = math.sqrt(3.0)


# -- model fields --------------------------------------------------------------------------------
def set_at(a, idx, value):
  """`a` with `a[idx] = value`: a new NumPy array, or jax's functional update."""
  if isinstance(a, np.ndarray):
    a = a.copy()
    a[idx] = value
    return a
  return a.at[idx].set(value)


def _add(a, idx, value):
  if isinstance(a, np.ndarray):
    a = a.copy()
    a[idx] += value
    return a
  return a.at[idx].add(value)


def _has(m, name: str) -> bool:
  """Whether the model `m` (mujoco.MjModel or mjx.Model) has the field `name`."""
  if isinstance(m, mujoco.MjModel):
    return hasattr(m, name)
  return name in {f.name for f in dataclasses.fields(m)}


def model_fields(m, base: scene_lib.Scene, p) -> dict[str, Any]:
  """The model fields that the scene parameters `p` change, from the MJCF's values in base.m.

  Args:
    m: the model to take the unchanged entries from: a mujoco.MjModel (NumPy arrays) or an
      mjx.Model (jax arrays) of base's scene.
    base: the scene as loaded (scene.load_scene): the MJCF's values and the ids.
    p: support_offset_m, cube_edge_m, cube_mass_kg and cube_friction as attributes (a
      config.SceneParamsConfig; None = the MJCF's); floats, or jax scalars where `m` is an
      mjx.Model.

  Returns:
    field name -> new value; "stat.meaninertia" and "stat.meanmass" are fields of m.stat. Fields
    of parameters left at None are not in it (an offset of 0 rewrites the support's height
    unchanged), nor fields that `m` does not have (an mjx.Model has no dof_length).
  """
  m0 = base.m
  out: dict[str, Any] = {}
  support = base.geom["support"]
  offset = p.support_offset_m
  out["geom_pos"] = set_at(m.geom_pos, (support, 2), m0.geom_pos[support, 2] + offset)
  dock = mujoco.mj_name2id(m0, mujoco.mjtObj.mjOBJ_GEOM, "dock")
  if dock >= 0:  # a drawn quay under the support plane (the dock scene's) moves with it
    out["geom_pos"] = set_at(out["geom_pos"], (dock, 2), m0.geom_pos[dock, 2] + offset)
  half0 = base.cube_half_m
  half = half0 if p.cube_edge_m is None else 0.5 * p.cube_edge_m
  cz = base.cube_qpos + 2
  out["qpos0"] = set_at(m.qpos0, cz, m0.qpos0[cz] + offset + (half - half0))

  b, dof, g = base.cube_body, base.cube_dof, base.geom["cube"]
  if p.cube_edge_m is not None:
    out["geom_size"] = set_at(m.geom_size, g, half * np.ones(3))
    out["geom_rbound"] = set_at(m.geom_rbound, g, _SQRT3 * half)
    out["geom_aabb"] = set_at(m.geom_aabb, (g, slice(3, 6)), half * np.ones(3))
    if _has(m, "dof_length"):  # a C model's only (MJX does not use it)
      out["dof_length"] = set_at(m.dof_length, slice(dof + 3, dof + 6), _SQRT3 * half * np.ones(3))
  if p.cube_edge_m is not None or p.cube_mass_kg is not None:
    mass0 = float(m0.body_mass[b])
    mass = mass0 if p.cube_mass_kg is None else p.cube_mass_kg
    inertia = mass * (2.0 * half) ** 2 / 6.0  # a solid cube about its centre, each axis
    ones = np.ones(3)
    out["body_mass"] = set_at(m.body_mass, b, mass)
    out["body_inertia"] = set_at(m.body_inertia, b, inertia * ones)
    # The cube is a child of the world: its own subtree and the world's change.
    out["body_subtreemass"] = _add(_add(m.body_subtreemass, 0, mass - mass0), b, mass - mass0)
    # A free body alone in its tree: inverse weights 1/m and 1/I, mass-matrix diagonal m and I.
    invw = set_at(m.body_invweight0, (b, 0), 1.0 / mass)
    out["body_invweight0"] = set_at(invw, (b, 1), 1.0 / inertia)
    dofs_t, dofs_r = slice(dof, dof + 3), slice(dof + 3, dof + 6)
    inv = set_at(m.dof_invweight0, dofs_t, ones / mass)
    out["dof_invweight0"] = set_at(inv, dofs_r, ones / inertia)
    arm = m0.dof_armature
    m_diag = set_at(m.dof_M0, dofs_t, arm[dofs_t] + mass)
    out["dof_M0"] = set_at(m_diag, dofs_r, arm[dofs_r] + inertia)
    d_trace = 3.0 * (mass - mass0) + 3.0 * inertia - float(np.sum(m0.body_inertia[b]))
    out["stat.meaninertia"] = m0.stat.meaninertia + d_trace / m0.nv
    out["stat.meanmass"] = m0.stat.meanmass + (mass - mass0) / (m0.nbody - 1)
  if p.cube_friction is not None:
    pairs = np.array([m0.pair(n).id for n in CUBE_GRIPPER_PAIRS])
    out["pair_friction"] = set_at(
      m.pair_friction, (pairs[:, None], np.arange(2)[None, :]), p.cube_friction
    )
  return out


def set_c_fields(m: mujoco.MjModel, fields: dict[str, Any]) -> None:
  """Writes `model_fields(...)` into the C model `m` (in place: pass a copy)."""
  for name, value in fields.items():
    if name.startswith("stat."):
      setattr(m.stat, name[len("stat.") :], float(value))
    else:
      getattr(m, name)[...] = value


def set_mjx_fields(mx, fields: dict[str, Any]):
  """The mjx.Model `mx` with `model_fields(mx, ...)` (jittable: values may be traced)."""
  stat = {k[len("stat.") :]: v for k, v in fields.items() if k.startswith("stat.")}
  arrays = {k: v for k, v in fields.items() if not k.startswith("stat.")}
  if stat:
    arrays["stat"] = mx.stat.replace(**stat)
  return mx.replace(**arrays)


# -- the scene -------------------------------------------------------------------------------------
def cube_values(s: scene_lib.Scene) -> dict[str, float]:
  """The cube edge (m), mass (kg) and cube-gripper sliding friction that the scene `s`'s model
  holds (for the loaded scene: the MJCF's, which SceneParamsConfig's None stands for)."""
  pair = s.m.pair(CUBE_GRIPPER_PAIRS[0]).id
  return {
    "cube_edge_m": 2.0 * float(s.cube_half_m),
    "cube_mass_kg": float(s.m.body_mass[s.cube_body]),
    "cube_friction": float(s.m.pair_friction[pair, 0]),
  }


def run_values(sim: config.SimConfig) -> dict[str, float]:
  """Every scene parameter's value in a run (config.SCENE_PARAMETERS order): its
  SimConfig.scene_params where set, else the MJCF's (cube_values of the loaded scene)."""
  mjcf = cube_values(scene_lib.load_scene(sim.scene))
  p = sim.scene_params
  out = {"support_offset_m": float(p.support_offset_m)}
  for name in config.SCENE_PARAMETERS[1:]:
    v = getattr(p, name)
    out[name] = float(mjcf[name] if v is None else v)
  return out


def with_params(base: scene_lib.Scene, p: config.SceneParamsConfig) -> scene_lib.Scene:
  """`base` with the scene parameters `p`: a modified copy of its C model, the support height
  and cube half-edge it reports, and the cube's rest height in its home state. `base` itself when
  every parameter is the MJCF's. Validate first (check); this only applies."""
  if p.is_default:
    return base
  m = _copy(base.m)
  fields = model_fields(m, base, p)
  set_c_fields(m, fields)
  home = base.home_qpos.copy()
  cz = base.cube_qpos + 2
  home[cz] = m.qpos0[cz]
  return dataclasses.replace(
    base,
    m=m,
    support_z_task=base.support_z_task + p.support_offset_m,
    cube_half_m=base.cube_half_m if p.cube_edge_m is None else 0.5 * p.cube_edge_m,
    home_qpos=home,
  )


def _copy(m: mujoco.MjModel) -> mujoco.MjModel:
  import copy

  return copy.copy(m)  # MjModel's copy is a full copy of the model (mj_copyModel)


@scene_lib.derived_cache
def load(name: str, p: config.SceneParamsConfig = config.SceneParamsConfig()) -> scene_lib.Scene:
  """The scene `name` with the parameters `p` (cached; treat its model as read-only)."""
  return with_params(scene_lib.load_scene(name), p)


# -- validation ------------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class Geometry:
  """Numbers of the MJCF's arm and gripper that bound the scene parameters (from the model).

  Attributes:
    open_gap_m: free width between the finger pads fully open (FINGER_OPEN_RAD), m.
    closed_gap_m: free width between the pads with the fingers at 0 (closed), m.
    home_low_z_task: lowest point of the gripper's collision geoms at the home pose, task z, m.
    wrist_above_grasp_m: the wrist pitch joint above the grasp centre with the gripper pointing
      down, m (it stays on the approach axis for any gripper yaw).
    shoulder_radius_m, shoulder_z_m: the shoulder joint's distance from the azimuth axis and
      height in the arm base frame, m.
    reach_max_m: the largest shoulder-to-wrist distance over the elbow's range, m.
  """

  open_gap_m: float
  closed_gap_m: float
  home_low_z_task: float
  wrist_above_grasp_m: float
  shoulder_radius_m: float
  shoulder_z_m: float
  reach_max_m: float


def _corners(m: mujoco.MjModel, d: mujoco.MjData, g: int) -> np.ndarray:
  """(k, 3) world points bounding geom g: a box's 8 corners, a sphere's 6 extreme points."""
  size, pos, rot = m.geom_size[g], d.geom_xpos[g], d.geom_xmat[g].reshape(3, 3)
  if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE:
    return pos + size[0] * np.concatenate([np.eye(3), -np.eye(3)])
  signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
  return pos + (signs * size) @ rot.T


def finger_gap_m(base: scene_lib.Scene, q_finger: float) -> float:
  """Free width between the two finger pads (their nearest points across the gripper) with both
  fingers at `q_finger` rad, m (from the model's kinematics)."""
  m = base.m
  d = mujoco.MjData(m)
  d.qpos[:] = base.home_qpos
  scene_lib.set_fingers(m, d.qpos, q_finger)
  mujoco.mj_kinematics(m, d)
  left, right = (d.geom_xpos[base.geom[g]] for g in ("pad_left", "pad_right"))
  across = (left - right) / np.linalg.norm(left - right)
  lo_left = np.min(_corners(m, d, base.geom["pad_left"]) @ across)
  hi_right = np.max(_corners(m, d, base.geom["pad_right"]) @ across)
  return float(lo_left - hi_right)


def opening_for(base: scene_lib.Scene, gap_m: float) -> float:
  """The smallest finger angle (rad, bisection in [0, FINGER_OPEN_RAD]) whose pad gap is at least
  `gap_m`; FINGER_OPEN_RAD when even the open gripper's is less."""
  lo, hi = 0.0, kinematics.FINGER_OPEN_RAD
  if finger_gap_m(base, hi) < gap_m:
    return hi
  for _ in range(40):
    mid = 0.5 * (lo + hi)
    lo, hi = (mid, hi) if finger_gap_m(base, mid) < gap_m else (lo, mid)
  return hi


def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
  """Rotation matrix of `angle` (rad) about the unit `axis` (Rodrigues; NumPy)."""
  x, y, z = axis
  k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
  return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * (k @ k)


@scene_lib.derived_cache
def geometry(name: str) -> Geometry:
  """The Geometry of the MJCF's scene `name` (cached)."""
  s = scene_lib.load_scene(name)
  m = s.m
  d = mujoco.MjData(m)
  d.qpos[:] = s.home_qpos
  mujoco.mj_kinematics(m, d)
  low = min(
    float(np.min((_corners(m, d, s.geom[g]) - s.task_pos) @ s.task_rot[:, 2]))
    for g in GRIPPER_GEOMS
  )
  wrist = d.xpos[m.body("wrist_link").id]
  wrist_above = float(np.linalg.norm(wrist - d.site_xpos[s.grasp_site]))
  c = s.chain  # link i's origin in link i-1's frame: 1 shoulder, 2 elbow, 4 wrist (pitch joint)
  shoulder = c.pos[0] + c.rot[0] @ c.pos[1]
  wrist_in_elbow = c.pos[3] + c.rot[3] @ c.pos[4]  # the roll axis carries it: roll-independent
  reach = 0.0
  for q in np.linspace(c.lower[2], c.upper[2], 2001):
    reach = max(
      reach, float(np.linalg.norm(c.pos[2] + c.rot[2] @ _rotation(c.axis[2], q) @ wrist_in_elbow))
    )
  return Geometry(
    open_gap_m=finger_gap_m(s, kinematics.FINGER_OPEN_RAD),
    closed_gap_m=finger_gap_m(s, 0.0),
    home_low_z_task=low,
    wrist_above_grasp_m=wrist_above,
    shoulder_radius_m=float(np.hypot(shoulder[0], shoulder[1])),
    shoulder_z_m=float(shoulder[2]),
    reach_max_m=reach,
  )


def offset_range(
  name: str,
  cube_edge_m: float,
  cube_region_x: tuple[float, float],
  cube_region_y: tuple[float, float],
  lift_m: float,
) -> tuple[float, float, str, str]:
  """(lowest, highest) support offset (m) the arm can work with, and why each bound holds.

  A rough but principled bound from the model's kinematics (Geometry): with the gripper pointing
  down, the wrist pitch joint sits wrist_above_grasp_m above the grasp centre, and it must stay
  within reach_max_m - REACH_MARGIN_M of the shoulder joint (shoulder_radius_m out from the
  azimuth axis towards the target) to grasp the cube at its rest height at the cube region's
  farthest corner (the lowest bound) and to lift it there by `lift_m` (the success lift; the
  highest bound). The cube's top must also stay HOME_CLEARANCE_M below the gripper's lowest point
  at the home pose, where every episode starts (the highest bound if lower). The elbow's folding
  limit and the joint limits of the shoulder and wrist are not modelled; the arm base's calm trim
  (~1e-3 rad) is neglected.
  """
  s = scene_lib.load_scene(name)
  geo = geometry(name)
  half = 0.5 * cube_edge_m
  rho = max(math.hypot(x, y) for x in cube_region_x for y in cube_region_y)
  horiz = rho - geo.shoulder_radius_m
  reach = geo.reach_max_m - REACH_MARGIN_M
  home_hi = geo.home_low_z_task - HOME_CLEARANCE_M - (s.support_z_task + cube_edge_m)
  home_why = (
    f"the cube's top must stay {HOME_CLEARANCE_M} m below the open gripper's lowest point at the "
    f"home pose ({geo.home_low_z_task:.3f} m in the task frame), where episodes start"
  )
  if horiz >= reach:
    nan = float("nan")
    why = (
      f"the cube region's farthest corner ({rho:.3f} m from the azimuth axis) is beyond the "
      f"arm's reach at any height"
    )
    return nan, nan, why, why
  vert = math.sqrt(reach**2 - horiz**2)
  base_z = s.support_z_task + half + geo.wrist_above_grasp_m - geo.shoulder_z_m
  lo = -vert - base_z
  reach_hi = vert - base_z - lift_m
  reach_why = (
    f"with the gripper pointing down at the cube region's farthest corner ({rho:.3f} m out) the "
    f"wrist must stay within the arm's reach ({geo.reach_max_m:.3f} m from the shoulder over the "
    f"elbow's range, from the model, less {REACH_MARGIN_M} m)"
  )
  lo_why = reach_why + " to grasp the cube at its rest height"
  if reach_hi < home_hi:
    return lo, reach_hi, lo_why, reach_why + f" to lift it {lift_m} m"
  return lo, home_hi, lo_why, home_why


def check(
  name: str,
  p: config.SceneParamsConfig,
  cube_region_x: tuple[float, float],
  cube_region_y: tuple[float, float],
  lift_m: float,
  names: dict[str, str] | None = None,
) -> None:
  """Raises ValueError (one line that names the fix) where `p` does not fit the arm and gripper
  of the scene `name`: a cube wider than the open gripper or narrower than the closed one, a
  support offset out of offset_range. Nothing to check (nothing loaded) when `p` is the MJCF's.
  `names`: how the errors name a field (default "scene_params.<field>"; a range's end, say)."""
  if p.is_default:
    return
  names = names or {}
  edge_name = names.get("cube_edge_m", "scene_params.cube_edge_m")
  offset_name = names.get("support_offset_m", "scene_params.support_offset_m")
  geo = geometry(name)
  half0 = scene_lib.load_scene(name).cube_half_m
  edge = 2.0 * half0 if p.cube_edge_m is None else p.cube_edge_m
  if p.cube_edge_m is not None:
    widest = geo.open_gap_m - OPEN_CLEARANCE_M
    if edge > widest:
      raise ValueError(
        f"{edge_name} = {edge} m does not fit between the open finger pads "
        f"({geo.open_gap_m:.3f} m apart at {kinematics.FINGER_OPEN_RAD:.3f} rad, from the model) "
        f"with {OPEN_CLEARANCE_M} m to spare; use an edge <= {widest:.3f} m"
      )
    if edge <= geo.closed_gap_m:
      raise ValueError(
        f"{edge_name} = {edge} m is narrower than the closed finger pads' gap "
        f"({geo.closed_gap_m:.4f} m, from the model): the gripper cannot squeeze it; use an edge "
        f"> {geo.closed_gap_m:.4f} m"
      )
  lo, hi, lo_why, hi_why = offset_range(name, edge, cube_region_x, cube_region_y, lift_m)
  o = p.support_offset_m
  if math.isnan(lo):
    raise ValueError(f"the cube region cannot be reached: {lo_why}; move cube_region_x inwards")
  if o < lo:
    raise ValueError(
      f"{offset_name} = {o} m puts the cube out of the arm's reach: {lo_why} "
      f"(a rough bound); use an offset >= {lo:.3f} m"
    )
  if o > hi:
    raise ValueError(
      f"{offset_name} = {o} m is too high for a {edge} m cube: {hi_why} (a rough "
      f"bound); use an offset <= {hi:.3f} m"
    )
