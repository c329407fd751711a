"""Where the companion reads its detector: ``sensor.source`` of the mission file.

``mavlink`` (the default) is NAMED_VALUE_FLOAT from the sensor component, as
before; ``lines`` is a serial port or a TCP socket with one reading a line,
its format declared here; ``radiacode`` a RadiaCode 10x on USB or Bluetooth
through the ``radiacode`` library. Every kind feeds the same intake
(``companion.mission.intake``); the sources themselves are ``companion.sensors``.

>>> LinesSource.model_validate({"kind": "lines", "tcp": "127.0.0.1:4001",
...     "regex": r"CPS=(?P<value>\\d+)"}).where
'tcp 127.0.0.1:4001'
>>> from pydantic import ValidationError
>>> try:
...     LinesSource.model_validate({"kind": "lines", "port": "/dev/ttyUSB0"})
... except ValidationError as exc:
...     print(exc.errors()[0]["msg"])
Value error, give the line's format: one of regex, csv_column, json_field (got none)
"""

from __future__ import annotations

import re
from typing import Annotated, Literal

from pydantic import Field, field_validator, model_validator

from companion.config.base import Frozen, NonNegative, Positive

__all__ = [
    "UNIT_FACTORS",
    "LinesSource",
    "MavlinkSource",
    "RadiacodeSource",
    "SourceConfig",
    "unit_factor",
]

# units a reading may be written in, as (family, the factor to the family's first unit)
UNIT_FACTORS: dict[str, tuple[str, float]] = {
    "cps": ("count rate", 1.0),
    "counts/s": ("count rate", 1.0),
    "cpm": ("count rate", 1.0 / 60.0),
    "counts/min": ("count rate", 1.0 / 60.0),
    "usv/h": ("dose rate", 1.0),
    "nsv/h": ("dose rate", 1.0e-3),
    "msv/h": ("dose rate", 1.0e3),
}


def unit_factor(source_units: str | None, sensor_units: str) -> float:
    """What a reading in ``source_units`` is multiplied by to be in ``sensor_units``.

    Known units of one kind convert (cpm to cps, nSv/h to uSv/h); a count
    rate and a dose rate do not (ValueError); any other pair, or no source
    units, is taken as it is (1.0): ``counts`` are the sensor's own.

    >>> unit_factor("cpm", "cps"), unit_factor("nSv/h", "uSv/h"), unit_factor(None, "counts")
    (0.016666666666666666, 0.001, 1.0)
    >>> unit_factor("cps", "uSv/h")
    Traceback (most recent call last):
    ...
    ValueError: a count rate (cps) cannot be read as a dose rate (uSv/h)
    """
    if source_units is None:
        return 1.0
    have, want = UNIT_FACTORS.get(source_units.lower()), UNIT_FACTORS.get(sensor_units.lower())
    if have is None or want is None:
        return 1.0
    if have[0] != want[0]:
        raise ValueError(
            f"a {have[0]} ({source_units}) cannot be read as a {want[0]} ({sensor_units})"
        )
    return have[1] / want[1]


class MavlinkSource(Frozen):
    """NAMED_VALUE_FLOAT ``sensor.name`` from ``sensor.component_id`` (docs/mavlink.md)."""

    kind: Literal["mavlink"] = "mavlink"


class LinesSource(Frozen):
    """One reading a line, on a serial port (``port``) or a TCP socket (``tcp``).

    The line's format is one of ``regex`` (a named group ``value``),
    ``csv_column`` (a column's header name, or its index from 0) or
    ``json_field`` (a field of a JSON object, dotted for a nested one).
    Each reading is stamped on the autopilot's clock as it arrives, less
    ``latency_s`` (the detector's own delay before it writes the line).
    """

    kind: Literal["lines"]
    port: str | None = None  # a serial device, e.g. /dev/ttyUSB0
    baud_rate: int = Field(default=9600, gt=0)
    tcp: str | None = None  # HOST:PORT of a probe's socket
    regex: str | None = None
    csv_column: str | int | None = None
    csv_delimiter: str = Field(default=",", min_length=1, max_length=1)
    json_field: str | None = None
    units: str | None = None  # what the line's value is in; none: the sensor's units
    latency_s: NonNegative = 0.0  # [s] from the measurement to the line's arrival
    max_line_bytes: int = Field(default=4096, gt=0)

    @field_validator("regex")
    @classmethod
    def _has_value_group(cls, value: str | None) -> str | None:
        if value is None:
            return value
        try:
            compiled = re.compile(value)
        except re.error as exc:
            raise ValueError(f"not a regular expression: {exc}") from exc
        if "value" not in compiled.groupindex:
            raise ValueError("needs a named group (?P<value>...) for the reading")
        return value

    @field_validator("tcp")
    @classmethod
    def _host_port(cls, value: str | None) -> str | None:
        if value is None:
            return value
        host, _, port = value.rpartition(":")
        if not host or not port.isdigit() or not 0 < int(port) < 65536:
            raise ValueError(f"must be HOST:PORT, got {value!r}")
        return value

    @model_validator(mode="after")
    def _one_of_each(self) -> LinesSource:
        if (self.port is None) == (self.tcp is None):
            raise ValueError("give one of port (a serial device) or tcp (HOST:PORT)")
        formats = [f for f in ("regex", "csv_column", "json_field") if getattr(self, f) is not None]
        if len(formats) != 1:
            raise ValueError(
                "give the line's format: one of regex, csv_column, json_field "
                f"(got {', '.join(formats) or 'none'})"
            )
        return self

    @property
    def where(self) -> str:
        """The port or socket, as the crew would say it."""
        return f"serial {self.port}" if self.port is not None else f"tcp {self.tcp}"


class RadiacodeSource(Frozen):
    """A RadiaCode 10x through the ``radiacode`` library: USB, or Bluetooth with ``bluetooth_mac``.

    ``reading`` is its real-time ``count_rate`` [cps] or ``dose_rate``
    [uSv/h]. Each reading is stamped on the autopilot's clock at the time the
    device says it measured it. The device is read every ``poll_s`` of wall
    time (the library's examples read it once a second).
    """

    kind: Literal["radiacode"]
    bluetooth_mac: str | None = None
    serial_number: str | None = None  # which USB device, when several are plugged in
    reading: Literal["count_rate", "dose_rate"] = "count_rate"
    poll_s: Positive = 0.5  # [s, wall]

    @property
    def units(self) -> str:
        """The units of what it reads."""
        return "cps" if self.reading == "count_rate" else "uSv/h"

    @property
    def where(self) -> str:
        """USB or Bluetooth, as the crew would say it."""
        if self.bluetooth_mac is not None:
            return f"radiacode bluetooth {self.bluetooth_mac}"
        return "radiacode usb" + ("" if self.serial_number is None else f" {self.serial_number}")


SourceConfig = Annotated[MavlinkSource | LinesSource | RadiacodeSource, Field(discriminator="kind")]
