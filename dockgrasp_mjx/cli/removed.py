"""Names the command line took before 0.10, each refused with its current spelling.

REMOVED is the one table: a removed spelling -> what to type instead. `check` raises ValueError
with one line (`--preset fast_waves was removed in 0.10; use --preset fast --task ...`) at the
first removed name of an argv; train / sweep / eval print it as their `error: ...` line.
"""

from __future__ import annotations

from dockgrasp_mjx import presets

REMOVED_IN = "0.10"

# The train / sweep presets: the scales of before 0.7.0 and the one-word aliases of a (scale,
# task), with the current flags that give the same TrainConfig (presets.replacement_flags).
PRESETS: dict[str, str] = {
  f"--preset {name}": " ".join(presets.replacement_flags(name))
  for name in (*presets.LEGACY_SCALES, *presets.LEGACY_ALIASES)
}
# The eval flags of before the --hull.* fields.
EVAL_FLAGS: dict[str, str] = {
  "--current": "--hull.current-speed",
  "--current-drift-rad": "--hull.current-direction-drift-rad",
  "--current-period-s": "--hull.current-direction-period-s",
  "--current-random-direction": "--hull.current-random-direction",
  "--buoyancy-samples": "--hull.buoyancy-samples",
}
REMOVED: dict[str, str] = {**PRESETS, **EVAL_FLAGS}


def message(spelling: str, replacement: str) -> str:
  """The one line that a removed spelling gets."""
  return f"{spelling} was removed in {REMOVED_IN}; use {replacement}"


def _value(argv: list[str], flag: str) -> str | None:
  """The last value of `flag` in argv (`--flag V` or `--flag=V`), None if absent."""
  value = None
  for i, a in enumerate(argv):
    if a == flag and i + 1 < len(argv):
      value = argv[i + 1]
    elif a.startswith(flag + "="):
      value = a.partition("=")[2]
  return value


def check(argv: list[str], command: str) -> None:
  """Raises ValueError(message) for the first removed name in argv of `dockgrasp COMMAND`:
  a removed --preset (train, sweep; with a legacy scale, the replacement keeps its --task) or a
  removed flag (eval)."""
  if command in ("train", "sweep"):
    preset = _value(argv, "--preset")
    spelling = f"--preset {preset}"
    if spelling in PRESETS:
      replacement = PRESETS[spelling]
      task = _value(argv, "--task")
      if preset in presets.LEGACY_SCALES and task in presets.TASKS:
        replacement = " ".join(presets.replacement_flags(preset, task))
      raise ValueError(message(spelling, replacement))
  elif command == "eval":
    for a in argv:
      name = a.partition("=")[0]
      if name in EVAL_FLAGS:
        raise ValueError(message(name, EVAL_FLAGS[name]))
