"""Tests of the MJCF scenes and dockgrasp_mjx.physics.scene / kinematics against the reference model.

Reference: shared/reference/mbzirc_model.md (§1 Oberon7 arm, §2 arm mount, §3 gripper, §4 hull).
The reference tables are transcribed below as literal numbers; the MJCF must reproduce them.
"""

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from dockgrasp_mjx import config
from dockgrasp_mjx.physics import hydro, kinematics, scene, scene_params
from dockgrasp_mjx.physics.mjx_import import mjx

ASSETS = scene.ASSETS
SCENES = ("static", "dock")

# Tolerances (named, in the units of the compared quantity).
TOL_TABLE = 1e-6  # positions (m), ranges (rad), damping, masses (kg), COMs (m), inertias (kg m^2)
TOL_ROT = 1e-5  # rotation-matrix entries / quaternion components (from rpy)
TOL_GRASP_Q0_M = 1e-3  # reference grasp-centre position at q = 0 (4-digit table)
TOL_GRASP_INIT_M = 2e-3  # reference grasp-centre position at shoulder = 0.5 (3-digit table)
TOL_PAD_SEP_M = 3e-3  # reference pad-centre separations (3-digit table)
TOL_FK = 1e-5  # kinematics.forward (float32) vs MuJoCo (float64)
TOL_SAME_POSE = 1e-9  # static vs dock arm-base pose (same float64 numbers)

# ------------------------------------------------------------------------------------------------
# Reference §1: Oberon7 joints: (joint, child body, origin xyz, origin rpy, axis, lower, upper,
# damping, DERIVED quat wxyz (4 digits)).
ARM_JOINT_TABLE = [
  (
    "azimuth",
    "shoulder_link",
    (0.0, 0.0, 0.0),
    (0.0, 0.0, 0.0),
    (0, 0, 1),
    -2.0944,
    2.0944,
    100.0,
    (1, 0, 0, 0),
  ),
  (
    "shoulder",
    "upper_arm",
    (0.06955, 0.00015, 0.01536),
    (1.570796, 0.0, 0.0),
    (0, 0, 1),
    -1.5707964,
    1.5707964,
    50.0,
    (0.7071, 0.7071, 0, 0),
  ),
  (
    "elbow",
    "elbow_link",
    (0.55616, -0.01229, 0.0),
    (0.0, 0.0, 0.0),
    (0, 0, 1),
    -1.5707964,
    1.04719758,
    50.0,
    (1, 0, 0, 0),
  ),
  (
    "roll",
    "forearm",
    (0.1349014, -0.1936267, 0.0),
    (1.570796, 0.0, 0.0),
    (0, 0, 1),
    -2.35619456,
    2.35619456,
    300.0,
    (0.7071, 0.7071, 0, 0),
  ),
  (
    "pitch",
    "wrist_link",
    (0.0, 0.0, 0.3159576062982343),
    (-1.570796, -1.570796, 0.0),
    (0, 0, 1),
    -1.5707964,
    1.5707964,
    10.0,
    (0.5, -0.5, -0.5, -0.5),
  ),
  (
    "wrist",
    "end_effector",
    (0.19304, 0.0, 0.0),
    (-1.570796, 0.0, 0.0),
    (1, 0, 0),
    -6.2832,
    6.2832,
    10.0,
    (0.7071, -0.7071, 0, 0),
  ),
]

# Reference §1 (arm links) and §3 (gripper links): body -> (mass, COM xyz, ixx, iyy, izz).
LINK_TABLE = {
  "arm_base": (9.674677, (-0.101581, -0.001371, -0.009781), (0.0511732, 0.0836772, 0.0958033)),
  "shoulder_link": (6.722252, (0.03967, 0.005441, 0.017383), (0.0425840, 0.0513258, 0.0295765)),
  "upper_arm": (12.444400, (0.312501, 0.017478, -2e-6), (0.0378234, 0.4114882, 0.4154209)),
  "elbow_link": (10.314509, (0.125269, -0.074675, 0.0), (0.0717198, 0.0724091, 0.1027618)),
  "forearm": (8.546262, (0.0, 0.0, 0.1579788), (0.0961794, 0.0961902, 0.0326840)),
  "wrist_link": (3.902424, (0.104016, 0.003308, -2.7e-5), (0.0104282, 0.0211537, 0.0205267)),
  "end_effector": (3.461146, (0.024426, 0.0, -1.4e-5), (0.00774522, 0.00536143, 0.00557056)),
  "finger_left": (
    0.879771,
    (0.025268, -0.001931, -7.9e-5),
    (0.000378331, 0.000886148, 0.000919231),
  ),
  "finger_tip_left": (1.125505, (0.027744, 0.017278, 0.0), (0.000611047, 0.00134903, 0.00121556)),
  "finger_tip_right": (1.125505, (0.027744, 0.017278, 0.0), (0.000611047, 0.00134903, 0.00121556)),
}

