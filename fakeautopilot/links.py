"""Transports: ``udpin:``, ``udpout:``, ``tcpin:`` and ``tcp:`` links speaking MAVLink 2.

Each ``Link`` owns a pymavlink ``MAVLink`` parser working on bytes (robust:
garbage between frames is skipped) and one encoder per local component, so
sequence numbers run per component and per link as on a real autopilot.
Transports are asyncio protocols: datagrams and stream chunks arrive as
callbacks, so there are no reader tasks and nothing ever blocks the loop.

URLs, as mavutil and SITL spell them (``?mode=onboard`` marks an onboard
link, which PX4 streams faster)::

    udpin:127.0.0.1:14550     listen; answer the first peer that spoke
    udpout:127.0.0.1:14540    send to that address (PX4 SITL's style)
    tcpin:127.0.0.1:5760      listen; every accepted client is its own link
    tcp:127.0.0.1:5762        connect as a client (retrying)

A ``udpin`` link pins its peer as PX4 and ArduPilot do: the address of the
first good frame it takes (signed and valid where signing is active; PX4
takes an unsigned HEARTBEAT even then); another address's datagrams are
dropped and counted (``Link.other_addresses``), never answered, never routed.
While signing is active a valid signed frame from the peer's ids moves the
peer there; unsigned, it never moves.

>>> parse_endpoint("udpout:127.0.0.1:14540?mode=onboard")
Endpoint(scheme='udpout', host='127.0.0.1', port=14540, kind=<LinkKind.ONBOARD: 'onboard'>)
>>> parse_endpoint("serial:/dev/ttyS0")
Traceback (most recent call last):
...
ValueError: 'serial:/dev/ttyS0': scheme must be one of udpin, udpout, tcpin, tcp
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import cast
from urllib.parse import parse_qs

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from fakeautopilot.signing import AutopilotSigning
from fakeautopilot.vehicle import LinkKind

__all__ = ["Endpoint", "Link", "LinkHub", "parse_endpoint"]

logger = logging.getLogger(__name__)

SCHEMES = ("udpin", "udpout", "tcpin", "tcp")
_ALIASES = {"udp": "udpin", "tcpout": "tcp"}


@dataclass(frozen=True)
class Endpoint:
    """A parsed link URL."""

    scheme: str
    host: str
    port: int
    kind: LinkKind = LinkKind.GCS

    def __str__(self) -> str:
        suffix = "?mode=onboard" if self.kind is LinkKind.ONBOARD else ""
        return f"{self.scheme}:{self.host}:{self.port}{suffix}"


def parse_endpoint(url: str) -> Endpoint:
    """Parse ``scheme:host:port[?mode=onboard|gcs]``; ``ValueError`` names the URL."""
    text, _, query = url.partition("?")
    parts = text.replace("://", ":").split(":")
    scheme = _ALIASES.get(parts[0], parts[0])
    if scheme not in SCHEMES:
        raise ValueError(f"{url!r}: scheme must be one of {', '.join(SCHEMES)}")
    if len(parts) != 3 or not parts[2].isdigit():
        raise ValueError(f"{url!r}: expected {scheme}:HOST:PORT")
    host, port = parts[1] or "127.0.0.1", int(parts[2])
    if not 0 <= port <= 65535:
        raise ValueError(f"{url!r}: port out of range")
    mode = parse_qs(query).get("mode", ["gcs"])[0]
    try:
        kind = LinkKind(mode)
    except ValueError:
        raise ValueError(f"{url!r}: mode must be gcs or onboard") from None
    return Endpoint(scheme, host, port, kind)


@dataclass(eq=False)
class Link:
    """One MAVLink peer (or, for ``udpin``, the last peer that spoke).

    ``send`` is set by the transport; it silently drops when there is no peer
    yet (a ``udpin`` nobody has spoken to) or the transport is closed. With
    ``signing``, its parser drops what fails the autopilot's signing and its
    encoders sign while signing is active (`fakeautopilot.signing`).
    """

    link_id: str
    kind: LinkKind
    _send: Callable[[bytes], None] | None = None
    closed: bool = False
    received: int = 0
    sent: int = 0
    other_addresses: int = 0
    """``udpin``: datagrams dropped from an address other than the pinned peer's."""
    peer_moves: int = 0
    parser: mavlink.MAVLink = field(default_factory=lambda: _parser())
    _encoders: dict[tuple[int, int], mavlink.MAVLink] = field(default_factory=dict)
    signing: AutopilotSigning | None = None

    def __post_init__(self) -> None:
        if self.signing is not None:
            self.parser = self.signing.parser()

    def feed(self, data: bytes) -> list[mavlink.MAVLink_message]:
        """Decode received bytes; garbage and bad CRCs are skipped."""
        messages = self.parser.parse_buffer(data) or []
        good = [m for m in messages if m.get_type() != "BAD_DATA"]
        self.received += len(good)
        return good

    def encode(self, msg: mavlink.MAVLink_message, system_id: int, component_id: int) -> bytes:
        """Pack ``msg`` as sent from ``(system_id, component_id)`` on this link."""
        encoder = self._encoders.get((system_id, component_id))
        if encoder is None:
            encoder = (
                mavlink.MAVLink(None, system_id, component_id)
                if self.signing is None
                else self.signing.encoder(system_id, component_id)
            )
            self._encoders[(system_id, component_id)] = encoder
        data = msg.pack(encoder)
        encoder.seq = (encoder.seq + 1) % 256
        return data

    def send(self, data: bytes) -> None:
        if self.closed or self._send is None:
            return
        self.sent += 1
        self._send(data)


