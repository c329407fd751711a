"""``companion sensor SOURCE... --publish URL``: a detector republished on MAVLink.

SOURCE is a mission file (its ``sensor`` section is used) or a kind,
``lines`` or ``radiacode``, followed by the source's keys as ``KEY=VALUE``
(those of ``sensor.source`` in docs/missions.md; ``name``, ``component_id``,
``units``, ``rate_hz`` and ``valid_range`` are the sensor's own), validated
as the mission file's are:

>>> sensor_from_words(["lines", "port=/dev/ttyUSB0", "baud_rate=115200",
...     "regex=CPS, (?P<value>[0-9]+)", "units=cps"]).source.baud_rate
115200
>>> sensor_from_words(["lines", "tcp=127.0.0.1:4001"])
Traceback (most recent call last):
...
companion.config.base.ConfigError: companion sensor: sensor.source: \
give the line's format: one of regex, csv_column, json_field (got none)
"""

from __future__ import annotations

import asyncio
import contextlib
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from companion.config import ConfigError, SensorConfig, format_validation_error, load_mission
from companion.sensors.publish import Published, publish

__all__ = ["republish", "sensor_from_words"]

_SENSOR_KEYS = frozenset({"name", "component_id", "units", "rate_hz", "valid_range"})
_WHERE = "companion sensor"


def _value(text: str) -> Any:
    """A number, a boolean or a list as YAML reads it; anything else the text itself."""
    with contextlib.suppress(yaml.YAMLError):
        value = yaml.safe_load(text)
        if isinstance(value, int | float | bool | list):
            return value
    return text


def sensor_from_words(words: list[str]) -> SensorConfig:
    """The sensor SOURCE... describes (see the module docstring)."""
    if not words:
        raise ConfigError(_WHERE, "SOURCE", "give a mission file, or lines or radiacode and keys")
    first, rest = words[0], words[1:]
    if first.endswith((".yaml", ".yml")) or Path(first).is_file():
        if rest:
            raise ConfigError(_WHERE, "SOURCE", f"a mission file takes no keys ({rest[0]})")
        return load_mission(Path(first)).sensor
    sensor: dict[str, Any] = {}
    source: dict[str, Any] = {"kind": first}
    for word in rest:
        key, equals, text = word.partition("=")
        if not equals or not key:
            raise ConfigError(_WHERE, "SOURCE", f"{word!r} is not KEY=VALUE")
        (sensor if key in _SENSOR_KEYS else source)[key] = _value(text)
    sensor["source"] = source
    try:
        return SensorConfig.model_validate(sensor)
    except ValidationError as exc:
        raise _named(exc) from exc


def _named(exc: ValidationError) -> ConfigError:
    """The error as the mission file's, under ``sensor.``."""
    err = format_validation_error(_WHERE, exc)
    return ConfigError(_WHERE, f"sensor.{err.field}", err.message)


def republish(words: list[str], url: str) -> Published:
    """Read SOURCE... and send its readings on ``url`` until Ctrl-C; what was sent."""
    sensor = sensor_from_words(words)
    if sensor.source.kind == "mavlink":
        raise ConfigError(_WHERE, "sensor.source", "mavlink is already on MAVLink")
    done = Published()
    with contextlib.suppress(KeyboardInterrupt):
        asyncio.run(publish(sensor, url, done=done))
    return done
