"""TCP client transport (``tcp:HOST:PORT``), as to ArduPilot SITL's port 5760, with reconnect.

The first connection must succeed (`open` raises `LinkLost` otherwise), so a
wrong address fails at once. After that, a dropped connection is retried
every `reconnect_interval_s` until `close`: `recv` simply waits meanwhile,
and `send` drops (and counts) what it cannot send, as a radio would.
"""

from __future__ import annotations

import asyncio
import logging

from companion.errors import LinkClosed, LinkLost
from companion.mavlink.clock import Clock, ScaledClock

__all__ = ["TcpTransport"]

logger = logging.getLogger(__name__)

_READ_SIZE = 4096  # [bytes]
_MAX_WRITE_BUFFER = 64 * 1024  # [bytes]; beyond this the peer is not reading: drop


class TcpTransport:
    """A TCP client that reconnects.

    Parameters
    ----------
    host, port
        The server.
    clock
        Time source for the reconnect delay.
    reconnect_interval_s
        Wait between reconnect attempts [s, clock time].

    Attributes
    ----------
    connects
        Successful connections so far (1 after `open`, +1 per reconnect).
    dropped_sends
        Chunks dropped while disconnected or while the peer was not reading.
    """

    def __init__(
        self,
        host: str,
        port: int,
        *,
        clock: Clock | None = None,
        reconnect_interval_s: float = 1.0,
    ) -> None:
        self.description = f"tcp:{host}:{port}"
        self.host = host
        self.port = port
        self.reconnect_interval_s = reconnect_interval_s
        self.connects = 0
        self.dropped_sends = 0
        self._clock = clock or ScaledClock()
        self._reader: asyncio.StreamReader | None = None
        self._writer: asyncio.StreamWriter | None = None
        self._closed = False

    @property
    def connected(self) -> bool:
        """Whether a connection is up now."""
        return self._writer is not None and not self._writer.is_closing()

    async def _connect(self) -> None:
        self._reader, self._writer = await asyncio.open_connection(self.host, self.port)
        self.connects += 1

    async def open(self) -> None:
        """Connect once; raise `LinkLost` if the server is not there."""
        try:
            await self._connect()
        except OSError as exc:
            raise LinkLost(f"{self.description}: {exc}") from exc

    def _drop_connection(self) -> None:
        if self._writer is not None:
            self._writer.close()
        self._reader = self._writer = None

    async def recv(self) -> bytes:
        """Wait for the next bytes, reconnecting as long as it takes."""
        while True:
            if self._closed:
                raise LinkClosed(f"{self.description}: closed")
            if self._reader is None:
                await self._reconnect()
                continue
            try:
                data = await self._reader.read(_READ_SIZE)
            except OSError as exc:
                logger.warning("%s: connection failed: %s", self.description, exc)
                data = b""
            if data:
                return data
            if not self._closed:
                logger.warning("%s: connection lost; reconnecting", self.description)
            self._drop_connection()

    async def _reconnect(self) -> None:
        await self._clock.sleep(self.reconnect_interval_s)
        if self._closed:
            return
        try:
            await self._connect()
        except OSError as exc:
            logger.debug("%s: reconnect failed: %s", self.description, exc)
            return
        logger.info("%s: reconnected", self.description)

    def send(self, data: bytes) -> None:
        """Write `data`, or drop it while disconnected or the peer is not reading."""
        if self._closed:
            raise LinkClosed(f"{self.description}: closed")
        writer = self._writer
        if writer is None or writer.is_closing():
            self.dropped_sends += 1
            return
        if writer.transport.get_write_buffer_size() > _MAX_WRITE_BUFFER:
            self.dropped_sends += 1
            return
        writer.write(data)

    async def close(self) -> None:
        """Close the connection and stop reconnecting."""
        self._closed = True
        writer = self._writer
        self._drop_connection()
        if writer is not None:
            try:
                await writer.wait_closed()
            except OSError as exc:
                logger.debug("%s: while closing: %s", self.description, exc)