# Reference §3: finger joints (joint, body, origin, rpy, axis, lower, upper, damping).
FINGER_JOINT_TABLE = [
  (
    "finger_left",
    "finger_left",
    (0.0444267, 0.0391376, 0.0),
    (0.0, 0.0, 0.0),
    (0, 0, 1),
    0.0,
    1.047092831,
    5.0,
  ),
  (
    "finger_right",
    "finger_right",
    (0.0444267, -0.0391376, 0.0),
    (0.0, 0.0, 0.0),
    (0, 0, -1),
    0.0,
    1.047092831,
    5.0,
  ),
]
# Reference §3: the (locked) fingertip joints: body -> (origin in the finger frame, rpy).
FINGER_TIP_TABLE = {
  "finger_tip_left": ((0.06431, 0.0, 0.0), (np.pi, 0.0, 0.0)),
  "finger_tip_right": ((0.06431, 0.0, 0.0), (0.0, 0.0, 0.0)),
}
# Reference §1 / §3 effort limits = actuator force ranges (oberon7_actuators.xml comment).
EFFORT = {
  "azimuth": 200,
  "shoulder": 5000,
  "elbow": 300,
  "roll": 1000,
  "pitch": 50,
  "wrist": 10,
  "finger_left": 30,
  "finger_right": 30,
}

# Reference §4 hull and §2 arm slot.
HULL_MASS = 727.247
HULL_INERTIA = (935.646, 1285.757, 2072.475)
ARM_SLOT_POS = (0.0, 1.7, 0.74)
ARM_SLOT_YAW = np.pi / 2
# Reference §1 / §3 DERIVED: arm 51.60 kg + gripper 7.472 kg = 59.08 kg.
ARM_PLUS_GRIPPER_MASS = 59.076222  # sum of the link table above, both fingers and both tips

EXPECTED_PAIRS = {
  frozenset(p)
  for p in (
    ("pad_left", "cube"),
    ("pad_right", "cube"),
    ("palm", "cube"),
    ("support", "cube"),
    ("support", "tip_left"),
    ("support", "tip_right"),
  )
}


def rpy_to_mat(rpy):
  """SDF convention: R = Rz(yaw) Ry(pitch) Rx(roll)."""
  r, p, y = rpy
  rx = np.array([[1, 0, 0], [0, np.cos(r), -np.sin(r)], [0, np.sin(r), np.cos(r)]])
  ry = np.array([[np.cos(p), 0, np.sin(p)], [0, 1, 0], [-np.sin(p), 0, np.cos(p)]])
  rz = np.array([[np.cos(y), -np.sin(y), 0], [np.sin(y), np.cos(y), 0], [0, 0, 1]])
  return rz @ ry @ rx


def quat_to_mat(q):
  out = np.zeros(9)
  mujoco.mju_quat2Mat(out, np.asarray(q, dtype=np.float64))
  return out.reshape(3, 3)


def same_quat(q1, q2, atol):
  q1, q2 = np.asarray(q1, float), np.asarray(q2, float)
  return np.allclose(q1, q2, atol=atol) or np.allclose(q1, -q2, atol=atol)


def raw_model(name):
  return mujoco.MjModel.from_xml_path(str(ASSETS / scene.SCENES[name].file))


def base_frame(m, d):
  b = m.body("arm_base").id
  return d.xpos[b].copy(), d.xmat[b].reshape(3, 3).copy()