def _parser() -> mavlink.MAVLink:
    parser = mavlink.MAVLink(None)
    parser.robust_parsing = True
    return parser


OnMessage = Callable[[Link, mavlink.MAVLink_message], None]
OnLink = Callable[[Link], None]


class _Datagram(asyncio.DatagramProtocol):
    """A UDP link: to a fixed peer (``udpout``), or to the peer it pins (``udpin``)."""

    def __init__(
        self, link: Link, on_message: OnMessage, fixed_peer: tuple[str, int] | None
    ) -> None:
        self.link = link
        self.on_message = on_message
        self.peer = fixed_peer
        self.learn_peer = fixed_peer is None
        self.peer_ids: tuple[int, int] | None = None
        self.transport: asyncio.DatagramTransport | None = None
        self._strangers: set[tuple[str, int]] = set()
        link._send = self._send

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = cast(asyncio.DatagramTransport, transport)

    def _send(self, data: bytes) -> None:
        if self.transport is not None and self.peer is not None and not self.transport.is_closing():
            self.transport.sendto(data, self.peer)

    def datagram_received(self, data: bytes, addr: tuple[str, int]) -> None:
        if self.link.closed:
            return
        if not self.learn_peer or addr == self.peer:
            messages = self.link.feed(data)
        else:
            messages = self._stranger(data, addr)
        for msg in messages:
            self.on_message(self.link, msg)

    def _stranger(self, data: bytes, addr: tuple[str, int]) -> list[mavlink.MAVLink_message]:
        """A ``udpin`` datagram from another address than the peer's: pin, move or drop."""
        signing = self.link.signing
        signed = signing is not None and signing.active
        if self.peer is not None and not signed:
            return self._drop(addr)
        parser = _parser() if signing is None else signing.parser()  # apart from the peer's
        messages = [m for m in parser.parse_buffer(data) or [] if m.get_type() != "BAD_DATA"]
        if self.peer is None:  # as PX4 and ArduPilot: the first sender of a good frame
            if not messages:
                return []
            self.peer = addr
            self.peer_ids = _ids(messages[0])
            logger.info("%s: the peer is %s:%d (%d/%d)", self.link.link_id, *addr, *self.peer_ids)
        elif any(_ids(m) == self.peer_ids and m.get_signed() for m in messages):
            logger.warning(
                "%s: the peer moved from %s:%d to %s:%d (a valid signed frame)",
                self.link.link_id,
                *self.peer,
                *addr,
            )
            self.peer = addr
            self.link.peer_moves += 1
        else:
            return self._drop(addr)
        self.link.received += len(messages)
        return messages

    def _drop(self, addr: tuple[str, int]) -> list[mavlink.MAVLink_message]:
        self.link.other_addresses += 1
        if addr not in self._strangers and len(self._strangers) < 64:
            self._strangers.add(addr)
            logger.warning("%s: dropping datagrams from %s:%d", self.link.link_id, *addr)
        return []

    def error_received(self, exc: Exception) -> None:
        # ICMP port unreachable while nobody listens on a udpout target: keep sending
        logger.debug("%s: %s", self.link.link_id, exc)


