"""A table of named plug-ins (environments, agents): built-ins by module path, others registered
at run time or installed under an entry-point group.

  ENVS = plugins.Registry("environment", {"grasp": "dockgrasp_mjx.envs.grasp"},
                          "dockgrasp_mjx.envs", "dockgrasp envs")
  spec = ENVS.get("grasp")          # imports the module on first use, returns its SPEC

A built-in is one line of the table (name -> module that defines `SPEC`); another package adds
its own with `register(spec)` (spec.name is the key) or through the entry-point group (an entry
whose object is the spec or a module with `SPEC`).
"""

from __future__ import annotations

import importlib
from importlib import metadata
from typing import Any


class Registry:
  """Named specs of one kind (anything with a `name` attribute)."""

  def __init__(self, kind: str, builtin: dict[str, str], group: str, listing: str):
    """kind: what a spec is, for messages ("environment"); builtin: name -> module with SPEC;
    group: the entry-point group of installed plug-ins; listing: the command that lists them."""
    self.kind = kind
    self.builtin = dict(builtin)
    self.group = group
    self.listing = listing
    self._specs: dict[str, Any] = {}

  def register(self, spec) -> Any:
    """Adds `spec` under spec.name; ValueError if the name is a built-in one or taken by another
    spec (the same spec again is a no-op)."""
    if spec.name in self.builtin:
      raise ValueError(
        f"{spec.name!r} is a built-in {self.kind}; register yours under another name"
      )
    old = self._specs.get(spec.name)
    if old is not None and old is not spec:
      raise ValueError(f"a {self.kind} named {spec.name!r} is already registered")
    self._specs[spec.name] = spec
    return spec

  def unregister(self, name: str) -> None:
    """Removes a spec added with `register` (built-in names stay)."""
    if name not in self.builtin:
      self._specs.pop(name, None)

  def _entry_points(self) -> dict[str, Any]:
    return {ep.name: ep for ep in metadata.entry_points(group=self.group)}

  def names(self) -> tuple[str, ...]:
    """Every name: the built-in ones, then the registered and installed plug-ins."""
    extra = [n for n in list(self._specs) + list(self._entry_points()) if n not in self.builtin]
    return tuple(self.builtin) + tuple(dict.fromkeys(extra))

  def get(self, name: str):
    """The spec called `name`; ValueError with one line listing the names."""
    if name in self._specs:
      return self._specs[name]
    if name in self.builtin:
      spec = importlib.import_module(self.builtin[name]).SPEC
    else:
      ep = self._entry_points().get(name)
      if ep is None:
        raise ValueError(
          f"unknown {self.kind} {name!r}; registered: {', '.join(self.names())} (`{self.listing}`)"
        )
      obj = ep.load()
      spec = obj.SPEC if hasattr(obj, "SPEC") else obj
    if spec.name != name:
      raise ValueError(f"{self.kind} {name!r} resolves to a spec named {spec.name!r}")
    self._specs[name] = spec
    return spec
