"""The ``radiacode`` source: a RadiaCode 10x's real-time count rate or dose rate.

The ``radiacode`` library (PyPI) speaks the device's protocol over USB
(pyusb) or Bluetooth (bleak) and decodes its data buffer
(``RadiaCode.data_buf``): among its records, ``RealTimeData`` holds the count
rate [cps] and the dose rate (the library's unit: x 10^4 is uSv/h, as its
own exporter converts it), each stamped with when the device measured it.
This module reads that buffer every ``poll_s`` of wall time (the device
fills it in real time, whatever the simulator's speed-up) and stamps each
reading on the autopilot's clock at the time the device measured it, not the
time it was read out (:class:`DeviceTimeline`).

The library is blocking; its calls run in a worker thread, except on a
transport that answers from memory (the demo's replay,
``companion.sensors.rehearsal``), which is read on the loop: in lockstep
that keeps the flight the same on every host. Any failure of the library
(the device unplugged: pyusb's ``USBError``, the library's
``ConnectionClosed``) raises :class:`~companion.errors.SensorLost`.
"""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import AsyncIterator, Callable, Iterator
from typing import Any

from companion.config import RadiacodeSource
from companion.config.source import unit_factor
from companion.errors import SensorLost
from companion.sensors import SourceReading

__all__ = ["DOSE_RATE_TO_USV_H", "DeviceTimeline", "RadiacodeSensor", "radiacode_on"]

DOSE_RATE_TO_USV_H = 1.0e4  # the library's dose_rate times this is uSv/h (its exporter's)


class DeviceTimeline:
    """The device's time [ms] put on the autopilot's clock [ms].

    A record read out at the autopilot's ``now_ms`` was measured at or
    before it, so ``now_ms - device_ms`` of the newest record read is an
    upper bound of the offset between the clocks (the read-out's delay
    added); the least such bound seen is taken, as NTP takes the sample of
    least delay. A device clock that drifts against the autopilot's (tens of
    ppm: under 0.1 s over a 20-minute flight) is not followed.

    >>> line = DeviceTimeline()
    >>> line.stamp(1000) is None
    True
    >>> line.read_out(now_ms=50_300, newest_device_ms=1_000)  # read 300 ms late
    >>> line.read_out(now_ms=50_520, newest_device_ms=1_500)  # ... 20 ms late
    >>> line.stamp(1_000), line.stamp(1_500)
    (50020, 50520)
    """

    def __init__(self) -> None:
        self.offset_ms: int | None = None  # autopilot time - device time [ms]

    def read_out(self, *, now_ms: int, newest_device_ms: int) -> None:
        """Records up to ``newest_device_ms`` were read at the autopilot's ``now_ms``."""
        lag = now_ms - newest_device_ms
        self.offset_ms = lag if self.offset_ms is None else min(self.offset_ms, lag)

    def stamp(self, device_ms: int) -> int | None:
        """The autopilot's time of a measurement at ``device_ms``; None before a read-out."""
        return None if self.offset_ms is None else max(0, device_ms + self.offset_ms)


@contextlib.contextmanager
def _usb_replaced_by(transport: Any) -> Iterator[None]:
    """The library's ``Usb`` class answered by ``transport`` while a device is opened.

    radiacode 0.4 opens its transport inside ``RadiaCode.__init__`` (``Usb(...)``
    or ``Bluetooth(...)``) and takes no transport as a parameter: this is its
    seam, the one name it calls to get one.
    """
    import radiacode.radiacode as library

    real = library.Usb
    library.Usb = lambda serial_number=None, **_: transport
    try:
        yield
    finally:
        library.Usb = real


def radiacode_on(transport: Any) -> Any:
    """A ``radiacode.RadiaCode`` opened over ``transport`` (its ``execute(request)``)."""
    from radiacode import RadiaCode

    with _usb_replaced_by(transport):
        return RadiaCode()


class RadiacodeSensor:
    """A ``radiacode`` source (see the module docstring).

    Parameters
    ----------
    source
        The mission's ``sensor.source``.
    sensor_units
        ``sensor.units``; the reading is converted to them (cps as cps,
        uSv/h to nSv/h ...).
    now_ms
        The autopilot's time now [ms]; None until it is heard.
    transport
        In place of USB or Bluetooth: an object with ``execute(request) ->
        radiacode.bytes_buffer.BytesBuffer`` and ``close()`` answering from
        memory (read on the loop, not in a thread).
    """

    def __init__(
        self,
        source: RadiacodeSource,
        *,
        sensor_units: str,
        now_ms: Callable[[], int | None],
        transport: Any = None,
    ) -> None:
        self.source = source
        self.where = source.where
        self.factor = unit_factor(source.units, sensor_units)
        self.now_ms = now_ms
        self.transport = transport
        self.timeline = DeviceTimeline()
        self.records = 0  # real-time records read
        self.is_open = False
        self.delivered = 0  # readings yielded since it was last opened

    async def _call(self, function: Callable[..., Any], *args: Any) -> Any:
        if self.transport is not None:
            return function(*args)
        return await asyncio.to_thread(function, *args)

    def _open(self) -> Any:
        if self.transport is not None:
            return radiacode_on(self.transport)
        from radiacode import RadiaCode

        return RadiaCode(
            bluetooth_mac=self.source.bluetooth_mac, serial_number=self.source.serial_number
        )

    async def readings(self) -> AsyncIterator[SourceReading]:
        """Open the device, then each real-time reading as its buffer is read."""
        from radiacode.types import RealTimeData

        try:
            device = await self._call(self._open)
        except Exception as exc:  # the library raises what its transport does, and bare ones
            raise SensorLost(self.where, f"cannot open: {exc!r}") from exc
        self.is_open, self.delivered = True, 0
        try:
            base = device.base_time()
            while True:
                try:
                    records = await self._call(device.data_buf)
                except Exception as exc:
                    raise SensorLost(self.where, f"{exc!r}") from exc
                now = self.now_ms()
                real_time = [r for r in records if isinstance(r, RealTimeData)]
                if real_time and now is not None:
                    newest = max(r.dt for r in real_time)
                    self.timeline.read_out(now_ms=now, newest_device_ms=_ms(newest - base))
                for record in real_time:
                    self.records += 1
                    raw = (
                        record.count_rate
                        if self.source.reading == "count_rate"
                        else (record.dose_rate * DOSE_RATE_TO_USV_H)
                    )
                    stamp = self.timeline.stamp(_ms(record.dt - base))
                    self.delivered += 1
                    yield SourceReading(stamp, float(raw) * self.factor)
                await asyncio.sleep(self.source.poll_s)
        finally:
            self.is_open = False
            with contextlib.suppress(Exception):
                device.close()


def _ms(delta: Any) -> int:
    """A ``datetime.timedelta`` in whole milliseconds."""
    return round(delta.total_seconds() * 1000.0)
