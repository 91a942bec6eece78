"""Run a CLI of this repo with the scenes' MJX solver options overridden (paired solver checks).

  python benchmarks/with_solver_options.py ls_iterations=8 eval.py policy --sea-states 2 --episodes 128
  python benchmarks/with_solver_options.py iterations=4,ls_iterations=2 eval.py policy ...
  python benchmarks/with_solver_options.py pad_softness=matched eval.py scripted \
    --scene-params.cube-friction 0.6 ...

Every `mjx.put_model` call of the run (the env's `Sim`, and so the policy's and the scripted
baseline's episodes) first sets the named `mujoco.MjModel.opt` fields (iterations, ls_iterations,
tolerance, ...), so one evaluation of the same episodes is paired with another under the MJCF's
own options (assets/mjcf/common.xml). The JSON an evaluation writes does not record the override:
name its file after the options.

`pad_softness=matched` is not an mjOption: with it, a run's cube friction
(--scene-params.cube-friction, or drawn per episode) also moves the cube-gripper pairs' solimp
and solref so that their pyramidal contacts stay as soft as the MJCF's at its own friction
(studies/friction_grip.py `pad_softness`; docs/scene_parameters.md#why-friction-06-fails): the
friction then changes only the Coulomb bound. It patches scene_params.model_fields, which both the
per-run scene and the per-episode draws go through.
"""

from __future__ import annotations

import os
import runpy
import sys


def parse_options(text: str) -> dict[str, str]:
  opts = {}
  for item in filter(None, text.split(",")):
    name, sep, value = item.partition("=")
    if not sep or not value:
      raise SystemExit(f"error: {item!r} is not NAME=VALUE (e.g. ls_iterations=4)")
    opts[name] = value
  return opts


PAD_SOFTNESS = "pad_softness"


def match_pad_softness() -> None:
  """Makes scene_params.model_fields also set the cube-gripper pairs' solimp (dmin, dmax) and
  solref time constant for a run's cube friction (studies/friction_grip.py pad_softness)."""
  import numpy as np

  from dockgrasp_mjx.physics import scene_params
  from dockgrasp_mjx.studies import friction_grip

  fields_of = scene_params.model_fields

  def model_fields(m, base, p):
    out = fields_of(m, base, p)
    if p.cube_friction is None:
      return out
    m0 = base.m
    pairs = np.array([m0.pair(n).id for n in scene_params.CUBE_GRIPPER_PAIRS])
    dmin, dmax, tc = friction_grip.pad_softness(
      m0.pair_solimp[pairs, 0],
      m0.pair_solimp[pairs, 1],
      m0.pair_solref[pairs, 0],
      m0.pair_friction[pairs, 0],
      p.cube_friction,
    )
    solimp = scene_params.set_at(m.pair_solimp, (pairs, 0), dmin)
    out["pair_solimp"] = scene_params.set_at(solimp, (pairs, 1), dmax)
    out["pair_solref"] = scene_params.set_at(m.pair_solref, (pairs, 0), tc)
    return out

  scene_params.model_fields = model_fields


def main(argv: list[str]) -> None:
  if len(argv) < 2:
    raise SystemExit(__doc__)
  opts = parse_options(argv[0])
  here = os.path.dirname(os.path.abspath(__file__))
  sys.path[:0] = [os.path.dirname(here), here]
  pad_softness = opts.pop(PAD_SOFTNESS, None)
  if pad_softness not in (None, "matched"):
    raise SystemExit(f"error: {PAD_SOFTNESS}={pad_softness}: the only value is 'matched'")
  from dockgrasp_mjx import xla_flags

  xla_flags.set_cpu_flags()  # mjx imports jax: set the CPU flag first, as the CLIs do
  import mujoco

  from dockgrasp_mjx.physics.mjx_import import mjx

  fields = set(dir(mujoco.MjModel.from_xml_string("<mujoco/>").opt))
  unknown = sorted(set(opts) - fields)
  if unknown:
    raise SystemExit(
      f"error: unknown mjOption field(s) {unknown}; e.g. iterations, ls_iterations, tolerance"
    )
  put_model = mjx.put_model

  def put_model_with_options(m, *args, **kwargs):
    for name, value in opts.items():
      setattr(m.opt, name, type(getattr(m.opt, name))(float(value)))
    return put_model(m, *args, **kwargs)

  mjx.put_model = put_model_with_options
  if pad_softness:
    match_pad_softness()
  sys.argv = argv[1:]
  runpy.run_path(argv[1], run_name="__main__")


if __name__ == "__main__":
  main(sys.argv[1:])