def data_with_arm(name, q_arm=np.zeros(6), q_finger=0.0, linked=False):
  """C data of the loaded scene at its home state with the given arm/finger joint angles; the
  pads' hinges at 0 (the SDF's rigid pads) or, `linked`, at the fingers' angles (the linkage)."""
  s = scene.load_scene(name)
  d = mujoco.MjData(s.m)
  d.qpos[:] = s.home_qpos
  d.qpos[s.arm_qpos] = q_arm
  scene.set_fingers(s.m, d.qpos, q_finger)
  if not linked:
    d.qpos[[s.m.joint(j).qposadr[0] for j in kinematics.PAD_JOINTS]] = 0.0
  mujoco.mj_forward(s.m, d)
  return s, d


# ------------------------------------------------------------------------------------------------
# Loading


@pytest.mark.parametrize("name", SCENES)
def test_scene_loads_in_c_mujoco(name):
  m = raw_model(name)
  d = mujoco.MjData(m)
  mujoco.mj_step(m, d)
  assert np.all(np.isfinite(d.qpos))
  s = scene.load_scene(name)
  assert s.name == name
  assert s.floating == (name == "dock")
  assert s.m.nq == m.nq and s.m.nbody == m.nbody and s.m.nu == m.nu == 8
  assert s.home_qpos.shape == (m.nq,)
  d = mujoco.MjData(s.m)
  d.qpos[:] = s.home_qpos
  d.ctrl[:] = scene.home_ctrl(s)
  mujoco.mj_step(s.m, d)
  assert np.all(np.isfinite(d.qpos))
  with pytest.raises(ValueError, match="static"):
    scene.load_scene("boat")


@pytest.fixture(scope="module")
def jit_mjx_step():
  return jax.jit(mjx.step)


@pytest.mark.parametrize("name", SCENES)
def test_scene_loads_in_mjx(name, jit_mjx_step):
  s = scene.load_scene(name)
  mx = mjx.put_model(s.m, impl="jax")
  dx = mjx.make_data(s.m, impl="jax")
  np.testing.assert_allclose(dx.qpos, s.m.qpos0, atol=1e-6)
  dx = dx.replace(
    qpos=jnp.asarray(s.home_qpos, jnp.float32), ctrl=jnp.asarray(scene.home_ctrl(s), jnp.float32)
  )
  dx1 = jit_mjx_step(mx, dx)
  qpos = np.asarray(dx1.qpos)
  assert np.all(np.isfinite(qpos))
  np.testing.assert_allclose(float(dx1.time), s.m.opt.timestep, rtol=1e-6)
  # One step of C MuJoCo from the same state gives (nearly) the same qpos.
  d = mujoco.MjData(s.m)
  d.qpos[:] = s.home_qpos
  d.ctrl[:] = scene.home_ctrl(s)
  mujoco.mj_step(s.m, d)
  np.testing.assert_allclose(qpos, d.qpos, atol=1e-5)


# ------------------------------------------------------------------------------------------------
# Reference tables


@pytest.mark.parametrize("name", SCENES)
def test_arm_joint_table_matches_reference(name):
  m = scene.load_scene(name).m
  for joint, body, xyz, rpy, axis, lo, hi, damping, quat_ref in ARM_JOINT_TABLE:
    j, b = m.joint(joint), m.body(body)
    assert j.type[0] == mujoco.mjtJoint.mjJNT_HINGE, joint
    assert m.jnt_bodyid[j.id] == b.id, joint  # the joint moves the reference's child link
    np.testing.assert_allclose(j.axis, axis, atol=TOL_TABLE, err_msg=joint)
    np.testing.assert_allclose(
      j.pos, 0.0, atol=TOL_TABLE, err_msg=joint
    )  # child frame = joint frame
    np.testing.assert_allclose(b.pos, xyz, atol=TOL_TABLE, err_msg=joint)
    np.testing.assert_allclose(quat_to_mat(b.quat), rpy_to_mat(rpy), atol=TOL_ROT, err_msg=joint)
    assert same_quat(b.quat, quat_ref, atol=1e-4), (joint, b.quat, quat_ref)
    assert m.jnt_limited[j.id], joint
    np.testing.assert_allclose(j.range, (lo, hi), atol=TOL_TABLE, err_msg=joint)
    np.testing.assert_allclose(m.dof_damping[j.dofadr[0]], damping, atol=TOL_TABLE, err_msg=joint)
    np.testing.assert_allclose(
      m.actuator(joint).forcerange, (-EFFORT[joint], EFFORT[joint]), atol=TOL_TABLE, err_msg=joint
    )
  # The chain is a serial chain: parent of each link is the previous one.
  bodies = ["arm_base"] + [row[1] for row in ARM_JOINT_TABLE]
  for parent, child in zip(bodies[:-1], bodies[1:]):
    assert m.body_parentid[m.body(child).id] == m.body(parent).id, child


