"""Layering: no module of dockgrasp_mjx/, benchmarks/ or tests/ uses a private name (one leading
underscore, not a dunder) of another module of this project. A name another module needs is
public (no underscore, with a docstring); tests go through the public interface.

Read with `ast`, nothing imported. A use is
  - `from MOD import _name`, MOD one of ours (dockgrasp_mjx..., a script of benchmarks/ or a
    helper of tests/ on sys.path, or a relative import);
  - `X._name` (or `X.a.b._name`), X a name bound by an import of one of our modules (or by
    `benchmark_scripts.load(...)`), and `getattr` / `setattr` / `hasattr` / `delattr` /
    `monkeypatch.setattr` of X with a private name as a string;
  - `obj._name` on any other object (not `self` / `cls`) where `_name` is not defined in the
    module itself but is defined (a def, class, assignment or `self._name = ...`) in another of
    ours: an instance's private attribute reached from outside its class's module.
Private names of other projects (jax._src, mujoco.mjx._src, mjx.Data._impl, namedtuple._replace,
os._exit) are not ours and not checked. Module names are not checked either: benchmarks/_common.py
is the scripts' shared helper module, imported by them as `_common`.
"""

from __future__ import annotations

import ast
import pathlib

ROOT = pathlib.Path(__file__).resolve().parents[1]
PACKAGE = "dockgrasp_mjx"
TREES = (PACKAGE, "benchmarks", "tests")
ACCESSORS = {"getattr", "setattr", "hasattr", "delattr"}
LOADER = ("benchmark_scripts", "load")  # tests/benchmark_scripts.py: a benchmark script as a module

# Uses that stay until the module that owns the name makes it public (path, expression): a use
# found and not listed fails, and so does a listed one that is no longer found.
KNOWN: dict[tuple[str, str], str] = {}  # (path, expression) -> why it is allowed


def is_private(name: str) -> bool:
  """One leading underscore: `_x`, not `__x` / `__x__` and not `_` alone."""
  return name.startswith("_") and not name.startswith("__") and name != "_"


def project_files() -> list[pathlib.Path]:
  """Every Python file of dockgrasp_mjx/, benchmarks/ and tests/."""
  return sorted(p for tree in TREES for p in (ROOT / tree).rglob("*.py"))


def script_names(files) -> set[str]:
  """The top-level module names of our scripts and test helpers (benchmarks/ and tests/ go on
  sys.path: `import _common`, `from benchmark_scripts import load`)."""
  return {p.stem for p in files if p.parent.name in ("benchmarks", "tests")}


def is_ours(module: str, scripts: set[str]) -> bool:
  """Whether an absolute module name is one of this project's."""
  top = module.split(".")[0]
  return top in (PACKAGE, "benchmarks", "tests") or top in scripts


def defined_private(tree: ast.AST) -> set[str]:
  """The private names a module defines: defs, classes, assigned names and attributes."""
  out = set()
  for n in ast.walk(tree):
    if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
      out.add(n.name)
    elif isinstance(n, ast.Name) and isinstance(n.ctx, ast.Store):
      out.add(n.id)
    elif isinstance(n, ast.Attribute) and isinstance(n.ctx, ast.Store):
      out.add(n.attr)
  return {name for name in out if is_private(name)}


def _root(node: ast.AST) -> ast.Name | None:
  """The Name at the left of an attribute chain `a.b.c` (None for calls, subscripts, ...)."""
  while isinstance(node, ast.Attribute):
    node = node.value
  return node if isinstance(node, ast.Name) else None


def _bound(tree: ast.AST, scripts: set[str]) -> set[str]:
  """The names an import of one of our modules binds (and those bound to `load(...)` of a
  benchmark script)."""
  names, loaders = set(), set()
  for n in ast.walk(tree):
    if isinstance(n, ast.Import):
      for a in n.names:
        if is_ours(a.name, scripts):
          names.add(a.asname or a.name.split(".")[0])
    elif isinstance(n, ast.ImportFrom) and (n.level or is_ours(n.module or "", scripts)):
      for a in n.names:
        names.add(a.asname or a.name)
        if (n.module, a.name) == LOADER:
          loaders.add(a.asname or a.name)
  for n in ast.walk(tree):
    if isinstance(n, ast.Assign) and isinstance(n.value, ast.Call):
      f = n.value.func
      is_loader = (isinstance(f, ast.Name) and f.id in loaders) or (
        isinstance(f, ast.Attribute)
        and f.attr == LOADER[1]
        and isinstance(f.value, ast.Name)
        and f.value.id == LOADER[0]
        and LOADER[0] in names
      )
      if is_loader:
        names |= {t.id for t in n.targets if isinstance(t, ast.Name)}
  return names