def _ids(msg: mavlink.MAVLink_message) -> tuple[int, int]:
    return msg.get_srcSystem(), msg.get_srcComponent()


class _Stream(asyncio.Protocol):
    def __init__(self, link: Link, on_message: OnMessage, on_close: OnLink) -> None:
        self.link = link
        self.on_message = on_message
        self.on_close = on_close
        self.transport: asyncio.Transport | None = None

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = cast(asyncio.Transport, transport)
        self.link._send = self._send

    def _send(self, data: bytes) -> None:
        if self.transport is not None and not self.transport.is_closing():
            self.transport.write(data)

    def data_received(self, data: bytes) -> None:
        for msg in self.link.feed(data):
            self.on_message(self.link, msg)

    def connection_lost(self, exc: Exception | None) -> None:
        self.link.closed = True
        self.on_close(self.link)


class LinkHub:
    """Opens endpoints and reports links and their messages through callbacks.

    Parameters
    ----------
    on_message
        Called for each decoded message, with its link.
    on_open, on_close
        Called when a link appears (every endpoint, and every accepted TCP
        client) and when it goes away.
    signing
        The autopilot's signing, given to every link (None: no signing).
    """

    def __init__(
        self,
        on_message: OnMessage,
        on_open: OnLink,
        on_close: OnLink,
        signing: AutopilotSigning | None = None,
    ) -> None:
        self.signing = signing
        self.on_message = on_message
        self.on_open = on_open
        self.on_close = on_close
        self.links: list[Link] = []
        self.bound: dict[str, tuple[str, int]] = {}
        self._closers: list[Callable[[], None]] = []
        self._accepted = 0
        self.connect_attempts = 20

    def _add(self, link: Link) -> None:
        self.links.append(link)
        self.on_open(link)

    def _closed(self, link: Link) -> None:
        if link in self.links:
            self.links.remove(link)
        self.on_close(link)

    async def open(self, endpoint: Endpoint) -> tuple[str, int] | None:
        """Open one endpoint; returns the local address it is bound to, if any."""
        loop = asyncio.get_running_loop()
        name = str(endpoint)
        if endpoint.scheme in ("udpin", "udpout"):
            link = Link(name, endpoint.kind, signing=self.signing)
            fixed = (endpoint.host, endpoint.port) if endpoint.scheme == "udpout" else None
            if endpoint.scheme == "udpin":
                local = (endpoint.host, endpoint.port)
            else:
                loopback = endpoint.host in ("127.0.0.1", "localhost")
                local = ("127.0.0.1" if loopback else "0.0.0.0", 0)
            datagram, _ = await loop.create_datagram_endpoint(
                lambda: _Datagram(link, self.on_message, fixed), local_addr=local
            )
            self._closers.append(datagram.close)
            self._add(link)
            address = datagram.get_extra_info("sockname")
        elif endpoint.scheme == "tcpin":

            def accept() -> _Stream:
                self._accepted += 1
                link = Link(f"{name}#{self._accepted}", endpoint.kind, signing=self.signing)
                self._add(link)
                return _Stream(link, self.on_message, self._closed)

            server = await loop.create_server(accept, endpoint.host, endpoint.port)
            self._closers.append(server.close)
            address = server.sockets[0].getsockname()
        else:
            link = Link(name, endpoint.kind, signing=self.signing)
            transport = await self._connect(link, endpoint)
            self._closers.append(transport.close)
            self._add(link)
            address = transport.get_extra_info("sockname")
        bound = (str(address[0]), int(address[1])) if address else None
        if bound is not None:
            self.bound[name] = bound
        return bound

    async def _connect(self, link: Link, endpoint: Endpoint) -> asyncio.BaseTransport:
        loop = asyncio.get_running_loop()
        for attempt in range(self.connect_attempts):
            try:
                transport, _ = await loop.create_connection(
                    lambda: _Stream(link, self.on_message, self._closed),
                    endpoint.host,
                    endpoint.port,
                )
                return transport
            except OSError as exc:
                if attempt + 1 == self.connect_attempts:
                    raise
                logger.info("%s: %s; retrying", endpoint, exc)
                await asyncio.sleep(0.5)
        raise AssertionError("unreachable")

    def close(self) -> None:
        for link in self.links:
            link.closed = True
        for closer in self._closers:
            closer()
        self._closers.clear()