@pytest.mark.parametrize("name", SCENES)
def test_link_inertials_match_reference(name):
  m = scene.load_scene(name).m
  for body, (mass, com, diag) in LINK_TABLE.items():
    b = m.body(body)
    # A fingertip's SDF mass includes its pad, a body of its own on the pad's hinge here.
    pad = m.body(body.replace("finger_tip", "pad_body")).mass[0] if "finger_tip" in body else 0.0
    np.testing.assert_allclose(b.mass + pad, mass, atol=TOL_TABLE, err_msg=body)
    np.testing.assert_allclose(b.ipos, com, atol=TOL_TABLE, err_msg=body)
    assert same_quat(b.iquat, (1, 0, 0, 0), atol=TOL_ROT), body  # principal axes = link axes
    np.testing.assert_allclose(b.inertia, diag, atol=TOL_TABLE, err_msg=body)
  # Right finger: the y-mirror of the left one (reference §3: "right finger is y-mirrored").
  left, right = m.body("finger_left"), m.body("finger_right")
  np.testing.assert_allclose(right.mass, left.mass, atol=TOL_TABLE)
  np.testing.assert_allclose(right.ipos, left.ipos * np.array([1, -1, 1]), atol=TOL_TABLE)
  np.testing.assert_allclose(right.inertia, left.inertia, atol=TOL_TABLE)
  # Arm + gripper mass (reference DERIVED 59.08 kg).
  base = m.body("arm_base").id
  np.testing.assert_allclose(m.body_subtreemass[base], ARM_PLUS_GRIPPER_MASS, atol=TOL_TABLE)
  np.testing.assert_allclose(m.body_subtreemass[base], 59.08, atol=0.01)


@pytest.mark.parametrize("name", SCENES)
def test_gripper_joint_table_matches_reference(name):
  m = scene.load_scene(name).m
  ee = m.body("end_effector").id
  for joint, body, xyz, rpy, axis, lo, hi, damping in FINGER_JOINT_TABLE:
    j, b = m.joint(joint), m.body(body)
    assert j.type[0] == mujoco.mjtJoint.mjJNT_HINGE, joint
    assert m.jnt_bodyid[j.id] == b.id and m.body_parentid[b.id] == ee, joint
    np.testing.assert_allclose(j.axis, axis, atol=TOL_TABLE, err_msg=joint)
    np.testing.assert_allclose(b.pos, xyz, atol=TOL_TABLE, err_msg=joint)
    np.testing.assert_allclose(quat_to_mat(b.quat), rpy_to_mat(rpy), atol=TOL_ROT, err_msg=joint)
    np.testing.assert_allclose(j.range, (lo, hi), atol=TOL_TABLE, err_msg=joint)
    np.testing.assert_allclose(m.dof_damping[j.dofadr[0]], damping, atol=TOL_TABLE, err_msg=joint)
    np.testing.assert_allclose(
      m.actuator(joint).forcerange, (-EFFORT[joint], EFFORT[joint]), atol=TOL_TABLE, err_msg=joint
    )
  for tip, (xyz, rpy) in FINGER_TIP_TABLE.items():
    b = m.body(tip)
    finger = tip.replace("finger_tip", "finger")
    assert m.body_parentid[b.id] == m.body(finger).id, tip
    assert m.body_jntnum[b.id] == 0, tip  # locked tip joints (lower = upper = 0): welded
    np.testing.assert_allclose(b.pos, xyz, atol=TOL_TABLE, err_msg=tip)
    np.testing.assert_allclose(quat_to_mat(b.quat), rpy_to_mat(rpy), atol=TOL_ROT, err_msg=tip)
  # Contact pads: reference §3 collision_1 = box 0.03 x 0.005 x 0.038 at (0.073, 0.0348, 0) in the
  # fingertip's frame, here at hinge angle 0: each on a hinge (axis parallel to the finger joint's,
  # through the pad's inner face) tied to the finger's angle (the parallel linkage).
  for side in ("left", "right"):
    g, b = m.geom(f"pad_{side}"), m.body(f"pad_body_{side}")
    assert g.type[0] == mujoco.mjtGeom.mjGEOM_BOX and g.bodyid[0] == b.id
    assert m.body_parentid[b.id] == m.body(f"finger_tip_{side}").id
    np.testing.assert_allclose(b.quat, (1, 0, 0, 0), atol=TOL_TABLE)
    np.testing.assert_allclose(g.size, (0.015, 0.0025, 0.019), atol=TOL_TABLE, err_msg=side)
    np.testing.assert_allclose(b.pos + g.pos, (0.073, 0.0348, 0.0), atol=TOL_TABLE, err_msg=side)
    np.testing.assert_allclose(b.pos[1], 0.0348 - 0.0025, atol=TOL_TABLE)  # the inner face
    hinge = m.joint(f"pad_hinge_{side}")
    assert m.jnt_bodyid[hinge.id] == b.id and not m.jnt_limited[hinge.id]
    np.testing.assert_allclose(hinge.axis, (0, 0, 1), atol=TOL_TABLE)
    link = m.equality(f"pad_link_{side}")
    assert (link.obj1id[0], link.obj2id[0]) == (hinge.id, m.joint(f"finger_{side}").id)
  # Gripper total mass (reference DERIVED 7.472 kg).
  np.testing.assert_allclose(m.body_subtreemass[ee], 7.472, atol=1e-3)


