"""Two links wired in memory (h11's ConnectionPair): what one sends, the other receives."""

from __future__ import annotations

import asyncio
import random
from collections.abc import Callable
from contextlib import AbstractAsyncContextManager

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.errors import LinkClosed, LinkLost
from companion.mavlink.clock import FakeClock
from companion.mavlink.connection import LinkState, MavLink
from companion.mavlink.transport import MemoryTransport, memory_pair

Wired = Callable[..., AbstractAsyncContextManager[tuple[MavLink, MavLink]]]


def statustext(link: MavLink, text: str) -> None:
    link.send(link.codec.mav.statustext_encode(mavlink.MAV_SEVERITY_INFO, text.encode()))


async def test_what_one_sends_the_other_receives(wired: Wired, clock: FakeClock) -> None:
    async with wired(heartbeat_rate_hz=0) as (companion, vehicle):
        with vehicle.subscribe("STATUSTEXT") as texts:
            for i in range(5):
                statustext(companion, f"hello {i}")
            got = [await texts.get() for _ in range(5)]
    assert [m.text for m in got] == [f"hello {i}" for i in range(5)]
    assert {(m.get_srcSystem(), m.get_srcComponent()) for m in got} == {(1, 191)}
    assert [m.get_seq() for m in got] == [0, 1, 2, 3, 4]


async def test_companion_heartbeat_at_1_hz_as_onboard_controller(
    wired: Wired, clock: FakeClock
) -> None:
    async with wired() as (_, vehicle):
        with vehicle.subscribe("HEARTBEAT") as heartbeats:
            await clock.advance(3.5)
            got = [heartbeats.get_nowait() for _ in range(len(heartbeats))]
    assert len(got) == 4  # at t = 0, 1, 2 and 3 s
    for hb in got:
        assert hb.type == mavlink.MAV_TYPE_ONBOARD_CONTROLLER
        assert hb.autopilot == mavlink.MAV_AUTOPILOT_INVALID
        assert (hb.get_srcSystem(), hb.get_srcComponent()) == (1, 191)


async def test_state_goes_one_way_and_a_closed_link_is_not_reused(clock: FakeClock) -> None:
    a, _ = memory_pair()
    link = MavLink(a, clock=clock)
    assert link.state is LinkState.UNOPENED
    with pytest.raises(LinkClosed):
        statustext(link, "too early")
    async with link:
        assert link.state is LinkState.OPENED
    assert link.state is LinkState.CLOSED
    with pytest.raises(LinkClosed):
        statustext(link, "too late")
    with pytest.raises(LinkClosed, match="cannot be opened twice"):
        async with link:
            pass


async def test_subscription_ends_when_the_link_closes(wired: Wired) -> None:
    async with wired() as (companion, _):
        sub = companion.subscribe("HEARTBEAT")
    assert [m async for m in sub] == []
    with pytest.raises(LinkClosed):
        await sub.get()
    late = companion.subscribe()
    with pytest.raises(LinkClosed):
        await late.get()


async def test_slow_subscriber_drops_its_oldest_and_never_starves_another(
    wired: Wired, clock: FakeClock
) -> None:
    async with wired(heartbeat_rate_hz=0) as (companion, vehicle):
        slow = vehicle.subscribe("STATUSTEXT", maxlen=4)
        fast = vehicle.subscribe("STATUSTEXT", maxlen=8)
        got: list[str] = []

        async def consume() -> None:
            async for msg in fast:
                got.append(msg.text)

        consumer = asyncio.create_task(consume())
        for i in range(100):
            statustext(companion, f"m{i}")
            await asyncio.sleep(0)  # the reader and the fast consumer keep up
        await clock.settle()
        consumer.cancel()
    assert got == [f"m{i}" for i in range(100)]
    assert fast.dropped == 0
    assert slow.dropped == 96
    assert [slow.get_nowait().text for _ in range(4)] == ["m96", "m97", "m98", "m99"]