def violations(source: str, own: set[str], others: set[str], scripts: set[str]) -> list:
  """(line, expression) of each use in `source` of another module's private name. own: the
  private names this module defines; others: those the project's other modules define."""
  tree = ast.parse(source)
  bound = _bound(tree, scripts)
  out = []
  for n in ast.walk(tree):
    if isinstance(n, ast.ImportFrom) and (n.level or is_ours(n.module or "", scripts)):
      mod = "." * n.level + (n.module or "")
      out += [(n.lineno, f"from {mod} import {a.name}") for a in n.names if is_private(a.name)]
    elif isinstance(n, ast.Attribute) and is_private(n.attr):
      root = _root(n.value)
      if root is not None and root.id in bound:
        out.append((n.lineno, ast.unparse(n)))
      elif isinstance(n.value, ast.Name) and n.value.id in ("self", "cls"):
        continue
      elif n.attr not in own and n.attr in others:
        out.append((n.lineno, ast.unparse(n)))
    elif isinstance(n, ast.Call) and len(n.args) >= 2:
      f = n.func
      name = f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else ""
      target, attr = n.args[0], n.args[1]
      if (
        name in ACCESSORS
        and (root := _root(target)) is not None
        and root.id in bound
        and isinstance(attr, ast.Constant)
        and isinstance(attr.value, str)
        and is_private(attr.value)
      ):
        out.append((n.lineno, f"{name}({ast.unparse(target)}, {attr.value!r})"))
  return out


def project_violations() -> dict[tuple[str, str], list[int]]:
  """(path, expression) -> lines, over every module of the project."""
  files = project_files()
  scripts = script_names(files)
  trees = {p: ast.parse(p.read_text(encoding="utf-8"), filename=str(p)) for p in files}
  defined = {p: defined_private(t) for p, t in trees.items()}
  found: dict[tuple[str, str], list[int]] = {}
  for p in files:
    others = set().union(*(d for q, d in defined.items() if q != p))
    text = p.read_text(encoding="utf-8")
    for line, expr in violations(text, defined[p], others, scripts):
      found.setdefault((p.relative_to(ROOT).as_posix(), expr), []).append(line)
  return found


def test_the_checker_finds_each_kind_of_use():
  source = """
from dockgrasp_mjx.evaluation.plots import _save, pyplot
from dockgrasp_mjx.evaluation import rollouts
from dockgrasp_mjx.physics import sim as sim_lib
from benchmark_scripts import load as _load
from . import _helper
import dockgrasp_mjx.physics.waves
import jax
import numpy as np

fg = _load("friction_grip")
rollouts._slice(ep, sl)
sim_lib.Sim._gc_force
dockgrasp_mjx.physics.waves._SPECTRAL_BAND
fg._pad
monkeypatch.setattr(rollouts, "_draw", None)
getattr(fg, "_x")
env._rest_z
self._mine
obj._mine
jax._src
np._core
d._impl
rollouts.__name__
"""
  got = violations(source, {"_mine"}, {"_rest_z", "_impl_of_ours"}, {"benchmark_scripts"})
  assert sorted(e for _, e in got) == sorted(
    [
      "from dockgrasp_mjx.evaluation.plots import _save",
      "from . import _helper",
      "rollouts._slice",
      "sim_lib.Sim._gc_force",
      "dockgrasp_mjx.physics.waves._SPECTRAL_BAND",
      "fg._pad",
      "setattr(rollouts, '_draw')",
      "getattr(fg, '_x')",
      "env._rest_z",
    ]
  )


def test_no_module_uses_another_modules_private_names():
  found = project_violations()
  new = {k: v for k, v in found.items() if k not in KNOWN}
  assert not new, "private names used outside their module:\n" + "\n".join(
    f"{path}:{','.join(map(str, lines))}: {expr}" for (path, expr), lines in sorted(new.items())
  )
  gone = sorted(set(KNOWN) - set(found))
  assert not gone, f"no longer used, remove from KNOWN: {gone}"


def test_the_packages_layers_hold(tmp_path):
  """import-linter's layers contract of pyproject.toml ([tool.importlinter]): cli -> studies ->
  run -> evaluation -> agents -> envs -> physics / presets -> config -> utilities, no import upward
  but the one it lists (studies.hold_duration runs the eval CLI in its process). The
  same analysis with two layers swapped (run under evaluation) must break, so the check can fail."""
  from importlinter.cli import lint_imports

  root = pathlib.Path(__file__).resolve().parents[1]
  assert lint_imports(config_filename=str(root / "pyproject.toml"), no_cache=True) == 0
  swapped = tmp_path / "swapped.ini"
  swapped.write_text(
    "[importlinter]\nroot_package = dockgrasp_mjx\n\n[importlinter:contract:swapped]\n"
    "name = swapped\ntype = layers\nlayers =\n  dockgrasp_mjx.evaluation\n  dockgrasp_mjx.run\n"
  )
  assert lint_imports(config_filename=str(swapped), no_cache=True) == 1
