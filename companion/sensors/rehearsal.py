"""The demo's stand-ins for a real detector, played from the simulator's own readings.

``companion demo`` with a ``lines`` or ``radiacode`` source has no device to
read. The fake autopilot still publishes its simulated detector as
NAMED_VALUE_FLOAT (``sensor.name`` from ``sensor.component_id``); a
rehearsal takes each of those values off the companion's link and hands it
to the source as the device would, through the real parts:

- :class:`LinesRehearsal`: a line in the mission's format, written to a
  pseudo-terminal pair (``os.openpty``: the source opens its slave with
  pyserial, as a USB serial port) or to a TCP socket on 127.0.0.1 that the
  source connects to;
- :class:`RadiacodeRehearsal`: a RealTimeData record in the device's
  protocol (:class:`~companion.sensors.radiacode_replay.RadiacodeReplay`),
  read out by the ``radiacode`` library's own decoding.

The source is the rehearsal's (:meth:`Rehearsal.sensor`), so the rehearsal
knows what the source has taken in. In lockstep (`companion.mavlink.lockstep`)
what it wrote holds the flight (:meth:`Rehearsal.held_t`) until the source
has yielded it: a line or a record reaches the intake at the same autopilot
time on every host. It writes only while the source is open (pyserial flushes
a port's input when it opens it).
"""

from __future__ import annotations

import abc
import asyncio
import collections
import contextlib
import json
import os
import socket
from typing import Any, Protocol

from companion.config import LinesSource, RadiacodeSource, SensorConfig
from companion.config.source import unit_factor
from companion.mavlink.connection import MavLink
from companion.sensors.line_format import LineFormat
from companion.sensors.lines import LinesSensor
from companion.sensors.radiacode_device import DOSE_RATE_TO_USV_H, RadiacodeSensor
from companion.sensors.radiacode_replay import RadiacodeReplay

__all__ = ["LinesRehearsal", "RadiacodeRehearsal", "Rehearsal", "rehearsal_for"]

REPLAY_POLL_S = 0.002  # the replayed RadiaCode is read this often [s, wall]: it answers from memory


class _Source(Protocol):
    where: str
    is_open: bool
    delivered: int


class Rehearsal(abc.ABC):
    """What both stand-ins share: feeding from the link, and the hold in lockstep.

    Parameters
    ----------
    sensor
        The mission's ``sensor``: which NAMED_VALUE_FLOAT is the simulator's detector.

    Attributes
    ----------
    fed
        Readings handed to the device so far.
    unplugged
        The device is gone (:meth:`unplug`): it is fed nothing more.
    """

    where: str  # the device, as the crew would say it

    def __init__(self, sensor: SensorConfig) -> None:
        self.config = sensor
        self.fed = 0
        self.unplugged = False
        self._source: _Source | None = None
        self._opened = False  # the source was open at the last feed
        self._base = 0  # ``fed`` when the source last opened
        self._held: collections.deque[tuple[int, float]] = collections.deque()  # (index, t)

    @abc.abstractmethod
    def sensor(self, now_ms: Any) -> Any:
        """The source the runner reads, connected to this device."""

    @abc.abstractmethod
    def _feed(self, time_boot_ms: int, value: float) -> bool:
        """Hand one reading to the device; False if it could not take it."""

    def unplug(self) -> None:
        """Pull the device's cable: the source fails as it would on the vehicle."""
        self.unplugged = True
        self._held.clear()

    def held_t(self) -> float | None:
        """The arrival [s, clock] of the oldest reading written and not yet taken; None if none."""
        source = self._source
        if source is None or not source.is_open or self.unplugged:
            return None
        taken = self._base + source.delivered
        while self._held and self._held[0][0] < taken:
            self._held.popleft()
        return self._held[0][1] if self._held else None

    async def run(self, link: MavLink) -> None:
        """Forever: each of the simulator's readings on ``link`` to the device."""
        cfg = self.config
        with link.subscribe("NAMED_VALUE_FLOAT", maxlen=1024) as sub:
            while True:
                msg = await sub.get()
                name = msg.name
                name = name.decode(errors="replace") if isinstance(name, bytes) else name
                if name.rstrip("\x00") != cfg.name or msg.get_srcComponent() != cfg.component_id:
                    continue
                source = self._source
                if self.unplugged or source is None or not source.is_open:
                    self._opened = False
                    continue
                if not self._opened:  # opened (again): its count starts from here
                    self._opened, self._base = True, self.fed
                    self._held.clear()
                if self._feed(int(msg.time_boot_ms), float(msg.value)):
                    self._held.append((self.fed, link.clock.now()))
                    self.fed += 1


