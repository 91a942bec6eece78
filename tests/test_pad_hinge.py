"""The pad models (studies/pad_hinge.py): the shipped linked pads and the passive hinged ones meet
the cube face to face, the fixed pads along an edge; the shipped contact's creep in C MuJoCo's
static hold on each; scene.mjcf_from restores the shipped MJCF."""

import mujoco
import numpy as np
import pytest

from dockgrasp_mjx import resources
from dockgrasp_mjx.physics import scene as scene_lib
from dockgrasp_mjx.studies import pad_hinge

CREEP_MAX_MM_S = 0.15  # the grip's target for a held cube's creep under gravity


def _model(path):
  return mujoco.MjModel.from_xml_path(str(path / scene_lib.SCENES["static"].file))


@pytest.fixture(scope="module")
def variants(tmp_path_factory):
  root = tmp_path_factory.mktemp("mjcf")
  return {
    p: pad_hinge.variant_mjcf(root / p, resources.mjcf_dir(), p) for p in pad_hinge.PAD_MODELS
  }


def test_shipped_pads_are_linked_to_their_fingers(variants):
  m = _model(variants["linked"])
  for side in ("left", "right"):
    e = m.equality(f"pad_link_{side}")
    assert e.type[0] == mujoco.mjtEq.mjEQ_JOINT
    assert (e.obj1id[0], e.obj2id[0]) == (
      m.joint(f"pad_hinge_{side}").id,
      m.joint(f"finger_{side}").id,
    )
    np.testing.assert_allclose(e.data[:5], [0, 1, 0, 0, 0])  # pad angle = finger angle
    assert m.geom(f"pad_{side}").bodyid[0] == m.body(f"pad_body_{side}").id


def test_variants_rewrite_the_pads(variants):
  linked, hinged, fixed = (_model(variants[p]) for p in ("linked", "hinged", "fixed"))
  assert hinged.njnt == linked.njnt and hinged.neq == 0 and linked.neq == 2
  assert hinged.jnt_stiffness[hinged.joint("pad_hinge_left").id] == pytest.approx(0.5)
  assert fixed.njnt == linked.njnt - 2 and fixed.neq == 0 and fixed.nu == linked.nu


def test_face_contact_on_linked_and_hinged_pads_edge_contact_on_fixed(variants):
  rows = {}
  for pads in pad_hinge.PAD_MODELS:
    with scene_lib.mjcf_from(variants[pads]):
      rows[pads] = pad_hinge.static_hold("shipped")
  assert rows["fixed"]["points_per_pad"] == [2, 2]
  for pads in ("linked", "hinged"):
    assert rows[pads]["points_per_pad"] == [4, 4] and rows[pads]["held"]
    assert 0 < rows[pads]["creep_mm_s"] <= CREEP_MAX_MM_S
  assert scene_lib.ASSETS == resources.mjcf_dir()  # restored on exit
  assert scene_lib.load_scene("static").m.neq == 2


def test_envs_built_inside_get_the_variant(variants):
  from dockgrasp_mjx import config
  from dockgrasp_mjx.envs import registry

  shipped = registry.make(config.EnvConfig()).sim.m.njnt
  with scene_lib.mjcf_from(variants["fixed"]):
    inside = registry.make(config.EnvConfig())
  assert inside.sim.m.njnt == shipped - 2
  assert registry.make(config.EnvConfig()).sim.m.njnt == shipped


def test_unknown_pad_geometry_is_refused(tmp_path):
  src = tmp_path / "src"
  src.mkdir()
  (src / "oberon7.xml").write_text("<mujoco/>")
  (src / "oberon7_actuators.xml").write_text("<mujoco/>")
  with pytest.raises(ValueError, match="no single pad_link_left"):
    pad_hinge.variant_mjcf(tmp_path / "out", src, "fixed")
  with pytest.raises(ValueError, match="pads must be one of fixed, hinged, linked"):
    pad_hinge.variant_mjcf(tmp_path / "out", src, "rigid")
