"""The clocks: fake time wakes sleepers in order; scaled time divides waits; the autopilot's
clock follows the time its messages carry."""

from __future__ import annotations

import asyncio
import time

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.mavlink.clock import AutopilotClock, FakeClock, ScaledClock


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


class Wall:
    """A wall clock moved by hand [s]."""

    def __init__(self) -> None:
        self.t = 1000.0

    def __call__(self) -> float:
        return self.t


def attitude(boot_ms: int, system: int = 1, component: int = 1) -> object:
    """An ATTITUDE as received from ``(system, component)``."""
    packer = mavlink.MAVLink(None, system, component)
    data = mavlink.MAVLink_attitude_message(boot_ms, 0, 0, 0, 0, 0, 0).pack(packer)
    return mavlink.MAVLink(None).parse_buffer(data)[0]


def test_the_autopilot_clock_runs_at_the_hint_until_heard_then_at_the_autopilots_pace() -> None:
    wall = Wall()
    clock = AutopilotClock(200.0, wall=wall)
    wall.t += 0.01
    assert clock.now() == pytest.approx(2.0)  # the hint: 200 x 10 ms
    assert not clock.following
    # the autopilot (a lockstep SITL on a slow host) runs at 20x, not 200x
    boot_ms = 50_000
    for _ in range(40):
        clock.observe(attitude(boot_ms))
        wall.t += 0.05
        boot_ms += 1000  # 1 s of its time per 50 ms of wall
    assert clock.following and clock.rate == pytest.approx(20.0)
    heard = clock.now()  # 50 ms after the last message: 0.25 s on, no more
    wall.t += 0.5  # a lockstep simulator that stalled: its time stood still, so does ours
    assert clock.now() == pytest.approx(heard)
    wall.t += 1.0  # 1.5 s of wall time with nothing: a lost link, the clock runs on
    assert clock.now() - heard == pytest.approx(0.55 * 20.0)
    # its time, from the first message on, plus one offset: continuous with the hint's
    assert clock.autopilot_ms() == pytest.approx(boot_ms - 1000 + 250 + 11_000, abs=2)


def test_the_autopilot_clock_is_continuous_through_a_reboot_and_ignores_others() -> None:
    wall = Wall()
    clock = AutopilotClock(1.0, wall=wall)
    clock.follow(1)
    for ms in range(100_000, 102_000, 100):
        clock.observe(attitude(ms))
        wall.t += 0.1
    at = clock.now()
    clock.observe(attitude(5_000_000, system=2))  # another vehicle's autopilot
    clock.observe(attitude(5_000_000, component=158))  # not an autopilot
    assert clock.now() == pytest.approx(at)
    clock.observe(attitude(300))  # it rebooted: its boot time starts again
    assert clock.reboots == 1 and clock.now() == pytest.approx(at, abs=0.2)
    wall.t += 0.1
    clock.observe(attitude(400))
    assert clock.now() == pytest.approx(at + 0.1, abs=0.2)
    clock.observe(attitude(200))  # older, reordered: time never goes back
    assert clock.now() >= at + 0.1 - 1e-9


async def test_the_autopilot_clocks_waits_last_as_long_as_the_autopilots_time_takes() -> None:
    """Asked 1000x, the autopilot runs 10x: a 0.5 s wait takes its 50 ms, not 0.5 ms."""
    clock = AutopilotClock(1000.0)
    stop = asyncio.Event()

    async def autopilot() -> None:
        start = time.monotonic()
        while not stop.is_set():
            clock.observe(attitude(int((time.monotonic() - start) * 10_000.0)))
            await asyncio.sleep(0.002)

    async with asyncio.TaskGroup() as tasks:
        tasks.create_task(autopilot())
        await asyncio.sleep(0.3)  # the rate is measured
        started = time.monotonic()
        await clock.sleep(0.5)
        took = time.monotonic() - started
        with pytest.raises(TimeoutError):
            async with clock.timeout(0.2):
                await asyncio.Event().wait()
        stop.set()
    assert took >= 0.04  # never early: the autopilot's time had to pass
