"""A search space in config terms: which TrainConfig fields a study varies, and over what.

A TOML or JSON file (`dockgrasp tune --space FILE`), one table per parameter:

  [params.lr]                       # the parameter's name in the study
  field = "sac.learning_rate"       # the TrainConfig field it sets (dotted path)
  low = 1e-4
  high = 1e-3
  log = true                        # log-uniform (floats and ints)

  [params.updates]
  field = "updates_per_step"
  choices = [8, 16, 32]

  [params.width]                    # one value for several fields
  fields = ["sac.actor_hidden", "sac.critic_hidden"]
  choices = [[64, 64, 64], [128, 128, 128], [256, 256, 256]]

or flags, `--param FIELD=SPEC` (the field path is the parameter's name; several fields joined by
`+`): `sac.learning_rate=log:1e-4:1e-3`, `sac.tau=float:0.002:0.02`, `updates_per_step=int:8:32`,
`sac.batch_size=choice:128,256,512`, `sac.actor_hidden+sac.critic_hidden=choice:128x3,256x3`
(`128x3` is (128, 128, 128); `64-128` is (64, 128)).

`--space cpu` and `--space fast` name the built-in spaces (BUILTIN) around those presets.

A range of ints is sampled as ints (`int`, or `low`/`high` both integers in a file); `step`
quantises it. A list choice is sampled by its label (`128x3`), since Optuna's categorical values
are scalars. This module imports neither jax nor optuna.
"""

from __future__ import annotations

import dataclasses
import json
import pathlib
import tomllib
import typing

from dockgrasp_mjx import config

# The fields that each member of one vmapped program may set differently (the trainer's stacked
# hyperparameters, trainer.init_members); every other field shapes the compiled program.
MEMBER_FIELDS = ("sac.learning_rate", "sac.gamma", "sac.tau", "seed")

_WIDTH = "sac.actor_hidden+sac.critic_hidden"
# Spaces around the presets of the same name (presets.py): each holds the preset's own values.
BUILTIN: dict[str, tuple[str, ...]] = {
  "cpu": (
    "sac.learning_rate=log:1e-4:1e-3",
    "sac.batch_size=choice:128,256,512",
    "updates_per_step=choice:8,16,32",
    f"{_WIDTH}=choice:64x3,128x3,256x3",
  ),
  "fast": (
    "sac.learning_rate=log:1e-4:1e-3",
    "sac.batch_size=choice:512,1024,2048",
    "updates_per_step=choice:16,32,64",
    f"{_WIDTH}=choice:128x3,256x3,512x3",
  ),
}


@dataclasses.dataclass(frozen=True)
class Param:
  """One searched parameter.

  Attributes:
    name: its name in the study (a file's table name; a flag's field path).
    fields: the TrainConfig fields it sets (dotted paths), all to the same value.
    low, high: a range (None with choices).
    log: log-uniform over the range.
    integer: sampled as an int.
    step: quantisation of the range (None: continuous).
    choices: the values to choose from (None with a range); lists become tuples.
  """

  name: str
  fields: tuple[str, ...]
  low: float | None = None
  high: float | None = None
  log: bool = False
  integer: bool = False
  step: float | None = None
  choices: tuple | None = None

  @property
  def per_member(self) -> bool:
    """Whether members of one program may differ in it (all its fields are MEMBER_FIELDS)."""
    return all(f in MEMBER_FIELDS for f in self.fields)

  def labels(self) -> list:
    """The categorical values Optuna samples: the choices, a tuple as its label."""
    return [label(c) for c in self.choices]

  def value(self, sampled):
    """The config value of what Optuna sampled (a choice's label back to the choice)."""
    if self.choices is None:
      return int(sampled) if self.integer else float(sampled)
    for c in self.choices:
      if label(c) == sampled:
        return c
    raise ValueError(f"{sampled!r} is not a choice of parameter {self.name} ({self.labels()})")


def label(value) -> str | int | float | bool:
  """A choice as Optuna stores it: scalars as they are, a tuple of ints as 128x3 or 64-128."""
  if not isinstance(value, tuple):
    return value
  if len(set(value)) == 1 and len(value) > 1:
    return f"{value[0]}x{len(value)}"
  return "-".join(str(v) for v in value)


