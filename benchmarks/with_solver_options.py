"""Run a CLI of this repo with the scenes' MJX solver options overridden (paired solver checks).

  python benchmarks/with_solver_options.py ls_iterations=8 eval.py policy --sea-states 2 --episodes 128
  python benchmarks/with_solver_options.py iterations=4,ls_iterations=2 eval.py policy ...

Every `mjx.put_model` call of the run (the env's `Sim`, and so the policy's and the scripted
baseline's episodes) first sets the named `mujoco.MjModel.opt` fields (iterations, ls_iterations,
tolerance, ...), so one evaluation of the same episodes is paired with another under the MJCF's
own options (assets/mjcf/common.xml). The JSON an evaluation writes does not record the override:
name its file after the options.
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


def main(argv: list[str]) -> None:
  if len(argv) < 2:
    raise SystemExit(__doc__)
  opts = parse_options(argv[0])
  sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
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
  sys.argv = argv[1:]
  runpy.run_path(argv[1], run_name="__main__")


if __name__ == "__main__":
  main(sys.argv[1:])
