"""Serial transport (``serial:DEVICE:BAUD``) over pyserial, without blocking the event loop.

pyserial opens and configures the port (baud, raw mode, non-blocking file
descriptor); reads and writes then go straight to that descriptor with
``os.read``/``os.write``, which return at once, and the event loop says when
it is readable or writable (``add_reader`` / ``add_writer``). pyserial's own
``write`` with a zero timeout spins on EAGAIN, so it is not used. This needs
a POSIX system (Linux, macOS), where a serial port is a file descriptor; that
is where the companion runs.
"""

from __future__ import annotations

import asyncio
import functools
import logging
import os

import serial

from companion.errors import LinkClosed, LinkLost
from companion.mavlink.inbox import Inbox

__all__ = ["SerialTransport"]

logger = logging.getLogger(__name__)

_READ_SIZE = 4096  # [bytes]
_MAX_WRITE_BUFFER = 16 * 1024  # [bytes]; at 57600 baud about 3 s of data


class SerialTransport:
    """A serial port as a transport.

    Parameters
    ----------
    device
        Device path, e.g. ``"/dev/ttyACM0"``.
    baud
        Baud rate [bit/s].

    Attributes
    ----------
    dropped_sends
        Bytes-chunks dropped because the port could not take them in time.
    """

    def __init__(self, device: str, baud: int) -> None:
        self.description = f"serial:{device}:{baud}"
        self.device = device
        self.baud = baud
        self.dropped_sends = 0
        self._port: serial.Serial | None = None
        self._inbox: Inbox[bytes] = Inbox()
        self._pending = bytearray()
        self._closed = False
        self._loop: asyncio.AbstractEventLoop | None = None

    async def open(self) -> None:
        """Open and configure the port; raise `LinkLost` if it cannot be opened."""
        loop = asyncio.get_running_loop()
        make = functools.partial(
            serial.Serial, self.device, self.baud, timeout=0, write_timeout=0, exclusive=True
        )
        try:
            port = await loop.run_in_executor(None, make)
        except (serial.SerialException, OSError, ValueError) as exc:
            raise LinkLost(f"{self.description}: {exc}") from exc
        os.set_blocking(port.fileno(), False)  # pyserial opens it so; make it explicit
        self._port, self._loop = port, loop
        loop.add_reader(port.fileno(), self._on_readable)

    def _fail(self, exc: BaseException) -> None:
        logger.warning("%s: %s", self.description, exc)
        self._inbox.fail(LinkLost, f"{self.description}: {exc}")
        self._release()

    def _on_readable(self) -> None:
        if self._port is None:
            return
        try:
            data = os.read(self._port.fileno(), _READ_SIZE)
        except BlockingIOError:
            return
        except OSError as exc:  # EIO: the device went away
            self._fail(exc)
            return
        if not data:
            self._fail(EOFError("end of file on the serial device"))
            return
        self._inbox.put(data)

    async def recv(self) -> bytes:
        """Wait for the next bytes from the port."""
        return await self._inbox.get()

    def send(self, data: bytes) -> None:
        """Write what the port takes now; keep the rest for when it is writable."""
        if self._closed:
            raise LinkClosed(f"{self.description}: closed")
        if self._port is None or self._loop is None:
            self.dropped_sends += 1
            return
        if self._pending:
            if len(self._pending) + len(data) > _MAX_WRITE_BUFFER:
                self.dropped_sends += 1
            else:
                self._pending += data
            return
        written = self._write(data)
        if written is None:
            return
        if written < len(data):
            self._pending += data[written:]
            self._loop.add_writer(self._port.fileno(), self._on_writable)

    def _write(self, data: bytes) -> int | None:
        """Write what the device takes now [bytes]; None if the port failed."""
        assert self._port is not None
        try:
            return os.write(self._port.fileno(), data)
        except BlockingIOError:
            return 0
        except OSError as exc:
            self._fail(exc)
            return None

    def _on_writable(self) -> None:
        if self._port is None or self._loop is None:
            return
        written = self._write(bytes(self._pending))
        if written is None:
            return
        del self._pending[:written]
        if not self._pending:
            self._loop.remove_writer(self._port.fileno())

    def _release(self) -> None:
        port, loop = self._port, self._loop
        self._port = None
        if port is None or loop is None:
            return
        fd = port.fileno()
        loop.remove_reader(fd)
        loop.remove_writer(fd)
        port.close()

    async def close(self) -> None:
        """Close the port; pending `recv` calls raise `LinkClosed`."""
        self._closed = True
        self._inbox.fail(LinkClosed, f"{self.description}: closed")
        self._release()