def _tuple_of(text: str) -> tuple[int, ...]:
  if "x" in text:
    size, n = text.split("x", 1)
    return (int(size),) * int(n)
  return tuple(int(v) for v in text.split("-"))


def _scalar(text: str):
  text = text.strip()
  for kind in (int, float):
    try:
      return kind(text)
    except ValueError:
      pass
  if text.lower() in ("true", "false"):
    return text.lower() == "true"
  if "x" in text or "-" in text.strip("-"):
    try:
      return _tuple_of(text)
    except ValueError:
      pass
  return text


def parse_flag(text: str) -> Param:
  """A `--param FIELD=SPEC` flag (see the module's doc)."""
  usage = (
    f"--param {text!r}: expected FIELD=SPEC with SPEC log:LOW:HIGH, float:LOW:HIGH, int:LOW:HIGH "
    "or choice:A,B,C, e.g. --param sac.learning_rate=log:1e-4:1e-3"
  )
  if "=" not in text:
    raise ValueError(usage)
  name, spec = (s.strip() for s in text.split("=", 1))
  kind, _, rest = spec.partition(":")
  fields = tuple(f.strip() for f in name.split("+"))
  if kind == "choice":
    choices = tuple(_scalar(c) for c in rest.split(",") if c.strip())
    return _checked(Param(name, fields, choices=choices))
  parts = rest.split(":")
  if kind not in ("log", "float", "int") or len(parts) not in (2, 3):
    raise ValueError(usage)
  try:
    low, high = float(parts[0]), float(parts[1])
    step = float(parts[2]) if len(parts) == 3 else None
  except ValueError:
    raise ValueError(usage) from None
  integer = kind == "int"
  return _checked(
    Param(name, fields, low=low, high=high, log=kind == "log", integer=integer, step=step)
  )


def _from_table(name: str, t: dict) -> Param:
  known = {"field", "fields", "low", "high", "log", "int", "step", "choices"}
  unknown = set(t) - known
  if unknown:
    raise ValueError(
      f"parameter {name}: unknown keys {sorted(unknown)}; known: {', '.join(sorted(known))}"
    )
  if ("field" in t) == ("fields" in t) and "field" in t:
    raise ValueError(f"parameter {name}: give field or fields, not both")
  fields = tuple(t["fields"]) if "fields" in t else (t.get("field", name),)
  if "choices" in t:
    if any(k in t for k in ("low", "high", "log", "step", "int")):
      raise ValueError(f"parameter {name}: choices or a range (low, high), not both")
    choices = tuple(tuple(c) if isinstance(c, list) else c for c in t["choices"])
    return _checked(Param(name, fields, choices=choices))
  if "low" not in t or "high" not in t:
    raise ValueError(f"parameter {name}: needs low and high, or choices")
  integer = bool(t.get("int", isinstance(t["low"], int) and isinstance(t["high"], int)))
  return _checked(
    Param(
      name,
      fields,
      low=float(t["low"]),
      high=float(t["high"]),
      log=bool(t.get("log", False)),
      integer=integer,
      step=None if t.get("step") is None else float(t["step"]),
    )
  )


def _checked(p: Param) -> Param:
  for f in p.fields:
    field_type(f)  # raises for a field TrainConfig does not have
  if p.choices is not None:
    if not p.choices:
      raise ValueError(f"parameter {p.name}: choices is empty")
    if len({label(c) for c in p.choices}) != len(p.choices):
      raise ValueError(f"parameter {p.name}: choices repeat ({list(p.choices)})")
    for c in p.choices:
      for f in p.fields:
        _coerce(f, c)
    return p
  if not p.low < p.high:
    raise ValueError(f"parameter {p.name}: low ({p.low:g}) must be below high ({p.high:g})")
  if p.log and p.low <= 0:
    raise ValueError(f"parameter {p.name}: a log range needs low > 0, got {p.low:g}")
  if p.log and p.step is not None:
    raise ValueError(f"parameter {p.name}: a log range takes no step")
  for f in p.fields:
    _coerce(f, int(p.low) if p.integer else p.low)
  return p


