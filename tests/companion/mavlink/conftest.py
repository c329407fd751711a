"""Fixtures for the link-layer tests: message sources, a fake clock, two links wired in memory."""

from __future__ import annotations

from collections.abc import AsyncIterator, Callable
from contextlib import AbstractAsyncContextManager, asynccontextmanager

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.mavlink.clock import FakeClock
from companion.mavlink.codec import Codec, Message
from companion.mavlink.connection import MavLink
from companion.mavlink.transport import MemoryTransport, memory_pair


class Source:
    """Makes messages as they come out of the codec when sent by one MAVLink source."""

    def __init__(self, system_id: int, component_id: int) -> None:
        self.codec = Codec(system_id, component_id)
        self.mav = self.codec.mav

    def frame(self, msg: Message) -> bytes:
        return self.codec.encode(msg)

    def __call__(self, msg: Message) -> Message:
        [received] = Codec(255, 190).receive_data(self.codec.encode(msg))
        return received

    def heartbeat(
        self,
        autopilot: int = mavlink.MAV_AUTOPILOT_PX4,
        custom_mode: int = 0,
        *,
        armed: bool = False,
        vehicle_type: int = mavlink.MAV_TYPE_QUADROTOR,
    ) -> Message:
        base = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if armed:
            base |= mavlink.MAV_MODE_FLAG_SAFETY_ARMED
        return self(
            self.mav.heartbeat_encode(
                vehicle_type, autopilot, base, custom_mode, mavlink.MAV_STATE_STANDBY
            )
        )


@pytest.fixture
def autopilot_source() -> Source:
    """The autopilot, at 1/1."""
    return Source(1, 1)


@pytest.fixture
def make_source() -> type[Source]:
    """``make_source(sysid, compid)``: another MAVLink source."""
    return Source


@pytest.fixture
def clock() -> FakeClock:
    return FakeClock()


Wired = Callable[..., AbstractAsyncContextManager[tuple[MavLink, MavLink]]]


@asynccontextmanager
async def _wired(
    clock: FakeClock,
    *,
    heartbeat_rate_hz: float = 1.0,
    vehicle_ids: tuple[int, int] = (1, 1),
    companion_transport: MemoryTransport | None = None,
    vehicle_transport: MemoryTransport | None = None,
) -> AsyncIterator[tuple[MavLink, MavLink]]:
    a, b = memory_pair("companion", "vehicle")
    if companion_transport is not None and vehicle_transport is not None:
        a, b = companion_transport, vehicle_transport
    async with (
        MavLink(a, clock=clock, heartbeat_rate_hz=heartbeat_rate_hz) as companion,
        MavLink(
            b,
            clock=clock,
            system_id=vehicle_ids[0],
            component_id=vehicle_ids[1],
            heartbeat_rate_hz=0,
        ) as vehicle,
    ):
        yield companion, vehicle


@pytest.fixture
def wired(clock: FakeClock) -> Wired:
    """``async with wired() as (companion, vehicle):`` two links joined by a memory pair.

    The companion link is 1/191 with its 1 Hz heartbeat; the "vehicle" link is
    1/1 and sends only what the test sends.
    """

    def make(**kwargs: object) -> AbstractAsyncContextManager[tuple[MavLink, MavLink]]:
        return _wired(clock, **kwargs)  # type: ignore[arg-type]

    return make