def test_hull_matches_reference():
  for m in (raw_model("dock"), scene.load_scene("dock").m):
    hull = m.body("hull")
    assert m.body_parentid[hull.id] == 0
    j = m.joint("hull")
    assert j.type[0] == mujoco.mjtJoint.mjJNT_FREE and m.jnt_bodyid[j.id] == hull.id
    assert m.body_jntnum[hull.id] == 1
    np.testing.assert_allclose(hull.mass, HULL_MASS, atol=TOL_TABLE)
    np.testing.assert_allclose(hull.inertia, HULL_INERTIA, atol=TOL_TABLE)
    np.testing.assert_allclose(hull.ipos, 0.0, atol=TOL_TABLE)  # COM at the origin
    assert same_quat(hull.iquat, (1, 0, 0, 0), atol=TOL_ROT)
    slot = m.body("arm_slot_0")
    assert m.body_parentid[slot.id] == hull.id
    assert m.body_parentid[m.body("arm_base").id] == slot.id
    np.testing.assert_allclose(slot.pos, ARM_SLOT_POS, atol=TOL_TABLE)
    assert same_quat(slot.quat, (np.cos(ARM_SLOT_YAW / 2), 0, 0, np.sin(ARM_SLOT_YAW / 2)), TOL_ROT)
    np.testing.assert_allclose(m.body("arm_base").pos, 0.0, atol=TOL_TABLE)
    np.testing.assert_allclose(m.body("arm_base").quat, (1, 0, 0, 0), atol=TOL_TABLE)
  s = scene.load_scene("dock")
  np.testing.assert_allclose(s.floating_mass, HULL_MASS + ARM_PLUS_GRIPPER_MASS, atol=TOL_TABLE)


# ------------------------------------------------------------------------------------------------
# Kinematics


@pytest.mark.parametrize("name", SCENES)
def test_grasp_centre_reference_poses(name):
  s, d = data_with_arm(name)
  p0, r0 = base_frame(s.m, d)
  grasp = r0.T @ (d.site_xpos[s.grasp_site] - p0)
  np.testing.assert_allclose(grasp, (0.7606, 0.0, -0.8813), atol=TOL_GRASP_Q0_M)
  approach = r0.T @ d.xmat[s.m.body("end_effector").id].reshape(3, 3)[:, 0]
  np.testing.assert_allclose(approach, (0.0, 0.0, -1.0), atol=TOL_ROT)  # points down
  # Reference "zero configuration" gripper end_effector origin (0.7606, 0, -0.6996).
  ee = r0.T @ (d.xpos[s.m.body("end_effector").id] - p0)
  np.testing.assert_allclose(ee, (0.7606, 0.0, -0.6996), atol=TOL_GRASP_Q0_M)

  s, d = data_with_arm(name, q_arm=np.array([0.0, 0.5, 0.0, 0.0, 0.0, 0.0]))
  p0, r0 = base_frame(s.m, d)
  grasp = r0.T @ (d.site_xpos[s.grasp_site] - p0)
  np.testing.assert_allclose(grasp, (1.106, 0.0, -0.440), atol=TOL_GRASP_INIT_M)