def field_type(path: str):
  """The type of TrainConfig field `path` (dotted), or ValueError naming the fields there."""
  cls = config.TrainConfig
  parts = path.split(".")
  for i, part in enumerate(parts):
    hints = typing.get_type_hints(cls)
    if part not in hints:
      where = ".".join(parts[:i]) or "TrainConfig"
      names = ", ".join(f.name for f in dataclasses.fields(cls))
      raise ValueError(f"{path}: {where} has no field {part!r}; its fields: {names}")
    t = hints[part]
    if i < len(parts) - 1:
      if not dataclasses.is_dataclass(t):
        raise ValueError(f"{path}: {'.'.join(parts[: i + 1])} is not a config section")
      cls = t
  if dataclasses.is_dataclass(t):
    raise ValueError(f"{path} is a config section; name one of its fields")
  return t


def _coerce(path: str, value):
  """`value` as field `path` holds it (int fields take integral floats; ValueError otherwise)."""
  t = field_type(path)
  origin = typing.get_origin(t)
  if origin is tuple or t is tuple:
    if not isinstance(value, tuple):
      raise ValueError(f"{path} is a tuple; give choices such as 128x3 or [128, 128, 128]")
    return value
  kinds = [a for a in typing.get_args(t) if a is not type(None)] or [t]
  if isinstance(value, bool) or bool in kinds:
    if bool not in kinds:
      raise ValueError(f"{path} is not a bool field, got {value!r}")
    return bool(value)
  if int in kinds and float not in kinds:
    if float(value) != int(value):
      raise ValueError(f"{path} is an int field, got {value!r}")
    return int(value)
  if float in kinds:
    if not isinstance(value, (int, float)):
      raise ValueError(f"{path} is a number field, got {value!r}")
    return float(value)
  if str in kinds:
    return str(value)
  return value


def load(path: pathlib.Path | str) -> list[Param]:
  """The parameters of a TOML (.toml) or JSON file, or of a built-in space's name (see the
  module's doc)."""
  if str(path) in BUILTIN and not pathlib.Path(path).exists():
    return [parse_flag(flag) for flag in BUILTIN[str(path)]]
  path = pathlib.Path(path)
  if not path.is_file():
    raise FileNotFoundError(
      f"--space {path} does not exist; write a TOML file (docs/tuning.md) or name a built-in "
      f"space: {', '.join(BUILTIN)}"
    )
  text = path.read_text()
  try:
    body = json.loads(text) if path.suffix == ".json" else tomllib.loads(text)
  except (ValueError, tomllib.TOMLDecodeError) as e:
    raise ValueError(
      f"--space {path} is not valid {path.suffix.lstrip('.') or 'TOML'}: {e}"
    ) from None
  params = body.get("params")
  if not isinstance(params, dict) or not params:
    raise ValueError(f"--space {path} has no [params.NAME] tables")
  return [_from_table(name, t) for name, t in params.items()]


def combine(params: list[Param]) -> list[Param]:
  """The parameters of a study, each field set by one parameter (ValueError otherwise)."""
  seen: dict[str, str] = {}
  for p in params:
    for f in p.fields:
      if f in seen:
        raise ValueError(f"{f} is searched by both {seen[f]} and {p.name}; keep one")
      seen[f] = p.name
  names = [p.name for p in params]
  if len(set(names)) != len(names):
    raise ValueError(f"parameter names repeat: {names}")
  if not params:
    raise ValueError("the search space is empty; give --space FILE or --param FIELD=SPEC")
  return params


def apply(cfg: config.TrainConfig, params: list[Param], values: dict) -> config.TrainConfig:
  """`cfg` with each parameter's fields set to `values[param.name]` (config values)."""
  for p in params:
    for f in p.fields:
      cfg = _set_field(cfg, f.split("."), _coerce(f, values[p.name]))
  return cfg


def _set_field(obj, parts: list[str], value):
  if len(parts) == 1:
    return dataclasses.replace(obj, **{parts[0]: value})
  inner = getattr(obj, parts[0])
  return dataclasses.replace(obj, **{parts[0]: _set_field(inner, parts[1:], value)})


def structure(params: list[Param], values: dict) -> dict:
  """The values of the parameters that shape the compiled program (not per member)."""
  return {p.name: values[p.name] for p in params if not p.per_member}
