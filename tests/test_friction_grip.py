"""studies/friction_grip.py: the pyramid edges' regularisation against C MuJoCo, and the
release and slip measures on constructed records."""

import mujoco
import numpy as np
import pytest

from dockgrasp_mjx.studies import friction_grip as fg, shaker_rig

BOX = """
<mujoco>
  <option cone="pyramidal" impratio="{imp}" timestep="0.005"/>
  <worldbody>
    <geom name="floor" type="plane" size="1 1 0.1"/>
    <body name="box" pos="0 0 0.099">
      <freejoint/>
      <geom name="box" type="box" size="0.1 0.1 0.1" mass="1"/>
    </body>
  </worldbody>
  <contact>
    <pair geom1="floor" geom2="box" condim="3" friction="{mu} {mu} 0.005 0.0001 0.0001"
          solref="{tc} 1" solimp="{dmin} {dmax} 0.001"/>
  </contact>
</mujoco>
"""


PAD = (0.95, 0.99, 0.01)  # the pads' solimp dmin, dmax and solref time constant (contacts.xml)


def edge_rows(mu: float, impratio: float = 1.0, pad=PAD) -> tuple[np.ndarray, np.ndarray]:
  """(efc_R, efc_KBIP) of the first contact's pyramid edges (C MuJoCo), the box resting 1 mm into
  the floor through a pair of solimp dmin, dmax and time constant `pad`."""
  dmin, dmax, tc = pad
  xml = BOX.format(mu=mu, imp=impratio, dmin=dmin, dmax=dmax, tc=tc)
  m = mujoco.MjModel.from_xml_string(xml)
  d = mujoco.MjData(m)
  mujoco.mj_forward(m, d)
  assert d.ncon == 4 and d.nefc == 16  # 4 corner contacts x 4 edges
  rows = slice(d.contact[0].efc_address, d.contact[0].efc_address + 4)
  return d.efc_R[rows].copy(), d.efc_KBIP[rows].copy()


def edge_r(mu: float, impratio: float = 1.0) -> np.ndarray:
  return edge_rows(mu, impratio)[0]


def test_pyramid_edge_weight_matches_c_mujoco():
  """R of a pyramid edge scales as 2 mu^2 (1 + mu^2) / impratio: mu = 0.6 is 4.1x stiffer than 1."""
  r1 = edge_r(1.0)
  assert np.ptp(r1) < 1e-12 * r1[0]  # every edge of a contact weighs the same
  for mu, imp in ((0.6, 1.0), (0.8, 1.0), (1.2, 1.0), (0.6, 10.0)):
    ratio = edge_r(mu, imp)[0] / r1[0]
    expect = fg.pyramid_edge_weight(mu, imp) / fg.pyramid_edge_weight(1.0)
    assert ratio == pytest.approx(expect, rel=1e-9)
  assert fg.pyramid_edge_weight(1.0) / fg.pyramid_edge_weight(0.6) == pytest.approx(4.085, abs=1e-3)


def test_matching_impratio_gives_mu_refs_softness():
  imp = fg.matching_impratio(0.6)
  assert imp == pytest.approx(0.6**2 * 1.36 / 2.0)
  np.testing.assert_allclose(edge_r(0.6, imp), edge_r(1.0), rtol=1e-9)
  assert not np.allclose(edge_r(0.6), edge_r(1.0), rtol=0.5)


@pytest.mark.parametrize("mu", [0.6, 0.8, 1.2])
def test_pad_softness_keeps_the_regulariser_and_reference_of_mu_1(mu):
  """pad_softness at friction mu gives the edges the R and the reference stiffness and damping
  (K, B) of the pads at mu 1, where the friction alone scales R by the edge weight."""
  r_ref, kbip_ref = edge_rows(1.0)
  pad = fg.pad_softness(*PAD, 1.0, mu)
  r, kbip = edge_rows(mu, pad=pad)
  np.testing.assert_allclose(r, r_ref, rtol=1e-9)
  # a time constant below 2 timesteps (mu > 1) is raised to it by MuJoCo's refsafe: within 1%
  np.testing.assert_allclose(kbip[:, :2], kbip_ref[:, :2], rtol=1e-9 if pad[2] >= PAD[2] else 1e-2)
  assert fg.pad_softness(*PAD, 1.0, 1.0) == pytest.approx(PAD)


