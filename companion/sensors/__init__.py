"""The detector's sources on the companion's side: one small protocol, a module per kind.

A source is an async iterator of :class:`SourceReading` (its value in the
sensor's units and the autopilot's time it was measured), opened by
iterating it and closed when the iteration ends. A source that fails under
us (a cable pulled, a socket closed) raises
:class:`~companion.errors.SensorLost`; the runner's intake then hears nothing
and the sensor failsafe acts on the silence. ``mavlink``, the default, is no
source here: its readings come on the autopilot's link, through the same
intake (``companion.mission.intake``).

- ``lines``: :class:`~companion.sensors.lines.LinesSensor` (a serial port or TCP);
- ``radiacode``: :class:`~companion.sensors.radiacode_device.RadiacodeSensor`;
- the demo's stand-ins for both, fed by the simulator: ``companion.sensors.rehearsal``;
- ``companion sensor ... --publish URL``: ``companion.sensors.publish``.
"""

from __future__ import annotations

from collections.abc import AsyncIterator, Awaitable, Callable
from dataclasses import dataclass
from typing import Any, Protocol

from companion.config import LinesSource, RadiacodeSource, SensorConfig
from companion.errors import SensorLost

__all__ = ["REOPEN_S", "SensorSource", "SourceReading", "open_source", "reopened"]

REOPEN_S = 2.0  # a failed source is opened again this often [s, the caller's clock]


@dataclass(frozen=True)
class SourceReading:
    """One reading of a source: when it was measured, and what.

    ``time_boot_ms`` is the autopilot's time it was measured [ms], None
    before the autopilot's clock has been heard; ``value`` is in the
    sensor's units, None when the device sent something that is no reading
    (``problem`` says what: ``unparsed``).
    """

    time_boot_ms: int | None
    value: float | None
    problem: str = ""


class SensorSource(Protocol):
    """What the runner reads: ``where`` (the device, for the crew) and the readings.

    ``is_open`` says whether the device is open now, ``delivered`` how many
    readings it has yielded since it was last opened.
    """

    where: str
    is_open: bool
    delivered: int

    def readings(self) -> AsyncIterator[SourceReading]:
        """Open the device and yield its readings until it fails (`SensorLost`)."""
        ...


def open_source(
    sensor: SensorConfig, now_ms: Callable[[], int | None], *, transport: Any = None
) -> SensorSource | None:
    """The source ``sensor.source`` names, not yet opened; None for ``mavlink``.

    ``now_ms`` is the autopilot's time now [ms] (None until heard): each
    reading is stamped with it. ``transport``: a radiacode transport in
    place of USB or Bluetooth (the demo's replay, ``companion.sensors.rehearsal``).
    """
    source = sensor.source
    if isinstance(source, LinesSource):
        from companion.sensors.lines import LinesSensor

        return LinesSensor(source, sensor_units=sensor.units, now_ms=now_ms)
    if isinstance(source, RadiacodeSource):
        from companion.sensors.radiacode_device import RadiacodeSensor

        return RadiacodeSensor(
            source, sensor_units=sensor.units, now_ms=now_ms, transport=transport
        )
    return None


async def reopened(
    source: SensorSource,
    *,
    sleep: Callable[[float], Awaitable[None]],
    say: Callable[[str], None],
) -> AsyncIterator[SourceReading]:
    """``source``'s readings forever: a failed source is opened again every ``REOPEN_S``.

    ``say`` hears each new failure once (``sensor: serial /dev/ttyUSB0: ...;
    opening it again every 2 s``) and its return (``sensor: ... is back``);
    ``sleep`` waits on the caller's clock.
    """
    lost: str | None = None
    while True:
        try:
            async for item in source.readings():
                if lost is not None:
                    say(f"sensor: {source.where} is back")
                    lost = None
                yield item
        except SensorLost as exc:
            if lost != exc.why:
                say(f"sensor: {exc}; opening it again every {REOPEN_S:g} s")
                lost = exc.why
        await sleep(REOPEN_S)
