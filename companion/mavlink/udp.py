"""UDP transports: ``udpin`` (listen, answer the peer it pinned) and ``udpout`` (send to).

Both are thin wrappers over asyncio's datagram endpoints; each datagram is
one chunk for the codec. Socket errors reported by the kernel for a single
datagram (an ICMP "port unreachable" while the vehicle is not up yet) are
counted and logged, not fatal: the link-loss failsafe works from heartbeats.

A ``udpin`` port takes datagrams from anyone who can reach it, so it answers
only the peer its link pinned (`companion.mavlink.peer.PeerPin`: the address
the autopilot's first valid heartbeat came from). Until the link has pinned
one, every datagram goes up with its sender's address (`UdpInTransport.recv_from`)
for the link to judge; once it has, another address's datagrams are dropped
here and counted, unless the link is signed, where a valid signed frame from
the autopilot's ids may still move the peer.
"""

from __future__ import annotations

import asyncio
import logging
from typing import Any

from companion.errors import LinkClosed, LinkLost
from companion.mavlink.inbox import Inbox
from companion.mavlink.peer import PeerPin

__all__ = ["UdpInTransport", "UdpOutTransport"]

logger = logging.getLogger(__name__)


class _DatagramProtocol(asyncio.DatagramProtocol):
    """Feeds received datagrams to an inbox and remembers who sent the last one."""

    def __init__(self, owner: _UdpTransport) -> None:
        self._owner = owner

    def datagram_received(self, data: bytes, addr: Any) -> None:
        self._owner._received(data, addr)

    def error_received(self, exc: Exception) -> None:
        self._owner.socket_errors += 1
        logger.debug("%s: %s", self._owner.description, exc)

    def connection_lost(self, exc: Exception | None) -> None:
        if exc is not None:
            self._owner._inbox.fail(LinkLost, f"{self._owner.description}: {exc}")


class _UdpTransport:
    """What the two UDP transports share."""

    def __init__(self, scheme: str, host: str, port: int) -> None:
        self.description = f"{scheme}:{host}:{port}"
        self.host = host
        self.port = port
        self.socket_errors = 0
        """Datagram errors reported by the kernel (e.g. ICMP port unreachable)."""
        self.dropped_sends = 0
        """Chunks not sent (no peer yet, or the socket refused them)."""
        self._inbox: Inbox[Any] = Inbox()
        self._transport: asyncio.DatagramTransport | None = None
        self._closed = False

    def _received(self, data: bytes, addr: Any) -> None:
        self._inbox.put(data)

    async def _open(self, **endpoint: Any) -> None:
        """Create the datagram endpoint (``local_addr=`` or ``remote_addr=``)."""
        loop = asyncio.get_running_loop()
        try:
            transport, _ = await loop.create_datagram_endpoint(
                lambda: _DatagramProtocol(self), **endpoint
            )
        except OSError as exc:
            raise LinkLost(f"{self.description}: {exc}") from exc
        self._transport = transport

    @property
    def local_address(self) -> tuple[str, int]:
        """Our bound ``(host, port)``: where answers arrive (``udpin`` port 0 picks one)."""
        if self._transport is None:
            raise LinkClosed(f"{self.description}: not open")
        host, port = self._transport.get_extra_info("sockname")[:2]
        return str(host), int(port)

    async def recv(self) -> bytes:
        """Wait for the next datagram."""
        return await self._inbox.get()

    def _sendto(self, data: bytes, addr: Any) -> None:
        if self._closed:
            raise LinkClosed(f"{self.description}: closed")
        if self._transport is None or self._transport.is_closing():
            self.dropped_sends += 1
            return
        try:
            self._transport.sendto(data, addr)
        except OSError as exc:
            self.dropped_sends += 1
            logger.debug("%s: send failed: %s", self.description, exc)

    async def close(self) -> None:
        """Close the socket; pending `recv` calls raise `LinkClosed`."""
        self._closed = True
        self._inbox.fail(LinkClosed, f"{self.description}: closed")
        if self._transport is not None:
            self._transport.close()


class UdpInTransport(_UdpTransport):
    """``udpin:HOST:PORT``: listen on a UDP port, answer only the peer pinned.

    Parameters
    ----------
    host
        Address to bind: the interface the autopilot's link comes in on
        (``"10.41.1.2"``, ``"127.0.0.1"``); ``"0.0.0.0"`` takes every interface.
    port
        Port to bind; 0 picks a free one (see `local_address`).

    Attributes
    ----------
    pin
        The `PeerPin` the link judges senders with (`MavLink` sets it up
        for its signing); it says who the peer is and counts the rest.
    """

    def __init__(self, host: str, port: int) -> None:
        super().__init__("udpin", host, port)
        self.pin = PeerPin(signed=False, where=self.description)

    @property
    def peer(self) -> Any:
        """``(host, port)`` of the pinned peer, or None before it is pinned."""
        return self.pin.address

    async def open(self) -> None:
        """Bind the socket."""
        await self._open(local_addr=(self.host, self.port))

    def _received(self, data: bytes, addr: Any) -> None:
        if not data:
            return
        if addr != self.pin.address and not self.pin.movable:
            self.pin.admit(addr, ())  # counted and dropped, never parsed
            return
        self._inbox.put((data, addr))

    async def recv_from(self) -> tuple[bytes, Any]:
        """Wait for the next datagram and its sender's address."""
        data, addr = await self._inbox.get()
        return data, addr

    async def recv(self) -> bytes:
        """Wait for the next datagram (the link reads `recv_from`, to judge its sender)."""
        return (await self.recv_from())[0]

    def send(self, data: bytes) -> None:
        """Send to the pinned peer; dropped (and counted) until there is one."""
        if self.pin.address is None:
            if self._closed:
                raise LinkClosed(f"{self.description}: closed")
            self.dropped_sends += 1
            return
        self._sendto(data, self.pin.address)


class UdpOutTransport(_UdpTransport):
    """``udpout:HOST:PORT``: send to a fixed address; answers come back to our port.

    The socket is connected to the address, so the kernel picks our source
    address and port, and only datagrams from that address are received
    (PX4 SITL, mavlink-router and MAVProxy's outputs all reply from the port
    they listen on).

    Parameters
    ----------
    host, port
        Where to send.
    """

    def __init__(self, host: str, port: int) -> None:
        super().__init__("udpout", host, port)

    async def open(self) -> None:
        """Create the socket connected to the destination."""
        await self._open(remote_addr=(self.host, self.port))

    def send(self, data: bytes) -> None:
        """Send to the destination."""
        self._sendto(data, None)
