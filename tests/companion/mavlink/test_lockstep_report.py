"""The companion's lockstep reports: a long hold is said again, never left silent.

The fake stops waiting for a lockstep client silent for 2 s of wall time
(``fakeautopilot.lockstep``). A closure's estimate at field scale holds the
sim for 6-18 s: the companion must keep saying where it is, or the fake runs
on without it while no setpoint comes (the plume's second look lost OFFBOARD).
"""

from __future__ import annotations

import asyncio
import contextlib
from types import SimpleNamespace

import pytest

from companion.mavlink.lockstep import KEEPALIVE_S, report_progress


class _Link:
    def __init__(self) -> None:
        self.reports: list[int] = []
        self.codec = SimpleNamespace(
            mav=SimpleNamespace(system_time_encode=lambda usec, ms: (usec, ms))
        )

    def send(self, msg: tuple[int, int]) -> None:
        assert msg[0] == 0  # no wall time: a real autopilot ignores it
        self.reports.append(msg[1])


class _Clock:
    """The autopilot last heard at 1000 ms, and silent since (the sim waits for us)."""

    def __init__(self) -> None:
        self.heard = asyncio.Event()
        self.heard.set()
        self.latest_boot_ms = 1000
        self.reboots = 0

    def autopilot_ms(self, t: float) -> int:
        return round(t * 1000)


async def _reports_over(seconds: float, held_at_s: float | None) -> list[int]:
    link = _Link()
    task = asyncio.create_task(report_progress(link, _Clock(), lambda: held_at_s))  # type: ignore[arg-type]
    await asyncio.sleep(seconds)
    task.cancel()
    with contextlib.suppress(asyncio.CancelledError):
        await task
    return link.reports


@pytest.mark.parametrize(
    ("held_at_s", "where"),
    [(0.9, 900), (None, 1000)],
    ids=["held-by-a-compute", "nothing-held-sim-silent"],
)
async def test_a_silence_longer_than_the_fakes_patience_is_filled(held_at_s, where):
    reports = await _reports_over(3.0 * KEEPALIVE_S + 0.2, held_at_s)
    assert reports[0] == where
    assert len(reports) >= 3  # said again, at least every KEEPALIVE_S
    assert set(reports) == {where}  # and never further than it has got


async def test_after_a_reboot_the_reports_start_again_from_the_new_boot_time() -> None:
    """The autopilot's time_boot_ms restarts: reports stuck at the old boot's would hold the
    sim where it is until the keep-alive gave up, a minute later."""
    link, clock = _Link(), _Clock()
    task = asyncio.create_task(report_progress(link, clock, lambda: None))  # type: ignore[arg-type]
    await asyncio.sleep(0.05)
    clock.latest_boot_ms, clock.reboots = 200, 1  # back from a reboot, 200 ms into the new boot
    clock.heard.set()
    await asyncio.sleep(0.05)
    clock.latest_boot_ms = 240
    clock.heard.set()
    await asyncio.sleep(0.05)
    task.cancel()
    with contextlib.suppress(asyncio.CancelledError):
        await task
    assert link.reports == [1000, 200, 240]
