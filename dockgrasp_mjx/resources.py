"""Where the package's data files are: the MJCF scenes and the shipped policies.

Both travel in the wheel as package data (pyproject.toml maps `dockgrasp_mjx.assets` to the
top-level `assets/` folder and `dockgrasp_mjx.policies` to `policies/`), so they are found through
`importlib.resources` from a source checkout, an editable install and an installed wheel alike.
"""

from __future__ import annotations

import importlib.resources
import pathlib

# The default policy of `dockgrasp eval policy`: the static-scene SAC trained on in the paper's seas with
# the deployment's scene randomised (policies/wave_sac_cpu_randomized/PROVENANCE.md).
DEFAULT_POLICY = "wave_sac_cpu_randomized"
# The static-scene SAC of the paper's experiment (policies/static_sac_cpu/PROVENANCE.md).
STATIC_POLICY = "static_sac_cpu"
# The policy trained in rough spectral seas (policies/wave_sac_spectral_cpu_3seeds/PROVENANCE.md).
WAVE_POLICY = "wave_sac_spectral_cpu_3seeds/seed_00"
SHIPPED = (DEFAULT_POLICY, STATIC_POLICY, WAVE_POLICY)  # the policies the wheel carries


def _package_dir(package: str, folder: str) -> pathlib.Path:
  """The folder of a package-data package; `folder` (the repository's top-level folder it maps
  to) where the package is not installed, e.g. the checkout on PYTHONPATH."""
  try:
    # A plain folder on disk (the wheel is installed unzipped), so a Path serves MuJoCo's XML
    # loader, which resolves <include> files relative to the scene's own folder.
    return pathlib.Path(str(importlib.resources.files(package)))
  except ModuleNotFoundError:
    return pathlib.Path(__file__).resolve().parents[1] / folder


def mjcf_dir() -> pathlib.Path:
  """The folder of the MJCF scenes (assets/mjcf)."""
  return _package_dir("dockgrasp_mjx.assets", "assets") / "mjcf"


def policy_dir(name: str = DEFAULT_POLICY) -> pathlib.Path:
  """The folder of a shipped policy (policy.msgpack + policy.json), by its path under policies/."""
  path = _package_dir("dockgrasp_mjx.policies", "policies") / name
  if not (path / "policy.msgpack").is_file():
    raise FileNotFoundError(f"no shipped policy {name!r} at {path}; shipped: {', '.join(SHIPPED)}")
  return path


def version() -> str:
  """The installed package's version (its metadata; no jax imported)."""
  import importlib.metadata

  try:
    return importlib.metadata.version("dockgrasp_mjx")
  except importlib.metadata.PackageNotFoundError:
    return "unknown (not installed: pip install .)"
