"""The companion's lockstep gate: it says how far it has got, holds while it is not done, and
never leaves the fake in silence.

The fake stops waiting for a lockstep client silent for 2 s of wall time
(``fakeautopilot.lockstep``). A closure's estimate at field scale holds the
sim for 6-18 s: the companion must keep saying where it is, or the fake runs
on without it while no setpoint comes (the plume's second look lost OFFBOARD).
And what the companion answers to a time must reach the fake before it says
that time is done, or the answer lands a step later on one host than another.
"""

from __future__ import annotations

import asyncio
import contextlib
from types import SimpleNamespace

import pytest

from companion.mavlink.lockstep import KEEPALIVE_S, LockstepGate


class _Link:
    def __init__(self) -> None:
        self.reports: list[int] = []
        self.gate = None
        self.codec = SimpleNamespace(
            mav=SimpleNamespace(system_time_encode=lambda usec, ms: (usec, ms))
        )

    def send(self, msg: tuple[int, int]) -> None:
        assert msg[0] == 0  # no wall time: a real autopilot ignores it
        self.reports.append(msg[1])


class _Clock:
    """The autopilot last heard at 1000 ms, and silent since (the sim waits for us)."""

    latest_boot_ms = 1000
    reboots = 0

    def autopilot_ms(self, t: float) -> int:
        return round(t * 1000)


def _gate(held: list[float | None]) -> tuple[LockstepGate, _Link]:
    link = _Link()
    gate = LockstepGate(link, _Clock(), lambda: held[0])  # type: ignore[arg-type]
    return gate, link


async def _run_for(seconds: float, *coroutines: object) -> None:
    tasks = [asyncio.ensure_future(c) for c in coroutines]  # type: ignore[call-overload]
    await asyncio.sleep(seconds)
    for task in tasks:
        task.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await task


async def test_a_compute_held_longer_than_the_fakes_patience_is_said_again() -> None:
    held: list[float | None] = [0.9]  # a fit of the reading that came at 900 ms, under way
    gate, link = _gate(held)
    await _run_for(3.0 * KEEPALIVE_S + 0.2, gate(), gate.keepalive())
    assert link.reports[0] == 899  # everything before what is held
    assert len(link.reports) >= 3  # said again, at least every KEEPALIVE_S
    assert set(link.reports) == {899}  # and never further than it has got


async def test_with_the_sim_silent_the_place_said_is_said_again_and_no_further() -> None:
    gate, link = _gate([None])
    gate.sent = 980  # the last step's report went; the time reached (1000) is the gate's to say
    await _run_for(3.0 * KEEPALIVE_S + 0.2, gate.keepalive())
    assert len(link.reports) >= 2 and set(link.reports) == {980}


async def test_the_time_reached_is_said_only_once_what_it_set_off_is_done() -> None:
    held: list[float | None] = [1.0]  # what came at the time reached is still being handled
    gate, link = _gate(held)
    passed = asyncio.ensure_future(gate())
    await asyncio.sleep(0.05)
    assert not passed.done()  # no later time is taken in meanwhile
    assert link.reports == [999]
    held[0] = None  # the answer sent
    async with asyncio.timeout(1):
        await passed
    assert link.reports == [999, 1000]


@pytest.mark.parametrize("latest", [None, 500])
async def test_start_installs_the_gate_and_says_where_it_is(latest: int | None) -> None:
    gate, link = _gate([None])
    gate.clock.latest_boot_ms = latest  # type: ignore[misc]
    gate.start()
    try:
        assert link.gate is gate
        assert link.reports == [latest or 0]  # the fake's sim starts from here
    finally:
        gate.stop()
    assert link.gate is None


async def test_after_a_reboot_the_reports_start_again_from_the_new_boot_time() -> None:
    """The autopilot's time_boot_ms restarts: reports stuck at the old boot's would hold the
    sim where it is until the keep-alive gave up, a minute later."""
    gate, link = _gate([None])
    await gate()
    gate.clock.latest_boot_ms, gate.clock.reboots = 200, 1  # type: ignore[misc]
    await gate()  # back from a reboot, 200 ms into the new boot
    gate.clock.latest_boot_ms = 240  # type: ignore[misc]
    await gate()
    assert link.reports == [1000, 200, 240]
