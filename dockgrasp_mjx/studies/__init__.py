"""The physics and grasp studies: one module per study, each with `main(argv=None) -> int`, run
as `dockgrasp study NAME [ARGS...]` or `python -m dockgrasp_mjx.studies.NAME [ARGS...]`; and the
libraries they use (shaker_rig.py, hull_rao.py, arm_reach.py; report.py: their rows' provenance
and output).

A study module imports nothing heavy at import time: its `main` sets the XLA flags
(dockgrasp_mjx/xla_flags.py) before jax is imported. Nothing is imported here either.
"""

STUDIES: dict[str, str] = {
  "shaker": "the held cube under a shaken arm base: slip and drop accelerations (C MuJoCo)",
  "friction_grip": "why a lower cube-gripper friction loses the scripted cube (static scene, MJX)",
  "grip_contact_scan": "the held cube's static creep for gripper-cube contact variants (C MuJoCo)",
  "grip_loss_trace": "per-step traces of a held cube lost in rough seas or from a smaller cube",
  "hold_duration": "success at the end of 30 / 60 / 120 s dock episodes, policy and scripted",
  "hull_response": "buoyancy convergence: the hull's RAO in regular waves per buoyancy points",
  "reachability": "the share of each episode in which the grasp and hold poses are reachable",
  "reach_maps": "where the arm reaches with a top grasp in calm water, at three heights",
  "final_eval_seeding": "the training run's final evaluation under its old and new seedings",
  "pad_hinge": "fixed against hinged pads: contact points, creep and the scripted grasp (C, MJX)",
}
"""Study name (its module's name) -> one-line description, in the order `dockgrasp study --list`
prints them."""


def listing() -> str:
  """The studies, one per line: name and description."""
  width = max(map(len, STUDIES))
  return "\n".join(f"  {name.ljust(width)}  {text}" for name, text in STUDIES.items())