async def test_filters_by_type_and_source(clock: FakeClock) -> None:
    a, b = memory_pair()
    async with MavLink(a, clock=clock, heartbeat_rate_hz=0) as companion:
        gcs = MavLink(b, clock=clock, system_id=255, component_id=190, heartbeat_rate_hz=0)
        autopilot_frames = MavLink(
            MemoryTransport(), clock=clock, system_id=1, component_id=1, heartbeat_rate_hz=0
        )
        with (
            companion.subscribe("STATUSTEXT", system_id=1, component_id=1) as from_autopilot,
            companion.subscribe("STATUSTEXT", system_id=255) as from_gcs,
            companion.subscribe() as everything,
        ):
            for text, codec in (("ap", autopilot_frames.codec), ("gcs", gcs.codec)):
                msg = codec.mav.statustext_encode(6, text.encode())
                b.send(codec.encode(msg))
            b.send(gcs.codec.encode(gcs.codec.mav.ping_encode(0, 0, 0, 0)))
            await asyncio.sleep(0)
            await asyncio.sleep(0)
            assert [m.text for m in (from_autopilot.get_nowait(),)] == ["ap"]
            assert from_autopilot.get_nowait() is None
            assert from_gcs.get_nowait().text == "gcs"
            assert len(everything) == 3
            latest = companion.latest("STATUSTEXT")
            assert latest is not None and latest[0].text == "gcs"
            by_ap = companion.latest("STATUSTEXT", system_id=1)
            assert by_ap is not None and by_ap[0].text == "ap"
            assert companion.latest("ATTITUDE") is None
            assert set(companion.latest_by_source("STATUSTEXT")) == {(1, 1), (255, 190)}


async def test_our_own_messages_looped_back_are_ignored(clock: FakeClock) -> None:
    loop = MemoryTransport("loopback")
    loop.peer = loop  # a router that echoes everything back
    async with MavLink(loop, clock=clock) as link:
        with link.subscribe() as everything:
            statustext(link, "echo")
            await clock.settle()
            assert len(everything) == 0
        assert link.codec.stats.messages == 2  # heartbeat and statustext, decoded, dropped


async def test_stream_cut_into_bytes_with_garbage_still_arrives(clock: FakeClock) -> None:
    rng = random.Random(4)

    def mangle(data: bytes) -> list[bytes]:
        noisy = bytes(rng.randrange(256) for _ in range(5)) + data
        return [noisy[i : i + 1] for i in range(len(noisy))]

    a, b = memory_pair()
    b.on_send = mangle
    async with (
        MavLink(a, clock=clock, heartbeat_rate_hz=0) as companion,
        MavLink(b, clock=clock, heartbeat_rate_hz=0, component_id=1) as vehicle,
    ):
        with companion.subscribe("STATUSTEXT") as texts:
            for i in range(20):
                statustext(vehicle, f"t{i}")
            # filler so that a false start in the last garbage is resolved
            for _ in range(15):
                vehicle.send(vehicle.codec.mav.ping_encode(0, 0, 0, 0))
            async with clock.timeout(1.0):
                got = [(await texts.get()).text for _ in range(20)]
    assert got == [f"t{i}" for i in range(20)]
    assert companion.codec.stats.skipped_bytes >= 5 * 35


async def test_transport_failure_ends_subscriptions_with_link_lost(
    wired: Wired, clock: FakeClock
) -> None:
    a, b = memory_pair()
    async with wired(companion_transport=a, vehicle_transport=b) as (companion, _):
        sub = companion.subscribe("HEARTBEAT")
        a.lose("serial cable pulled")
        with pytest.raises(LinkLost, match="serial cable pulled"):
            await sub.get()
        assert isinstance(companion.failure, LinkLost)
        with pytest.raises(LinkLost):
            await companion.subscribe().get()
        assert companion.state is LinkState.OPENED  # the owner decides what to do


async def test_wait_for_times_out_on_the_link_clock(wired: Wired, clock: FakeClock) -> None:
    async with wired() as (companion, _):
        task = asyncio.create_task(companion.wait_for("ATTITUDE", timeout_s=2.0))
        await clock.advance(2.0)
        with pytest.raises(TimeoutError):
            await task


def test_time_boot_ms_follows_the_clock() -> None:
    clock = FakeClock(start=12.3456)
    assert MavLink(MemoryTransport(), clock=clock).time_boot_ms == 12345


def test_negative_heartbeat_rate_is_refused() -> None:
    with pytest.raises(ValueError, match="heartbeat_rate_hz"):
        MavLink(MemoryTransport(), heartbeat_rate_hz=-1.0)
