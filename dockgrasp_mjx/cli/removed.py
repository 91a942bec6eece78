"""Names the command line no longer takes, each refused with its current spelling.

REMOVED is the one table: a removed spelling -> what to type instead (REMOVED_IN: the version
that removed it). `check` raises ValueError with one line (`--preset fast_waves was removed in
0.10; use --preset fast --conditions ...`) at the first removed name of an argv; train / sweep /
eval print it as their `error: ...` line.
"""

from __future__ import annotations

from dockgrasp_mjx import presets

# The train / sweep presets: the scales of before 0.7.0 and the one-word aliases of a (scale,
# conditions), with the current flags that give the same TrainConfig (presets.replacement_flags).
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
# The train / sweep flags of before the conditions had their own name.
TRAIN_FLAGS: dict[str, str] = {"--task": "--conditions"}
REMOVED: dict[str, str] = {**PRESETS, **EVAL_FLAGS, **TRAIN_FLAGS}
REMOVED_IN: dict[str, str] = {
  **dict.fromkeys((*PRESETS, *EVAL_FLAGS), "0.10"),
  **dict.fromkeys(TRAIN_FLAGS, "0.11"),
}


def message(spelling: str, replacement: str) -> str:
  """The one line that a removed spelling (a key of REMOVED) gets."""
  return f"{spelling} was removed in {REMOVED_IN[spelling]}; use {replacement}"


def _value(argv: list[str], flag: str) -> str | None:
  """The last value of `flag` in argv (`--flag V` or `--flag=V`), None if absent."""
  value = None
  for i, a in enumerate(argv):
    if a == flag and i + 1 < len(argv):
      value = argv[i + 1]
    elif a.startswith(flag + "="):
      value = a.partition("=")[2]
  return value


def _given(argv: list[str], flag: str) -> bool:
  return any(a == flag or a.startswith(flag + "=") for a in argv)


def check(argv: list[str], command: str) -> None:
  """Raises ValueError(message) for the first removed name in argv of `dockgrasp COMMAND`:
  a removed --preset (train, sweep; with a legacy scale, the replacement keeps its conditions,
  given as --conditions or the removed --task), a removed train / sweep flag (--task: with its
  value as --conditions) or a removed eval flag."""
  if command in ("train", "sweep"):
    preset = _value(argv, "--preset")
    conditions = _value(argv, "--task") or _value(argv, "--conditions")
    spelling = f"--preset {preset}"
    if spelling in PRESETS:
      replacement = PRESETS[spelling]
      if preset in presets.LEGACY_SCALES and conditions in presets.CONDITIONS:
        replacement = " ".join(presets.replacement_flags(preset, conditions))
      raise ValueError(message(spelling, replacement))
    for flag, new in TRAIN_FLAGS.items():
      if _given(argv, flag):
        value = _value(argv, flag)
        raise ValueError(message(flag, new if value is None else f"{new} {value}"))
  elif command == "eval":
    for a in argv:
      name = a.partition("=")[0]
      if name in EVAL_FLAGS:
        raise ValueError(message(name, EVAL_FLAGS[name]))