def pad_centres_ee(s, d):
  """Pad-centre positions (2, 3) in the end_effector frame."""
  ee = s.m.body("end_effector").id
  r, p = d.xmat[ee].reshape(3, 3), d.xpos[ee]
  return np.array([r.T @ (d.geom_xpos[s.geom[g]] - p) for g in ("pad_left", "pad_right")])


@pytest.mark.parametrize(
  "q_finger, separation", [(0.0, 0.0086), (0.2, 0.065), (0.5, 0.149), (0.8, 0.227), (1.047, 0.281)]
)
def test_pad_separation_matches_reference(q_finger, separation):
  s, d = data_with_arm("static", q_finger=q_finger)
  pads = pad_centres_ee(s, d)
  np.testing.assert_allclose(np.linalg.norm(pads[0] - pads[1]), separation, atol=TOL_PAD_SEP_M)
  # Symmetric about the end_effector x-z plane: same x, opposite y (1e-7: the MJCF's 3.141593 for pi).
  np.testing.assert_allclose(pads[0] * [1, -1, 1], pads[1], atol=1e-7)
  if q_finger == 0.0:
    # Closed: pad centres at y = +-0.0043, 0.1817 m forward; their midpoint is the grasp centre.
    np.testing.assert_allclose(np.abs(pads[:, 1]), 0.0043, atol=1e-4)
    mid = pads.mean(0)
    np.testing.assert_allclose(mid, s.m.site("grasp_center").pos, atol=1e-3)
    np.testing.assert_allclose(s.m.site("grasp_center").pos, (0.1817, 0, 0), atol=TOL_TABLE)
  if q_finger == 1.047:
    np.testing.assert_allclose(pads[:, 0], 0.143, atol=1e-3)  # fully open: pads at x ~ 0.143


@pytest.fixture(scope="module")
def jit_forward():
  chain = scene.load_scene("static").chain
  return jax.jit(jax.vmap(lambda q: kinematics.forward(chain, q)))


@pytest.mark.parametrize("name", SCENES)
def test_forward_kinematics_matches_mujoco(name, jit_forward):
  s = scene.load_scene(name)
  lo, hi = s.m.jnt_range[[s.m.joint(j).id for j in kinematics.ARM_JOINTS]].T
  rng = np.random.default_rng(7)
  qs = np.concatenate([np.zeros((1, 6)), rng.uniform(lo, hi, size=(20, 6))])
  p_fk, r_fk = (np.asarray(x, np.float64) for x in jit_forward(jnp.asarray(qs, jnp.float32)))
  for i, q in enumerate(qs):
    _, d = data_with_arm(name, q_arm=q, q_finger=0.5)
    p0, r0 = base_frame(s.m, d)
    p = r0.T @ (d.site_xpos[s.grasp_site] - p0)
    r = r0.T @ d.site_xmat[s.grasp_site].reshape(3, 3)
    np.testing.assert_allclose(p_fk[i], p, atol=TOL_FK, err_msg=f"q={q}")
    np.testing.assert_allclose(r_fk[i], r, atol=TOL_FK, err_msg=f"q={q}")


def home_data(name):
  s = scene.load_scene(name)
  d = mujoco.MjData(s.m)
  d.qpos[:] = s.home_qpos
  mujoco.mj_forward(s.m, d)
  return s, d


@pytest.mark.parametrize("name", SCENES)
def test_home_pose_fingers_open_within_limits(name):
  """The home state opens the fingers and keeps the arm within its joint limits."""
  s, d = home_data(name)
  np.testing.assert_allclose(d.qpos[s.finger_qpos], kinematics.FINGER_OPEN_RAD, atol=TOL_TABLE)
  assert np.all((s.home_q >= s.chain.lower) & (s.home_q <= s.chain.upper))


