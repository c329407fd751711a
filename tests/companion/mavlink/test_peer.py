"""A ``udpin`` link takes and answers the autopilot it pinned (`companion.mavlink.peer`), over
real sockets on loopback: the autopilot's first heartbeat pins it, another address is dropped
and never answered, and the peer moves only with a validly signed frame from its ids."""

from __future__ import annotations

import asyncio
from collections.abc import AsyncIterator, Awaitable, Callable

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.mavlink.clock import ScaledClock
from companion.mavlink.codec import Codec
from companion.mavlink.connection import MavLink
from companion.mavlink.peer import PeerPin
from companion.mavlink.signing import LinkSigning, signing_timestamp
from companion.mavlink.transport import open_transport

KEY = bytes(range(32))
WAIT_S = 2.0  # [s, real]; only reached if the test fails


class Socket(asyncio.DatagramProtocol):
    """A bare UDP socket: a vehicle (or an attacker) sending frames, keeping what comes back."""

    def __init__(self) -> None:
        self.received: list[bytes] = []
        self.transport: asyncio.DatagramTransport | None = None

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = transport  # type: ignore[assignment]

    def datagram_received(self, data: bytes, addr: object) -> None:
        self.received.append(data)


@pytest.fixture
async def sockets() -> AsyncIterator[Callable[[], Awaitable[Socket]]]:
    """Makes bare UDP sockets on loopback; closes them all at the end."""
    made: list[Socket] = []

    async def make() -> Socket:
        loop = asyncio.get_running_loop()
        _, sock = await loop.create_datagram_endpoint(Socket, local_addr=("127.0.0.1", 0))
        made.append(sock)
        return sock

    yield make
    for sock in made:
        if sock.transport is not None:
            sock.transport.close()
    await asyncio.sleep(0)


def _autopilot(system: int = 1, *, key: bytes | None = None, t: float = 0.0) -> Codec:
    signing = None if key is None else LinkSigning(key, timestamp=signing_timestamp(1.8e9 + t))
    return Codec(system, 1, signing=signing)


def _heartbeat(codec: Codec) -> bytes:
    return codec.encode(codec.mav.heartbeat_encode(2, 12, 0x81, 0, 4))


def _text(codec: Codec, text: str) -> bytes:
    return codec.encode(codec.mav.statustext_encode(mavlink.MAV_SEVERITY_INFO, text.encode()))


async def _until(condition: Callable[[], bool]) -> None:
    """Until ``condition`` holds (what was sent has been taken in), WAIT_S at most."""
    async with asyncio.timeout(WAIT_S):
        while not condition():
            await asyncio.sleep(0.001)


def _link(signed: bool) -> MavLink:
    """A companion's ``udpin`` link on a free loopback port, signed with KEY or not."""
    signing = LinkSigning(KEY, timestamp=signing_timestamp(1.8e9)) if signed else None
    transport = open_transport("udpin:127.0.0.1:0")
    return MavLink(transport, clock=ScaledClock(), heartbeat_rate_hz=0, signing=signing)


def _port(link: MavLink) -> int:
    return int(link.transport.local_address[1])  # type: ignore[attr-defined]


@pytest.mark.parametrize("signed", [False, True], ids=["unsigned", "signed"])
async def test_the_first_autopilot_heartbeat_pins_the_peer_and_strangers_get_nothing(
    signed: bool, sockets: Callable[[], Awaitable[Socket]]
) -> None:
    key = KEY if signed else None
    async with _link(signed) as link:
        port, pin = _port(link), link.pin
        assert pin is not None
        vehicle, stranger = await sockets(), await sockets()
        assert vehicle.transport is not None and stranger.transport is not None
        autopilot = _autopilot(key=key)
        with link.subscribe("STATUSTEXT") as texts:
            # before the autopilot's heartbeat, nothing is taken, from anyone
            stranger.transport.sendto(_text(autopilot, "before"), ("127.0.0.1", port))
            await _until(lambda: pin.before_pin == 1)
            vehicle.transport.sendto(_heartbeat(autopilot), ("127.0.0.1", port))
            await _until(lambda: pin.ids is not None)
            assert pin.ids == (1, 1)
            # the stranger forges the autopilot's ids, unsigned and with a wrong key
            stranger.transport.sendto(_text(_autopilot(), "forged"), ("127.0.0.1", port))
            wrong = _autopilot(key=bytes(range(1, 33)), t=86400.0)
            stranger.transport.sendto(_text(wrong, "forged, signed"), ("127.0.0.1", port))
            await _until(lambda: pin.other_addresses == 2)
            vehicle.transport.sendto(_text(autopilot, "real"), ("127.0.0.1", port))
            async with asyncio.timeout(WAIT_S):
                got = await texts.get()
            assert got.text == "real"
            link.send(link.codec.mav.statustext_encode(mavlink.MAV_SEVERITY_INFO, b"to you"))
            await _until(lambda: len(vehicle.received) == 1)
        assert stranger.received == []  # never answered
        assert len(vehicle.received) == 1
        assert pin.before_pin == 1 and pin.other_addresses == 2 and pin.moves == 0


async def test_a_signed_autopilot_that_moves_address_is_followed_an_unsigned_one_is_not(
    sockets: Callable[[], Awaitable[Socket]],
) -> None:
    for signed in (True, False):
        async with _link(signed) as link:
            port, pin = _port(link), link.pin
            assert pin is not None
            before, after = await sockets(), await sockets()
            assert before.transport is not None and after.transport is not None
            autopilot = _autopilot(key=KEY if signed else None)
            before.transport.sendto(_heartbeat(autopilot), ("127.0.0.1", port))
            await _until(lambda: pin.address is not None)  # noqa: B023
            after.transport.sendto(_heartbeat(autopilot), ("127.0.0.1", port))  # rebooted
            await _until(lambda: pin.moves + pin.other_addresses == 1)  # noqa: B023
            link.send(link.codec.mav.statustext_encode(mavlink.MAV_SEVERITY_INFO, b"where?"))
            await _until(lambda: len(after.received) + len(before.received) == 1)  # noqa: B023
            assert pin.moves == (1 if signed else 0), signed
            assert (len(after.received), len(before.received)) == ((1, 0) if signed else (0, 1))


def test_a_signed_frame_from_other_ids_does_not_move_the_peer() -> None:
    sender = _autopilot(key=KEY)
    receiver = Codec(signing=LinkSigning(KEY, timestamp=signing_timestamp(1.8e9)))
    [heartbeat] = receiver.receive_data(_heartbeat(sender))
    [other] = receiver.receive_data(_heartbeat(_autopilot(system=2, key=KEY, t=1.0)))
    pin = PeerPin(signed=True)
    assert pin.admit(("10.0.0.1", 1), [heartbeat])
    assert not pin.admit(("10.0.0.9", 1), [other])  # validly signed, but not the autopilot
    assert pin.address == ("10.0.0.1", 1) and pin.moves == 0 and pin.other_addresses == 1
