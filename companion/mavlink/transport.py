"""Byte transports under the MAVLink link, and the in-memory pair for tests.

A transport moves chunks of bytes and knows nothing of MAVLink. The link
(`companion.mavlink.connection.MavLink`) owns one, reads it from one task and
writes to it from anywhere. Sending never blocks and never waits for the
peer: like the radio under it, a transport may drop what it cannot deliver
now (and counts it), because MAVLink is built for a lossy link.

Implementations: `MemoryTransport` (here; `memory_pair` wires two together,
like h11's ``ConnectionPair``), `~companion.mavlink.udp.UdpInTransport`,
`~companion.mavlink.udp.UdpOutTransport`, `~companion.mavlink.tcp.TcpTransport`
and `~companion.mavlink.serial_port.SerialTransport`. `open_transport` makes
the right one from a URL.

Examples
--------
>>> import asyncio
>>> async def demo():
...     companion, vehicle = memory_pair()
...     companion.send(b"ping")
...     return await vehicle.recv()
>>> asyncio.run(demo())
b'ping'
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Protocol

from companion.errors import LinkClosed, LinkLost
from companion.mavlink.clock import Clock, ScaledClock
from companion.mavlink.inbox import Inbox
from companion.mavlink.serial_port import SerialTransport
from companion.mavlink.tcp import TcpTransport
from companion.mavlink.udp import UdpInTransport, UdpOutTransport
from companion.mavlink.url import LinkUrl, parse_url

__all__ = ["MemoryTransport", "Transport", "memory_pair", "open_transport"]


class Transport(Protocol):
    """What the link needs from a byte transport."""

    description: str
    """For logs, e.g. ``"udpin:10.41.1.2:14540"``."""

    async def open(self) -> None:
        """Bind, connect or open the device; raise `LinkLost` if that fails."""
        ...

    async def recv(self) -> bytes:
        """Wait for the next chunk; raise `LinkClosed` after `close`, `LinkLost` on failure."""
        ...

    def send(self, data: bytes) -> None:
        """Send `data` now or drop it; never blocks, never waits for the peer."""
        ...

    async def close(self) -> None:
        """Release the socket or device; idempotent. Pending `recv` calls raise `LinkClosed`."""
        ...


class MemoryTransport:
    """One end of an in-memory byte pipe; make two with `memory_pair`.

    Parameters
    ----------
    name
        For logs.
    on_send
        Optional hook applied to every sent chunk, returning the chunks to
        deliver instead: none (loss), several (split), or changed bytes
        (corruption). Like httpx's ``MockTransport`` handler, it is where a
        test injects faults.

    Attributes
    ----------
    peer
        The other end, set by `memory_pair`.
    sent
        Chunks handed to the peer.
    """

    def __init__(
        self,
        name: str = "memory",
        *,
        on_send: Callable[[bytes], Iterable[bytes]] | None = None,
    ) -> None:
        self.description = name
        self.on_send = on_send
        self.peer: MemoryTransport | None = None
        self.sent = 0
        self._inbox: Inbox[bytes] = Inbox()
        self._closed = False

    async def open(self) -> None:
        """Nothing to open; present for the `Transport` protocol."""
        if self._closed:
            raise LinkClosed(f"{self.description}: closed")

    def deliver(self, data: bytes) -> None:
        """Put `data` in this end's inbox, as if the peer had sent it."""
        if not self._closed:
            self._inbox.put(data)

    def send(self, data: bytes) -> None:
        """Hand `data` (through `on_send`, if set) to the peer; dropped if the peer is closed."""
        if self._closed:
            raise LinkClosed(f"{self.description}: closed")
        chunks = [data] if self.on_send is None else list(self.on_send(data))
        if self.peer is not None:
            for chunk in chunks:
                self.sent += 1
                self.peer.deliver(chunk)

    async def recv(self) -> bytes:
        """Wait for the next chunk from the peer."""
        return await self._inbox.get()

    async def close(self) -> None:
        """Close this end; its pending and later `recv` calls raise `LinkClosed`."""
        self._closed = True
        self._inbox.fail(LinkClosed, f"{self.description}: closed")

    def lose(self, reason: str = "link lost") -> None:
        """Make this end fail as a broken socket would: `recv` raises `LinkLost`."""
        self._inbox.fail(LinkLost, f"{self.description}: {reason}")


def memory_pair(
    a_name: str = "memory-a", b_name: str = "memory-b"
) -> tuple[MemoryTransport, MemoryTransport]:
    """Two `MemoryTransport` ends wired to each other: what one sends, the other receives.

    Returns
    -------
    tuple of MemoryTransport
        ``(a, b)``; give ``a`` to the companion and ``b`` to a fake vehicle.
    """
    a, b = MemoryTransport(a_name), MemoryTransport(b_name)
    a.peer, b.peer = b, a
    return a, b


def open_transport(url: str | LinkUrl, *, clock: Clock | None = None) -> Transport:
    """Make (not yet open) the transport a URL names.

    Parameters
    ----------
    url
        E.g. ``"udpin:10.41.1.2:14540"``; see `companion.mavlink.url`.
    clock
        Time source for the TCP reconnect delay; real time by default.

    Returns
    -------
    Transport

    Raises
    ------
    LinkUrlError
        If `url` does not parse.
    """
    parsed = parse_url(url) if isinstance(url, str) else url
    if parsed.scheme == "udpin":
        return UdpInTransport(parsed.host, parsed.port)
    if parsed.scheme == "udpout":
        return UdpOutTransport(parsed.host, parsed.port)
    if parsed.scheme == "tcp":
        return TcpTransport(parsed.host, parsed.port, clock=clock or ScaledClock())
    return SerialTransport(parsed.device, parsed.baud)