@pytest.mark.parametrize("name", SCENES)
def test_home_pose_in_task_frame(name):
  """scene.py docstring: the home grasp centre is HOME_GRASP_TASK in the task frame, pointing down."""
  s, d = home_data(name)
  grasp_task = s.task_rot.T @ (d.site_xpos[s.grasp_site] - s.task_pos)
  np.testing.assert_allclose(grasp_task, scene.HOME_GRASP_TASK, atol=1e-3)
  approach = s.task_rot.T @ d.site_xmat[s.grasp_site].reshape(3, 3)[:, 0]
  np.testing.assert_allclose(approach, (0, 0, -1), atol=1e-3)


# ------------------------------------------------------------------------------------------------
# Contacts


@pytest.mark.parametrize("name", SCENES)
def test_only_explicit_contact_pairs(name):
  for m in (raw_model(name), scene.load_scene(name).m):
    assert np.all(m.geom_contype == 0), [m.geom(i).name for i in np.nonzero(m.geom_contype)[0]]
    assert np.all(m.geom_conaffinity == 0), [
      m.geom(i).name for i in np.nonzero(m.geom_conaffinity)[0]
    ]
    pairs = [
      frozenset((m.geom(int(g1)).name, m.geom(int(g2)).name))
      for g1, g2 in zip(m.pair_geom1, m.pair_geom2)
    ]
    assert len(pairs) == m.npair == len(EXPECTED_PAIRS)
    assert set(pairs) == EXPECTED_PAIRS
  # At the home state (cube lowered 1 mm into the support: at home it just touches, distance 0,
  # which gives no contact at zero margin) the only contacts are cube-support.
  s = scene.load_scene(name)
  d = mujoco.MjData(s.m)
  d.qpos[:] = s.home_qpos
  d.qpos[s.cube_qpos + 2] -= 1e-3
  mujoco.mj_forward(s.m, d)
  assert d.ncon == 4  # box face on a plane
  for c in d.contact[: d.ncon]:
    assert {int(c.geom1), int(c.geom2)} == {s.geom["support"], s.geom["cube"]}


# ------------------------------------------------------------------------------------------------
# Shared task frame


def test_static_base_pose_equals_dock_calm_pose():
  sd, ss = scene.load_scene("dock"), scene.load_scene("static")
  dd, ds = mujoco.MjData(sd.m), mujoco.MjData(ss.m)
  dd.qpos[:] = sd.home_qpos
  ds.qpos[:] = ss.home_qpos
  mujoco.mj_forward(sd.m, dd)
  mujoco.mj_forward(ss.m, ds)
  bd, bs = sd.arm_base_body, ss.arm_base_body
  np.testing.assert_allclose(ds.xpos[bs], dd.xpos[bd], atol=TOL_SAME_POSE)
  assert same_quat(ds.xquat[bs], dd.xquat[bd], atol=TOL_SAME_POSE)
  np.testing.assert_allclose(ss.task_pos, sd.task_pos, atol=TOL_SAME_POSE)
  np.testing.assert_allclose(sd.task_pos, dd.xpos[bd], atol=TOL_SAME_POSE)
  np.testing.assert_allclose(ss.task_rot, sd.task_rot, atol=TOL_SAME_POSE)
  assert ss.support_z_task == sd.support_z_task
  for s, d in ((sd, dd), (ss, ds)):
    support_world_z = d.geom_xpos[s.geom["support"]][2]
    np.testing.assert_allclose(
      s.support_z_task, support_world_z - s.task_pos[2], atol=TOL_SAME_POSE
    )
  # The home cube rests on the support (centre 0.05 m above it, minus the start penetration that
  # makes the contact active from the first step) in both scenes.
  for s in (sd, ss):
    cube_task = s.task_rot.T @ (s.home_qpos[s.cube_qpos : s.cube_qpos + 3] - s.task_pos)
    np.testing.assert_allclose(
      cube_task[2], s.support_z_task + 0.05 - scene.CUBE_START_PENETRATION_M, atol=TOL_SAME_POSE
    )
  np.testing.assert_allclose(ss.equilibrium, sd.equilibrium, atol=0)


