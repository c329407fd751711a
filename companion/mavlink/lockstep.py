"""The companion's half of the fake autopilot's lockstep (`fakeautopilot.lockstep`).

After each of the autopilot's timed messages, once what came with it has been
handled (the reading placed and fed to the tracker, the setpoint it answers
with sent), the companion says how far in the autopilot's time it has got:
SYSTEM_TIME with ``time_unix_usec`` 0 and ``time_boot_ms`` that time. While
something is still being worked on (a fit in a worker thread, a queued
reading), it says only as far as that thing's arrival, and the sim waits
there. A flight at any ``--speedup`` is then the same flight: the companion's
CPU costs it no sim time, as it would cost none at 1x on a fast host.

It is for the simulator only. PX4 and ArduPilot ignore a SYSTEM_TIME without
a wall time, so a report reaching a real vehicle does nothing.
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable

from companion.mavlink.clock import AutopilotClock
from companion.mavlink.connection import MavLink

__all__ = ["report_progress"]

SETTLE_ROUNDS = 12  # event-loop rounds for what came to be dispatched and handled
RECHECK_S = 0.001  # while something is held, look again this often [s, wall]


async def report_progress(
    link: MavLink, clock: AutopilotClock, held_t: Callable[[], float | None]
) -> None:
    """Forever: say how far in the autopilot's time everything received has been handled.

    Parameters
    ----------
    link
        Where the reports go.
    clock
        The autopilot's clock (it says when the autopilot's time moved on).
    held_t
        The arrival [s, clock] of the oldest thing received and not yet
        answered, or None when nothing is.
    """
    sent = -1
    while True:
        await clock.heard.wait()
        clock.heard.clear()
        reached = clock.latest_boot_ms
        if reached is None:
            continue
        for _ in range(SETTLE_ROUNDS):
            await asyncio.sleep(0)
        while (hold := held_t()) is not None:
            held_ms = clock.autopilot_ms(hold)
            if held_ms is None or held_ms >= reached:
                break
            if held_ms > sent:
                sent = _report(link, held_ms)
            await asyncio.sleep(RECHECK_S)
        if reached > sent:
            sent = _report(link, reached)


def _report(link: MavLink, boot_ms: int) -> int:
    link.send(link.codec.mav.system_time_encode(0, boot_ms & 0xFFFFFFFF))
    return boot_ms
