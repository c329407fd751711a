"""What every part of the mission file's schema shares: its errors, its base model, YAML.

>>> str(ConfigError("missions/x.yaml", "mission.start_m", "field required"))
'missions/x.yaml: mission.start_m: field required'
>>> err = FieldTooLargeError("sim.field", "too fine for its size")
>>> err.key, isinstance(err, ValueError)
('sim.field', True)
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, ValidationInfo

__all__ = [
    "ConfigError",
    "FieldTooLargeError",
    "Frozen",
    "Mat2",
    "NonNegative",
    "Positive",
    "Vec2",
    "format_validation_error",
    "mission_relative",
    "read_yaml",
]

Vec2 = tuple[float, float]
Mat2 = tuple[tuple[float, float], tuple[float, float]]
Positive = Annotated[float, Field(gt=0)]
NonNegative = Annotated[float, Field(ge=0)]


# (key, tag) of the schema's tagged unions: sensor.source's kinds (companion.config.source)
_UNION_TAGS = frozenset({("source", "mavlink"), ("source", "lines"), ("source", "radiacode")})


class ConfigError(ValueError):
    """A mission file that cannot be flown: the message names file and field."""

    def __init__(self, path: str | Path, field: str, message: str) -> None:
        self.path = str(path)
        self.field = field
        self.message = message
        where = f"{self.path}: {field}: " if field else f"{self.path}: "
        super().__init__(where + message)


class FieldTooLargeError(ValueError):
    """A simulated field whose grids would not fit (``sim.MAX_GRID_CELLS``); ``key`` is the cause.

    The simulator raises it (``fakeautopilot.truth``); it lives with the schema,
    whose key it names and whose cap it enforces, so that the companion catches
    it without importing the simulator.
    """

    def __init__(self, key: str, message: str) -> None:
        self.key = key
        super().__init__(f"{key}: {message}")


class Frozen(BaseModel):
    """Base of every mission-file model: immutable, unknown keys rejected."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


def format_validation_error(path: str | Path, exc: ValidationError) -> ConfigError:
    """Turn pydantic's first error into ``file: dotted.field: message``."""
    first = exc.errors()[0]
    parts = [str(part) for part in first["loc"]]
    # pydantic names a tagged union's member in the path (sensor.source.lines.regex):
    # the file has no such key, so it is left out (sensor.source.regex)
    parts = [p for i, p in enumerate(parts) if not (i and (parts[i - 1], p) in _UNION_TAGS)]
    field = ".".join(parts)
    message = first["msg"]
    if first["type"] == "extra_forbidden":
        message = "unknown key"
    elif message.startswith("Value error, "):
        message = message.removeprefix("Value error, ")
    return ConfigError(path, field, message)


def mission_relative(value: str | Path, info: ValidationInfo) -> Path:
    """A path a mission file names, relative to that file's folder (the validation context's)."""
    folder = (info.context or {}).get("mission_dir")
    path = Path(value).expanduser()
    if folder is not None and not path.is_absolute():
        path = Path(folder) / path
    return path


def read_yaml(path: str | Path) -> dict[str, Any]:
    """Read a YAML mapping, naming the file in every failure."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(path, "", f"cannot read: {exc.strerror or exc}") from exc
    except UnicodeDecodeError as exc:
        raise ConfigError(path, "", f"not UTF-8 text ({exc.reason} at byte {exc.start})") from exc
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(path, "", f"not valid YAML: {exc}") from exc
    except ValueError as exc:  # PyYAML's own, e.g. a "\U0011FFFF" escape past Unicode's end
        raise ConfigError(path, "", f"not valid YAML: {exc}") from exc
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(path, "", "must be a mapping of keys to values")
    return data
