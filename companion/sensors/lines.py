"""The ``lines`` source: one reading a line, on a serial port or a TCP socket.

The bytes come through the MAVLink link's own transports
(``companion.mavlink.serial_port``, ``companion.mavlink.tcp``: pyserial's
port read without blocking the loop; a socket that reconnects by itself);
each whole line is read as the mission says (:class:`LineFormat`) and
stamped on the autopilot's clock as it arrives, less the source's
``latency_s``. A serial device that goes away (EIO, end of file) raises
:class:`~companion.errors.SensorLost`; a TCP probe that drops its socket is
reconnected to, and is silent meanwhile.
"""

from __future__ import annotations

from collections.abc import AsyncIterator, Callable

from companion.config import LinesSource
from companion.errors import LinkError, SensorLost
from companion.mavlink.transport import Transport, open_transport
from companion.sensors import SourceReading
from companion.sensors.line_format import LineFormat

__all__ = ["LinesSensor"]


class LinesSensor:
    """A ``lines`` source (see the module docstring).

    Attributes
    ----------
    lines
        Lines read so far (every one, readings and not).
    is_open
        Whether the port or socket is open now.
    delivered
        Readings (and lines that are none) yielded since it was last opened.
    """

    def __init__(
        self, source: LinesSource, *, sensor_units: str, now_ms: Callable[[], int | None]
    ) -> None:
        self.source = source
        self.where = source.where
        self.format = LineFormat(source, sensor_units=sensor_units)
        self.now_ms = now_ms
        self.lines = 0
        self.is_open = False
        self.delivered = 0

    def _transport(self) -> Transport:
        if self.source.port is not None:
            return open_transport(f"serial:{self.source.port}:{self.source.baud_rate}")
        return open_transport(f"tcp:{self.source.tcp}")

    async def readings(self) -> AsyncIterator[SourceReading]:
        """Open the port or socket, then a reading (or a line that is none) at a time."""
        transport = self._transport()
        try:
            await transport.open()
        except LinkError as exc:
            raise SensorLost(self.where, f"cannot open: {exc}") from exc
        self.is_open, self.delivered = True, 0
        latency_ms = round(self.source.latency_s * 1000.0)
        pending = bytearray()
        try:
            while True:
                try:
                    chunk = await transport.recv()
                except LinkError as exc:
                    raise SensorLost(self.where, str(exc)) from exc
                pending += chunk
                *whole, rest = bytes(pending).split(b"\n")
                pending = bytearray(rest)
                if len(pending) > self.source.max_line_bytes:  # no newline in sight: garbage
                    whole.append(bytes(pending))
                    pending.clear()
                for line in whole:
                    if not line.strip():
                        continue
                    self.lines += 1
                    value, problem = self.format.parse(line)
                    if problem == "header":
                        continue
                    now = self.now_ms()
                    stamp = None if now is None else max(0, now - latency_ms)
                    self.delivered += 1
                    yield SourceReading(stamp, value, problem)
        finally:
            self.is_open = False
            await transport.close()
