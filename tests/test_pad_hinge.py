"""The hinged-pad model variant (studies/pad_hinge.py): face contact and the stiff contact's creep
in C MuJoCo's static hold, against the fixed pads' edge contact; scene.mjcf_from restores the
shipped MJCF."""

import mujoco
import pytest

from dockgrasp_mjx import resources
from dockgrasp_mjx.physics import scene as scene_lib
from dockgrasp_mjx.studies import pad_hinge


@pytest.fixture(scope="module")
def hinged(tmp_path_factory):
  return pad_hinge.hinged_mjcf(tmp_path_factory.mktemp("mjcf"), resources.mjcf_dir())


def test_hinged_model_has_a_passive_hinge_per_pad(hinged):
  m = mujoco.MjModel.from_xml_path(str(hinged / scene_lib.SCENE_FILES["static"]))
  shipped = mujoco.MjModel.from_xml_path(
    str(resources.mjcf_dir() / scene_lib.SCENE_FILES["static"])
  )
  assert m.njnt == shipped.njnt + 2 and m.nu == shipped.nu  # unactuated
  for side in ("left", "right"):
    j = m.joint(f"pad_hinge_{side}")
    assert m.jnt_stiffness[j.id] == pytest.approx(0.5)
    assert m.geom(f"pad_{side}").bodyid[0] == m.body(f"pad_body_{side}").id


def test_edge_contact_on_fixed_pads_face_contact_on_hinged(hinged):
  fixed = pad_hinge.static_hold("shipped")
  assert fixed["points_per_pad"] == [2, 2] and fixed["creep_mm_s"] == pytest.approx(1.10, abs=0.05)
  with scene_lib.mjcf_from(hinged):
    face = pad_hinge.static_hold("stiff")
  assert face["points_per_pad"] == [4, 4] and face["held"]
  assert 0 < face["creep_mm_s"] <= 0.15  # the grip issue's target for the held cube's creep
  assert scene_lib.ASSETS == resources.mjcf_dir()  # restored on exit
  assert (
    scene_lib.load_scene("static").m.njnt
    == mujoco.MjModel.from_xml_path(
      str(resources.mjcf_dir() / scene_lib.SCENE_FILES["static"])
    ).njnt
  )


def test_envs_built_inside_get_the_variant(hinged):
  from dockgrasp_mjx import config
  from dockgrasp_mjx.envs import registry

  shipped = registry.make(config.EnvConfig()).sim.m.njnt
  with scene_lib.mjcf_from(hinged):
    inside = registry.make(config.EnvConfig())
  assert inside.sim.m.njnt == shipped + 2 and inside.sim.m.joint("pad_hinge_left") is not None
  assert registry.make(config.EnvConfig()).sim.m.njnt == shipped


def test_unknown_pad_geometry_is_refused(tmp_path):
  src = tmp_path / "src"
  src.mkdir()
  (src / "oberon7.xml").write_text("<mujoco/>")
  with pytest.raises(ValueError, match="no single pad_left geom"):
    pad_hinge.hinged_mjcf(tmp_path / "out", src)
