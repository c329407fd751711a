"""Which address a ``udpin`` link takes frames from, and answers: the peer it discovered.

A UDP port takes datagrams from anyone who can reach it. Answering "whoever
spoke last", as mavutil does, hands the companion's setpoints to the first
stranger who sends one frame, signed or not; and parsing every sender's
frames into the vehicle's state lets a stranger who shares the port speak for
the autopilot. `PeerPin` is the rule instead, pure (no socket, no clock):

- **Unpinned**, a datagram is taken only if it holds the HEARTBEAT of the
  peer we wait for (`is_autopilot_heartbeat` by default), which the codec has
  already checked (signed and valid, where the link is signed): its address
  becomes the peer, and its sender's ids the peer's ids. Every other datagram
  is dropped (``before_pin``).
- **Pinned**, the peer's datagrams are taken. A datagram from another address
  is dropped and counted (``other_addresses``), never answered, never parsed
  into the vehicle's state, with one exception: on a signed link, a frame
  from the peer's ids that carries a valid signature moves the peer there (a
  real autopilot changes address on a reboot or behind a new router); the
  move is logged and counted (``moves``). On an unsigned link the peer never
  moves: anyone can forge the ids, and only the address is left to trust.

Without signing a forged frame *from the pinned address* still gets in: an
attacker who can send from the autopilot's own address (or spoof it, as UDP
allows on a shared network) is stopped only by signing.

Examples
--------
>>> from companion.mavlink.codec import Codec
>>> px4 = Codec(system_id=1, component_id=1)
>>> [heartbeat] = Codec().receive_data(px4.encode(px4.mav.heartbeat_encode(2, 12, 0, 0, 4)))
>>> pin = PeerPin(signed=False)
>>> pin.admit(("10.0.0.9", 5000), [])             # nothing from the autopilot yet
False
>>> pin.admit(("10.41.1.1", 14580), [heartbeat])  # the autopilot's first heartbeat
True
>>> pin.address, pin.ids
(('10.41.1.1', 14580), (1, 1))
>>> pin.admit(("10.0.0.9", 5000), [heartbeat])    # its ids, from elsewhere, unsigned
False
>>> pin.before_pin, pin.other_addresses, pin.moves
(1, 1, 0)
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.mavlink.autopilot import identify_autopilot
from companion.mavlink.codec import Message

__all__ = ["PeerPin", "any_heartbeat", "is_autopilot_heartbeat"]

logger = logging.getLogger(__name__)

Address = Any
"""A socket address as asyncio gives it: ``(host, port)``, or a longer tuple for IPv6."""


def is_autopilot_heartbeat(msg: Message) -> bool:
    """Whether `msg` is an autopilot's HEARTBEAT (not a ground station's, a camera's, ours)."""
    return msg.get_type() == "HEARTBEAT" and identify_autopilot(msg) is not None


def any_heartbeat(msg: Message) -> bool:
    """Whether `msg` is any HEARTBEAT: the peer rule of a port any one component may take."""
    return bool(msg.get_type() == "HEARTBEAT")


class PeerPin:
    """The one peer address of a ``udpin`` link (see the module docstring).

    Parameters
    ----------
    signed
        Whether the link checks MAVLink 2 signing; only then can the peer move.
    is_peer
        Which HEARTBEAT pins the peer (default: an autopilot's).
    where
        For the log lines, e.g. ``"udpin:10.41.1.2:14540"``.

    Attributes
    ----------
    address
        The peer's address, or None before it is pinned.
    ids
        The peer's ``(system_id, component_id)``, or None.
    before_pin
        Datagrams dropped before the peer was found.
    other_addresses
        Datagrams dropped since, from any other address.
    moves
        Times the peer moved (signed links only).
    """

    def __init__(
        self,
        *,
        signed: bool,
        is_peer: Callable[[Message], bool] = is_autopilot_heartbeat,
        where: str = "udpin",
    ) -> None:
        self.signed = signed
        self.is_peer = is_peer
        self.where = where
        self.address: Address | None = None
        self.ids: tuple[int, int] | None = None
        self.before_pin = 0
        self.other_addresses = 0
        self.moves = 0
        self._strangers: set[Address] = set()

    @property
    def movable(self) -> bool:
        """Whether a datagram from another address can still be taken (and must be parsed)."""
        return self.address is None or self.signed

    def admit(self, address: Address, messages: Sequence[Message]) -> bool:
        """Whether to take `messages`, the good frames of one datagram from `address`.

        Pins the peer or moves it as the rule says; counts what it drops.
        """
        if self.address is not None and address == self.address:
            return True
        if self.address is None:
            for msg in messages:
                if self.is_peer(msg):
                    self.address = address
                    self.ids = (msg.get_srcSystem(), msg.get_srcComponent())
                    logger.info(
                        "%s: the peer is %s (%d/%d): other addresses are dropped",
                        self.where,
                        _text(address),
                        *self.ids,
                    )
                    return True
            self.before_pin += 1
            return False
        if self.signed and self._signed_by_peer(messages):
            logger.warning(
                "%s: the peer %d/%d moved from %s to %s (a valid signed frame)",
                self.where,
                *(self.ids or (0, 0)),
                _text(self.address),
                _text(address),
            )
            self.address = address
            self.moves += 1
            return True
        self.other_addresses += 1
        if address not in self._strangers and len(self._strangers) < 64:
            self._strangers.add(address)
            logger.warning(
                "%s: dropping datagrams from %s: the peer is %s",
                self.where,
                _text(address),
                _text(self.address),
            )
        return False

    def _signed_by_peer(self, messages: Sequence[Message]) -> bool:
        return any(
            (msg.get_srcSystem(), msg.get_srcComponent()) == self.ids
            and msg.get_signed()
            and msg.get_msgId() != mavlink.MAVLINK_MSG_ID_RADIO_STATUS
            for msg in messages
        )

    def counters(self) -> dict[str, Any]:
        """For the flight's summary: the peer, and what was dropped."""
        return {
            "peer": None if self.address is None else _text(self.address),
            "other_addresses": self.other_addresses,
            "before_peer": self.before_pin,
            "peer_moves": self.moves,
        }


def _text(address: Address) -> str:
    if isinstance(address, tuple) and len(address) >= 2:
        return f"{address[0]}:{address[1]}"
    return str(address)
