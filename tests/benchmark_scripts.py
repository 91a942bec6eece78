"""Import a script of benchmarks/ as a module, for the tests of its logic."""

import importlib.util
import pathlib
import sys

BENCH = pathlib.Path(__file__).resolve().parents[1] / "benchmarks"


def load(name: str):
  """benchmarks/NAME.py as a module (benchmarks/ goes on sys.path: the scripts import _common)."""
  if str(BENCH) not in sys.path:
    sys.path.insert(0, str(BENCH))
  spec = importlib.util.spec_from_file_location(name, BENCH / f"{name}.py")
  module = importlib.util.module_from_spec(spec)
  spec.loader.exec_module(module)
  return module