def test_dock_hull_starts_at_calm_equilibrium_of_its_own_mass():
  s = scene.load_scene("dock")
  m = s.m
  # Independent recomputation: mass and COM of the floating subtree with the arm at home and the
  # hull at the origin (identity), then hydro.calm_equilibrium.
  d = mujoco.MjData(m)
  d.qpos[:] = s.home_qpos
  d.qpos[s.hull_qpos : s.hull_qpos + 7] = [0, 0, 0, 1, 0, 0, 0]
  mujoco.mj_forward(m, d)
  mass = m.body_subtreemass[s.hull_body]
  com = d.subtree_com[s.hull_body]
  z, roll, pitch = hydro.calm_equilibrium(hydro.HullParams(), mass, com)
  np.testing.assert_allclose(s.equilibrium, (z, roll, pitch), atol=1e-12)
  hull = s.home_qpos[s.hull_qpos : s.hull_qpos + 7]
  np.testing.assert_allclose(hull[:3], (0.0, 0.0, z), atol=1e-12)
  np.testing.assert_allclose(quat_to_mat(hull[3:]), rpy_to_mat((roll, pitch, 0.0)), atol=1e-12)
  np.testing.assert_allclose(m.qpos0[s.hull_qpos : s.hull_qpos + 7], hull, atol=0)
  # Sanity of the numbers: the arm on the +y side lowers the +y side (roll < 0), draft ~0.18 m.
  assert -0.02 < roll < 0 and abs(pitch) < 1e-4
  assert 0.15 < hydro.HullParams().fluid_level_m - z < 0.2


@pytest.mark.parametrize("q_finger", [0.2, 0.343, 0.6, 1.047])
def test_linked_pads_stay_parallel_to_the_palm(q_finger):
  """The linkage (pad hinge = finger angle) keeps each pad's faces parallel to the end effector's
  x-z plane at every opening, facing each other: a parallel gripper's pads."""
  s, d = data_with_arm("static", q_finger=q_finger, linked=True)
  ee = s.m.body("end_effector").id
  r_ee = d.xmat[ee].reshape(3, 3)
  for g in ("pad_left", "pad_right"):
    normal = r_ee.T @ d.geom_xmat[s.geom[g]].reshape(3, 3)[:, 1]  # the pad box's thin axis
    np.testing.assert_allclose(np.abs(normal), (0.0, 1.0, 0.0), atol=1e-6)
  gap = [scene_params.finger_gap_m(s, q) for q in (0.2, 0.343, 0.6)]
  assert gap[0] < gap[1] < gap[2]


def test_a_registered_scene_loads_like_the_built_in_one_of_its_file():
  # A plug-in environment's own scenes: a floating one and a fixed-base one copying its base pose.
  try:
    scene.register("dock_plugin_test", scene.SceneFile("scene_dock.xml"))
    scene.register(
      "static_plugin_test",
      scene.SceneFile("scene_static.xml", floating=False, base_from="dock_plugin_test"),
    )
    for name, builtin in (("dock_plugin_test", "dock"), ("static_plugin_test", "static")):
      s, ref = scene.load_scene(name), scene.load_scene(builtin)
      assert s.name == name and s.floating == ref.floating
      np.testing.assert_array_equal(s.home_qpos, ref.home_qpos)
      np.testing.assert_array_equal(s.task_pos, ref.task_pos)
      np.testing.assert_array_equal(s.m.body_pos, ref.m.body_pos)
  finally:
    for name in ("static_plugin_test", "dock_plugin_test"):
      scene.SCENES.pop(name, None)


def test_scene_table_errors_name_the_fix():
  with pytest.raises(ValueError, match=r"unknown scene 'nope'; valid: static, dock"):
    scene.load_scene("nope")
  with pytest.raises(ValueError, match=r"needs base_from = a registered floating scene"):
    scene.register("bad", scene.SceneFile("scene_static.xml", floating=False, base_from="static"))
  assert "bad" not in scene.SCENES
  rnd = config.RandomizationConfig(sea_states=(0, 1))
  with pytest.raises(ValueError, match="needs a floating scene such as 'dock'"):
    scene.check(config.SimConfig(scene="static", randomize=rnd))
  scene.check(config.SimConfig(scene="dock", randomize=rnd))  # no error
  with pytest.raises(ValueError, match=r"unknown scene 'nope'"):
    scene.check(config.SimConfig(scene="nope"))