class LinesRehearsal(Rehearsal):
    """A line-writing detector on a pseudo-terminal (``port``) or TCP on 127.0.0.1 (``tcp``).

    Which of the two follows the mission's source; its port or address is
    the rehearsal's own (``where``), in place of the file's.
    """

    def __init__(self, sensor: SensorConfig) -> None:
        super().__init__(sensor)
        source = sensor.source
        assert isinstance(source, LinesSource)
        self.format = LineFormat(source, sensor_units=sensor.units)
        self.factor = unit_factor(source.units, sensor.units)
        self._header_written = False
        self._writer: asyncio.StreamWriter | None = None
        self._server_socket: socket.socket | None = None
        self.master_fd: int | None = None
        self._slave_fd: int | None = None
        if source.port is not None:
            self.master_fd, self._slave_fd = os.openpty()
            os.set_blocking(self.master_fd, False)
            self.source = source.model_copy(update={"port": os.ttyname(self._slave_fd)})
        else:
            self._server_socket = socket.create_server(("127.0.0.1", 0))
            self._server_socket.setblocking(False)
            port = self._server_socket.getsockname()[1]
            self.source = source.model_copy(update={"tcp": f"127.0.0.1:{port}"})
        self.where = self.source.where  # the pty's slave, or the socket's address
        sample = self._line(123.25)
        if self.format.parse(sample) != (123.25 * self.factor, ""):
            raise ValueError(
                f"the demo's stand-in detector writes lines like {sample!r}, which "
                "sensor.source does not read: give the demo a csv_column or json_field, "
                "or a regex that reads a bare number"
            )

    def sensor(self, now_ms: Any) -> LinesSensor:
        source = LinesSensor(self.source, sensor_units=self.config.units, now_ms=now_ms)
        self._source = source
        return source

    def _line(self, value: float) -> bytes:
        source = self.source
        if source.json_field is not None:
            node: Any = value
            for key in reversed(source.json_field.split(".")):
                node = {key: node}
            return json.dumps(node).encode() + b"\n"
        if source.csv_column is not None:
            column = source.csv_column if isinstance(source.csv_column, int) else 1
            cells = ["0"] * column + [repr(value)]
            return source.csv_delimiter.join(cells).encode() + b"\n"
        return repr(value).encode() + b"\n"

    def _header(self) -> bytes:
        name = self.source.csv_column
        if not isinstance(name, str):
            return b""
        return self.source.csv_delimiter.join(["time", name]).encode() + b"\n"

    def _feed(self, time_boot_ms: int, value: float) -> bool:
        data = b"" if self._header_written else self._header()
        self._header_written = True
        data += self._line(value / self.factor)
        if self.master_fd is not None:
            try:
                os.write(self.master_fd, data)
            except OSError:
                return False
            return True
        if self._writer is None:
            self._header_written = False
            return False
        self._writer.write(data)
        return True

    def unplug(self) -> None:
        super().unplug()
        if self.master_fd is not None:
            os.close(self.master_fd)  # the slave's reads fail (EIO), as a pulled USB cable's
            self.master_fd = None
        if self._writer is not None:
            self._writer.close()
            self._writer = None

    async def run(self, link: MavLink) -> None:
        server = None
        if self._server_socket is not None:

            async def connected(_reader: Any, writer: asyncio.StreamWriter) -> None:
                if not self.unplugged:
                    self._writer, self._header_written = writer, False

            server = await asyncio.start_server(connected, sock=self._server_socket)
        try:
            await super().run(link)
        finally:
            if server is not None:
                server.close()
            self.close()

    def close(self) -> None:
        """Release the pty and the socket."""
        for fd in (self.master_fd, self._slave_fd):
            if fd is not None:
                with contextlib.suppress(OSError):
                    os.close(fd)
        self.master_fd = self._slave_fd = None
        if self._writer is not None:
            self._writer.close()
            self._writer = None


class RadiacodeRehearsal(Rehearsal):
    """A RadiaCode whose measurements are the simulator's, read through the library."""

    def __init__(self, sensor: SensorConfig) -> None:
        super().__init__(sensor)
        source = sensor.source
        assert isinstance(source, RadiacodeSource)
        self.replay = RadiacodeReplay()
        self.source = source.model_copy(update={"poll_s": REPLAY_POLL_S})
        self.factor = unit_factor(source.units, sensor.units)
        self.where = "radiacode replay"

    def sensor(self, now_ms: Any) -> RadiacodeSensor:
        source = RadiacodeSensor(
            self.source, sensor_units=self.config.units, now_ms=now_ms, transport=self.replay
        )
        source.where = self.where
        self._source = source
        return source

    def _feed(self, time_boot_ms: int, value: float) -> bool:
        measured = value / self.factor
        if self.source.reading == "count_rate":
            self.replay.measure(time_boot_ms, count_rate=measured, dose_rate=measured * 1e-6)
        else:
            self.replay.measure(
                time_boot_ms, count_rate=0.0, dose_rate=measured / DOSE_RATE_TO_USV_H
            )
        return True

    def unplug(self) -> None:
        super().unplug()
        self.replay.unplug()


def rehearsal_for(sensor: SensorConfig) -> Rehearsal | None:
    """The stand-in for ``sensor.source``'s device; None for ``mavlink``."""
    if isinstance(sensor.source, LinesSource):
        return LinesRehearsal(sensor)
    if isinstance(sensor.source, RadiacodeSource):
        return RadiacodeRehearsal(sensor)
    return None
