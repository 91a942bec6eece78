"""Loading the MJCF scenes and placing them in one task frame (docs/design.md §2).

`load_scene(name)` returns the compiled C model with:
  - the arm at its home pose (grasp centre above the cube region, pointing down, fingers open),
  - in a floating scene (the dock), the hull at its calm-water equilibrium (draft and trim from
    hydro.py),
  - in a fixed-base scene (the static training scene), the arm base at exactly its floating
    scene's calm-water base pose,
and the name -> index lookups every other module needs.

The scenes are the table SCENES (name -> SceneFile); an environment with a scene of its own adds
it with `register(name, SceneFile(...))` where its module is imported (envs/registry.py imports
an environment before its configs are checked). What a scene's MJCF must name: the bodies
"arm_base" and "cube" (free joint "cube", geom "cube"), the geoms "support", "pad_left",
"pad_right", "palm", "tip_left", "tip_right", the site "grasp_center", the arm and finger joints
and actuators of kinematics.py; a floating scene the body and free joint "hull"; a fixed-base
scene the bodies "pedestal" and "arm_slot_0" (the arm's mount, placed here).
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import functools
import pathlib

import jax
import mujoco
import numpy as np

from dockgrasp_mjx import resources
from dockgrasp_mjx.physics import hydro, kinematics

ASSETS = resources.mjcf_dir()


@dataclasses.dataclass(frozen=True)
class SceneFile:
  """One scene of the table SCENES.

  Attributes:
    file: its MJCF, a file name in the MJCF folder (ASSETS).
    floating: the arm rides the wave-driven hull (free joint "hull"); False: a fixed base.
    base_from: a fixed-base scene's floating scene, whose calm-water arm-base pose it copies (so
      that one task frame serves both).
  """

  file: str
  floating: bool = True
  base_from: str = ""


SCENES: dict[str, SceneFile] = {
  "static": SceneFile("scene_static.xml", floating=False, base_from="dock"),
  "dock": SceneFile("scene_dock.xml"),
}


def register(name: str, scene: SceneFile) -> None:
  """Adds scene `name` to SCENES (an environment's own scene; replacing one drops what was
  loaded of it). ValueError: a fixed-base scene without a registered floating `base_from`."""
  if not scene.floating:
    ref = SCENES.get(scene.base_from)
    if ref is None or not ref.floating:
      have = ", ".join(n for n, s in SCENES.items() if s.floating)
      raise ValueError(
        f"fixed-base scene {name!r} needs base_from = a registered floating scene "
        f"(got {scene.base_from!r}; floating scenes: {have})"
      )
  replaced = name in SCENES
  SCENES[name] = scene
  if replaced:
    _clear_caches()


def get(name: str) -> SceneFile:
  """SCENES[name]; ValueError naming the registered scenes."""
  if name not in SCENES:
    raise ValueError(f"unknown scene {name!r}; valid: {', '.join(SCENES)}")
  return SCENES[name]


def check(sim) -> None:
  """The checks of a config.SimConfig against the scene table: its scene is registered and
  randomised seas or currents only where the scene floats; ValueError with one line."""
  floating = get(sim.scene).floating  # an unknown name raises here
  if sim.randomize.active and not floating:
    raise ValueError(
      f"randomize (sea states / current) needs a floating scene such as 'dock'; the "
      f"{sim.scene} scene has no waves or hull"
    )


# Home grasp-centre position in the task frame (m) and yaw (rad): 0.25 m above a cube in the
# middle of the reset region.
HOME_GRASP_TASK = (0.85, 0.0, -0.30)
HOME_YAW = 0.0
# The cube starts this far into its support, so the contact is active from the first step in
# both MJX and C MuJoCo (at exactly zero distance MJX detects none and the cube drops 0.25 mm).
CUBE_START_PENETRATION_M = 1e-4


@dataclasses.dataclass(frozen=True)
class Scene:
  """A compiled scene and its lookups.

  Attributes:
    name: its SCENES name ("static", "dock", ...).
    m: the C MuJoCo model (its qpos0 holds the hull at calm equilibrium and the cube centred).
    chain: arm kinematic constants.
    task_pos: (3,) task-frame origin in the world (the calm-water arm base position), m.
    task_rot: (3, 3) task-frame axes in the world (gravity-aligned; x outboard).
    support_z_task: height of the support surface (dock top / plane) in the task frame, m.
    cube_half_m: half the cube's edge, m (assets/mjcf/cube.xml).
    home_q: (6,) arm joint angles of the home pose, rad.
    home_qpos: (nq,) qpos of the home state (arm home, fingers open, hull calm, cube centred).
    equilibrium: (z m, roll rad, pitch rad) of the hull origin in calm water (dock scene; the
      values the static scene copies).
    hull_body: body id of the hull (-1 in the static scene).
    hull_qpos: qpos address of the hull free joint (-1 in the static scene).
    hull_dof: dof address of the hull free joint (-1 in the static scene).
    cube_body, cube_qpos, cube_dof: the cube's body id and free-joint addresses.
    arm_base_body: body id of the arm base.
    arm_qpos, arm_dof: (6,) addresses of the arm joints.
    finger_qpos: (2,) qpos addresses of the finger joints.
    arm_act, finger_act: actuator ids.
    grasp_site: site id of the grasp centre.
    geom: name -> geom id for the contact geoms.
    floating_mass: mass of hull + arm + gripper, kg.
  """

  name: str
  m: mujoco.MjModel
  chain: kinematics.ArmChain
  task_pos: np.ndarray
  task_rot: np.ndarray
  support_z_task: float
  cube_half_m: float
  home_q: np.ndarray
  home_qpos: np.ndarray
  equilibrium: tuple[float, float, float]
  hull_body: int
  hull_qpos: int
  hull_dof: int
  cube_body: int
  cube_qpos: int
  cube_dof: int
  arm_base_body: int
  arm_qpos: np.ndarray
  arm_dof: np.ndarray
  finger_qpos: np.ndarray
  arm_act: np.ndarray
  finger_act: np.ndarray
  grasp_site: int
  geom: dict
  floating_mass: float

  @property
  def floating(self) -> bool:
    return self.hull_body >= 0


def _home_ik(chain: kinematics.ArmChain):
  """jit(q0, target_p, target_r) -> (IK joints, their grasp position) of `chain`: one compiled
  program for the scene's three home-pose solves (eager, each solve compiled its ~30 small ops
  and the scan anew)."""

  @jax.jit
  def solve(q0, target_p, target_r):
    q = kinematics.solve_ik(chain, q0, target_p, target_r, iterations=60)
    return q, kinematics.forward(chain, q)[0]

  return solve


def _home_q(ik, base_rot_task: np.ndarray = np.eye(3)) -> np.ndarray:
  """Arm joints putting the grasp centre at HOME_GRASP_TASK pointing down in the task frame.

  base_rot_task: rotation of the arm base in the task frame (the hull's calm trim tilts it).
  """
  q0 = np.array([0.0, 0.3, 0.0, 0.0, 0.3, 0.0], np.float32)
  target_p = base_rot_task.T @ np.array(HOME_GRASP_TASK)
  target_r = base_rot_task.T @ np.asarray(kinematics.top_grasp_rotation(np.float32(HOME_YAW)))
  q, p = ik(q0, target_p.astype(np.float32), target_r.astype(np.float32))
  if np.linalg.norm(np.asarray(p) - target_p) > 1e-3:
    raise RuntimeError(f"home pose unreachable: IK reached {p}")
  return np.asarray(q, dtype=np.float64)


def _set_arm(m: mujoco.MjModel, qpos: np.ndarray, q: np.ndarray) -> None:
  """Writes the arm joints `q` and open fingers into `qpos`.

  (m.qpos0 of hinges must stay 0: MuJoCo measures hinge angles from qpos0.)
  """
  for name, qi in zip(kinematics.ARM_JOINTS, q):
    qpos[m.joint(name).qposadr[0]] = qi
  set_fingers(m, qpos, kinematics.FINGER_OPEN_RAD)


def set_fingers(m: mujoco.MjModel, qpos: np.ndarray, q) -> None:
  """Writes finger angle(s) `q` (rad; one or one per finger) into `qpos`, and the same into the
  pads' hinges, which the linkage holds at their fingers' angles."""
  qpos[[m.joint(j).qposadr[0] for j in kinematics.FINGER_JOINTS]] = q
  pads = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in kinematics.PAD_JOINTS]
  qpos[m.jnt_qposadr[[i for i in pads if i >= 0]]] = q  # none if the model's pads are fixed


def _hull_equilibrium(
  file: str, home_q: np.ndarray
) -> tuple[mujoco.MjModel, tuple[float, float, float]]:
  """The floating scene `file` with its hull at calm equilibrium in qpos0, and (z, roll, pitch)."""
  m = mujoco.MjModel.from_xml_path(str(ASSETS / file))
  hull = m.body("hull").id
  adr = m.joint("hull").qposadr[0]
  d = mujoco.MjData(m)
  _set_arm(m, d.qpos, home_q)
  d.qpos[adr : adr + 7] = [0, 0, 0, 1, 0, 0, 0]
  mujoco.mj_forward(m, d)
  mass = float(m.body_subtreemass[hull])
  com = d.subtree_com[hull].copy()
  # The simulator's 2 buoyancy points per hull; HullConfig.buoyancy_samples = 8 or 24 moves this
  # equilibrium by < 1e-6 rad in pitch (measured), so one scene serves every setting.
  z, roll, pitch = hydro.calm_equilibrium(hydro.HullParams(), mass, com)
  m.qpos0[adr : adr + 3] = [0.0, 0.0, z]  # free joints: qpos0 is the absolute initial pose
  m.qpos0[adr + 3 : adr + 7] = hydro.euler_rp_to_quat(roll, pitch)
  return m, (z, roll, pitch)


_DERIVED_CACHES: list = []  # functools caches of what other modules build from loaded scenes


def derived_cache(fn):
  """functools.cache for a function of loaded scenes (scene_params.load, ...), emptied with the
  scene cache when the MJCF folder changes (mjcf_from)."""
  cached = functools.cache(fn)
  _DERIVED_CACHES.append(cached)
  return cached


def _clear_caches() -> None:
  _load.cache_clear()
  _calm_base.cache_clear()
  for c in _DERIVED_CACHES:
    c.cache_clear()


@contextlib.contextmanager
def mjcf_from(path):
  """Scenes loaded inside come from the MJCF folder `path` (a model variant, e.g. a study's),
  with the same file names as assets/mjcf/; the caches of loaded scenes (and of what is derived
  from them, derived_cache) are emptied on entry and exit. Envs and Sims built inside keep their
  models afterwards."""
  global ASSETS
  old = ASSETS
  ASSETS = pathlib.Path(path)
  _clear_caches()
  try:
    yield
  finally:
    ASSETS = old
    _clear_caches()


@functools.cache
def _load(name: str) -> Scene:
  # The scene's few jax computations (home-pose IK) run on the CPU: on a GPU each would be a GPU
  # program compiled at startup for a result that is numpy anyway.
  with jax.default_device(jax.local_devices(backend="cpu")[0]):
    return _build(name)


@dataclasses.dataclass(frozen=True)
class _CalmBase:
  """A floating scene at calm equilibrium with the arm at home: what its fixed-base scenes copy."""

  m: mujoco.MjModel  # its hull at equilibrium in qpos0
  chain: kinematics.ArmChain
  home_q: np.ndarray
  equilibrium: tuple[float, float, float]
  base_pos: np.ndarray
  base_quat: np.ndarray


TASK_YAW = np.pi / 2  # arm_slot_0 on the hull at rest (yaw 0): arm +x along hull +y
TASK_ROT = np.array(
  [[np.cos(TASK_YAW), -np.sin(TASK_YAW), 0], [np.sin(TASK_YAW), np.cos(TASK_YAW), 0], [0, 0, 1.0]]
)


@functools.cache
def _calm_base(file: str) -> _CalmBase:
  chain = kinematics.ArmChain.from_model(mujoco.MjModel.from_xml_path(str(ASSETS / file)))
  # The calm trim depends on the arm's COM and the home pose on the trim: two fixed-point rounds
  # (the second changes roll by ~4e-6 rad).
  ik = _home_ik(chain)
  home_q = _home_q(ik)
  for _ in range(2):
    mdock, eq = _hull_equilibrium(file, home_q)
    ddock = mujoco.MjData(mdock)
    _set_arm(mdock, ddock.qpos, home_q)
    mujoco.mj_forward(mdock, ddock)
    base = mdock.body("arm_base").id
    home_q = _home_q(ik, TASK_ROT.T @ ddock.xmat[base].reshape(3, 3))
  mdock, eq = _hull_equilibrium(file, home_q)
  ddock = mujoco.MjData(mdock)
  _set_arm(mdock, ddock.qpos, home_q)
  mujoco.mj_forward(mdock, ddock)
  return _CalmBase(mdock, chain, home_q, eq, ddock.xpos[base].copy(), ddock.xquat[base].copy())


def _build(name: str) -> Scene:
  spec = get(name)
  calm = _calm_base(spec.file if spec.floating else get(spec.base_from).file)
  base_pos = calm.base_pos
  if spec.floating:
    m = copy.copy(calm.m)  # the cached calm model stays as its fixed-base scenes read it
  else:
    m = mujoco.MjModel.from_xml_path(str(ASSETS / spec.file))
    m.body_pos[m.body("pedestal").id] = base_pos
    m.body_quat[m.body("arm_slot_0").id] = calm.base_quat
    m.body_pos[m.body("arm_slot_0").id] = 0.0

  support = m.geom("support").id
  support_z_task = float(m.geom_pos[support][2] - base_pos[2])
  # Cube at rest at the centre of the reset region.
  cube_j = m.joint("cube")
  half = float(m.geom_size[m.geom("cube").id][2])
  cube_task = np.array([HOME_GRASP_TASK[0], 0.0, support_z_task + half - CUBE_START_PENETRATION_M])
  m.qpos0[cube_j.qposadr[0] : cube_j.qposadr[0] + 3] = base_pos + TASK_ROT @ cube_task
  m.qpos0[cube_j.qposadr[0] + 3 : cube_j.qposadr[0] + 7] = [1, 0, 0, 0]

  home_qpos = m.qpos0.copy()
  _set_arm(m, home_qpos, calm.home_q)

  floating = spec.floating
  arm_qpos = np.array([m.joint(j).qposadr[0] for j in kinematics.ARM_JOINTS])
  return Scene(
    name=name,
    m=m,
    chain=calm.chain,
    task_pos=base_pos,
    task_rot=TASK_ROT,
    support_z_task=support_z_task,
    cube_half_m=half,
    home_q=calm.home_q,
    home_qpos=home_qpos,
    equilibrium=calm.equilibrium,
    hull_body=m.body("hull").id if floating else -1,
    hull_qpos=int(m.joint("hull").qposadr[0]) if floating else -1,
    hull_dof=int(m.joint("hull").dofadr[0]) if floating else -1,
    cube_body=m.body("cube").id,
    cube_qpos=int(cube_j.qposadr[0]),
    cube_dof=int(cube_j.dofadr[0]),
    arm_base_body=m.body("arm_base").id,
    arm_qpos=arm_qpos,
    arm_dof=np.array([m.joint(j).dofadr[0] for j in kinematics.ARM_JOINTS]),
    finger_qpos=np.array([m.joint(j).qposadr[0] for j in kinematics.FINGER_JOINTS]),
    arm_act=np.array([m.actuator(j).id for j in kinematics.ARM_JOINTS]),
    finger_act=np.array([m.actuator(j).id for j in kinematics.FINGER_JOINTS]),
    grasp_site=m.site("grasp_center").id,
    geom={
      g: m.geom(g).id
      for g in ("pad_left", "pad_right", "palm", "cube", "support", "tip_left", "tip_right")
    },
    floating_mass=float(calm.m.body_subtreemass[calm.m.body("hull").id]),
  )


def load_scene(name: str) -> Scene:
  """The compiled scene `name` (SCENES: "static", "dock", ...); cached, so treat the model as
  read-only."""
  return _load(name)


def home_ctrl(s: Scene) -> np.ndarray:
  """(nu,) actuator targets holding the home pose with open fingers."""
  ctrl = np.zeros(s.m.nu)
  ctrl[s.arm_act] = s.home_q
  ctrl[s.finger_act] = kinematics.FINGER_OPEN_RAD
  return ctrl
