"""The companion's half of the fake autopilot's lockstep (`fakeautopilot.lockstep`).

After each of the autopilot's timed messages, once what came with it has been
handled (the reading placed and fed to the tracker, the setpoint it answers
with sent), the companion says how far in the autopilot's time it has got:
SYSTEM_TIME with ``time_unix_usec`` 0 and ``time_boot_ms`` that time. While
something is still being worked on (a fit in a worker thread, a queued
reading), it says only as far as that thing's arrival, and the sim waits
there. A flight at any ``--speedup`` is then the same flight: the companion's
CPU costs it no sim time, as it would cost none at 1x on a fast host.
After the autopilot reboots (its ``time_boot_ms`` starts again, the clock's
``reboots`` counts it), the reports start again from the new boot's time.

It is for the simulator only. PX4 and ArduPilot ignore a SYSTEM_TIME without
a wall time, so a report reaching a real vehicle does nothing.
"""

from __future__ import annotations

import asyncio
import time
from collections.abc import Callable

from companion.mavlink.clock import AutopilotClock
from companion.mavlink.connection import MavLink

__all__ = ["report_progress"]

SETTLE_ROUNDS = 12  # event-loop rounds for what came to be dispatched and handled
RECHECK_S = 0.001  # while something is held, look again this often [s, wall]
KEEPALIVE_S = 0.5  # a silence this long is filled by saying again how far we are [s, wall] ...
KEEPALIVE_FOR_S = 60.0  # ... for at most this long at one place: then the fake may run on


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
    said = _Said()
    reboots = clock.reboots
    while True:
        try:  # not wait_for: in 3.11 it can swallow the cancel that ends the flight
            async with asyncio.timeout(KEEPALIVE_S):
                await clock.heard.wait()
        except TimeoutError:
            # nothing new from the sim, which waits for us (a compute under way holds it
            # where it is): say again how far we are, or it takes us for gone after 2 s
            if sent >= 0 and said.again():
                _report(link, sent)
            continue
        clock.heard.clear()
        reached = clock.latest_boot_ms
        if reached is None:
            continue
        if clock.reboots != reboots:  # its time_boot_ms started again: so do the reports
            reboots, sent = clock.reboots, -1
        for _ in range(SETTLE_ROUNDS):
            await asyncio.sleep(0)
        while (hold := held_t()) is not None:
            held_ms = clock.autopilot_ms(hold)
            if held_ms is None or held_ms >= reached:
                break
            if held_ms > sent:
                sent = _report(link, held_ms)
                said.moved()
            elif said.again():
                _report(link, sent)
            await asyncio.sleep(RECHECK_S)
        if reached > sent:
            sent = _report(link, reached)
            said.moved()


class _Said:
    """When the last report went, and since when it has said the same place [s, wall].

    A compute at field scale holds the sim for seconds (a closure's estimate:
    6-18 s over 1,000 readings) and the fake stops waiting after 2 s of
    silence: so the place is said again every ``KEEPALIVE_S``. But never for
    more than ``KEEPALIVE_FOR_S`` at one place: a hold that never ends is a
    fault, and the fake must still be able to run on past it.
    """

    def __init__(self) -> None:
        self.last_wall_s = time.monotonic()
        self.since_wall_s = self.last_wall_s

    def moved(self) -> None:
        self.last_wall_s = self.since_wall_s = time.monotonic()

    def again(self) -> bool:
        now = time.monotonic()
        if now - self.last_wall_s < KEEPALIVE_S or now - self.since_wall_s > KEEPALIVE_FOR_S:
            return False
        self.last_wall_s = now
        return True


def _report(link: MavLink, boot_ms: int) -> int:
    link.send(link.codec.mav.system_time_encode(0, boot_ms & 0xFFFFFFFF))
    return boot_ms