def test_releases_count_the_starts_of_one_pad_contact_while_lifted():
  fn = np.array([[5, 5], [5, 0], [5, 0], [5, 5], [0, 5], [5, 5], [0, 0], [5, 0]], float)
  lifted = np.ones(len(fn), bool)
  assert fg.releases(fn, lifted) == 2  # substeps 1 and 4; 7 follows a substep with no contact
  lifted[4] = False
  assert fg.releases(fn, lifted) == 1


def test_slip_speed_over_the_longest_held_run():
  dt = 0.005
  x = np.concatenate([np.zeros(5), 0.01 + 0.025 * dt * np.arange(20)])  # 25 mm/s from substep 5
  ok = np.ones(25, bool)
  ok[4] = False  # the runs 0-3 and 5-24: the longer one counts
  assert fg.slip_speed_mm_s(x, ok, dt) == pytest.approx(25.0)
  assert np.isnan(fg.slip_speed_mm_s(x, np.zeros(25, bool), dt))


def test_summarise_and_trace_of_constructed_records(tmp_path):
  """One episode lifted from substep 10 with both pads loaded, one release at substep 30 and the
  cube sliding out at 20 mm/s; a second never lifted."""
  dt, n = 0.005, 60
  lift = np.where(np.arange(n) >= 10, 0.1, 0.0)
  fn = np.full((n, 2), 150.0)
  fn[30, 1] = 0.0
  x = 0.02 * dt * np.arange(n)
  offset = np.stack([x, np.zeros(n), np.zeros(n)], axis=1)
  fingers = np.full((n, 2), 0.38)
  r = dict(
    lift=np.stack([lift, np.zeros(n)]),
    fn=np.stack([fn, np.zeros((n, 2))]),
    offset=np.stack([offset, offset]),
    fingers=np.stack([fingers, fingers]),
  )
  success = np.array([[0, 1, 1], [0, 0, 0]], float)
  out = fg.summarise(r, success, dt)
  first, second = out["episodes"]
  assert first["releases"] == 1 and second["releases"] == 0
  assert first["lifted_s"] == pytest.approx(50 * dt)
  assert first["slip_mm_s"] == pytest.approx(20.0, rel=1e-6)  # lifted 10-59, the release included
  assert first["min_pad_normal_while_lifted_n"] == 0.0
  assert out["success_at_end"] == 0.5 and out["releases_per_lifted_s"] == pytest.approx(4.0)
  fg.write_trace(tmp_path / "t.csv", r, 0, dt, seconds=0.1)
  lines = (tmp_path / "t.csv").read_text().splitlines()
  # from 0.1 s before the lift (clipped to the first substep), 0.1 s of it
  assert len(lines) == 1 + 20 and lines[1].startswith("0.005,0.00000,150.00")


def test_case_model_sets_the_pairs_friction_and_impratio():
  env = fg.make_env(horizon=10)
  mx = fg.case_model(env, 0.6, 0.25)
  m = env.sim.m
  pairs = [m.pair(n).id for n in ("pad_left_cube", "pad_right_cube", "palm_cube")]
  pf = np.asarray(mx.pair_friction)
  np.testing.assert_allclose(pf[pairs, :2], 0.6, rtol=1e-6)
  np.testing.assert_allclose(pf[pairs, 2:], m.pair_friction[pairs, 2:], rtol=1e-6)
  other = [i for i in range(m.npair) if i not in pairs]
  np.testing.assert_allclose(pf[other], m.pair_friction[other], rtol=1e-6)
  assert float(mx.opt.impratio) == pytest.approx(0.25)
  assert float(env.sim.mx.opt.impratio) == pytest.approx(1.0)  # the env's own model unchanged


def test_static_creep_of_the_held_cube_does_not_grow_as_friction_falls():
  """The shaker's static hold (C MuJoCo): at mu 0.6 the cube is held and creeps about as slowly as
  at mu 1 (~1 mm/s, not 1/mu times faster)."""
  lo, hi = (fg.static_creep(mu, shaker_rig.ContactParams(), seconds=1.0) for mu in (0.6, 1.0))
  assert lo["held"] and hi["held"]
  assert 0.0 < lo["creep_mm_s"] < 2.0 and 0.0 < hi["creep_mm_s"] < 2.0
  assert lo["creep_mm_s"] < 1.5 * hi["creep_mm_s"]
