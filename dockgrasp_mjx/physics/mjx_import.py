"""`mjx`, imported without mujoco-mjx's notes about its optional Warp backend.

mujoco-mjx 3.17 probes for NVIDIA Warp when imported and prints "Failed to import warp: No module
named 'warp'" (and the same for mujoco_warp) where it is not installed. This project runs MJX's
JAX backend only, so those two lines are noise at every start. They are dropped here, at the one
place the package imports mjx; anything else printed during the import (another reason Warp failed
to load, any other message) passes through unchanged.
"""

from __future__ import annotations

import contextlib
import io
import sys

_NOISE = (
  "Failed to import warp: No module named 'warp'",
  "Failed to import mujoco_warp: No module named 'warp'",
)


def _import_mjx():
  buf = io.StringIO()
  with contextlib.redirect_stdout(buf):
    from mujoco import mjx  # noqa: PLC0415
  kept = [line for line in buf.getvalue().splitlines() if line.strip() not in _NOISE]
  if kept:
    sys.stdout.write("\n".join(kept) + "\n")
  return mjx


mjx = _import_mjx()
