"""The clocks: fake time wakes sleepers in order; scaled time divides waits."""

from __future__ import annotations

import asyncio
import time

import pytest

from companion.mavlink.clock import FakeClock, ScaledClock


async def test_fake_clock_wakes_sleepers_in_deadline_order(clock: FakeClock) -> None:
    woke: list[tuple[str, float]] = []

    async def sleeper(name: str, dt: float) -> None:
        await clock.sleep(dt)
        woke.append((name, clock.now()))

    async with asyncio.TaskGroup() as tg:
        tg.create_task(sleeper("late", 2.0))
        tg.create_task(sleeper("early", 0.5))
        await clock.advance(1.0)
        assert woke == [("early", 0.5)]
        await clock.advance(1.0)
    assert woke == [("early", 0.5), ("late", 2.0)]
    assert clock.now() == 2.0


async def test_periodic_sleeper_sees_every_tick(clock: FakeClock) -> None:
    ticks: list[float] = []

    async def ticker() -> None:
        while True:
            ticks.append(clock.now())
            await clock.sleep(1.0)

    task = asyncio.create_task(ticker())
    await clock.advance(3.5)
    task.cancel()
    assert ticks == [0.0, 1.0, 2.0, 3.0]


async def test_fake_timeout_fires_at_its_deadline_only(clock: FakeClock) -> None:
    async def wait_forever() -> str:
        async with clock.timeout(2.0):
            await asyncio.Event().wait()
        return "not reached"

    task = asyncio.create_task(wait_forever())
    await clock.advance(1.9)
    assert not task.done()
    await clock.advance(0.1)
    with pytest.raises(TimeoutError):
        await task
    assert clock.pending == 0


async def test_fake_timeout_not_fired_when_block_finishes(clock: FakeClock) -> None:
    async with clock.timeout(1.0):
        await asyncio.sleep(0)
    await clock.advance(5.0)  # the cancelled timer must not hit anything
    async with clock.timeout(None):
        await asyncio.sleep(0)


async def test_fake_clock_refuses_to_go_back(clock: FakeClock) -> None:
    with pytest.raises(ValueError, match="cannot go back"):
        await clock.advance(-1.0)


async def test_scaled_clock_divides_real_waits() -> None:
    clock = ScaledClock(speedup=1000.0)
    start_real, start = time.monotonic(), clock.now()
    await clock.sleep(2.0)  # 2 ms real
    elapsed_real = time.monotonic() - start_real
    assert elapsed_real < 0.5
    assert clock.now() - start >= 2.0
    with pytest.raises(TimeoutError):
        async with clock.timeout(5.0):  # 5 ms real
            await asyncio.Event().wait()


def test_scaled_clock_needs_positive_speedup() -> None:
    with pytest.raises(ValueError, match="speedup must be > 0"):
        ScaledClock(0.0)
