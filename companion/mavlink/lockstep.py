"""The companion's half of the fake autopilot's lockstep (`fakeautopilot.lockstep`).

The companion takes in the autopilot's time one step at a time. Before the
link reads a message that moves the autopilot's time on, `LockstepGate` lets
everything the earlier messages set off run to its end (the reading placed
and fed to the tracker, a timer due at that time fired, the setpoint it
answers with sent), and then says how far in the autopilot's time it has
got: SYSTEM_TIME with ``time_unix_usec`` 0 and ``time_boot_ms`` that time
(after the autopilot reboots, and its ``time_boot_ms`` starts again, from
the new boot's time).
While something is still being worked on (a fit in a worker thread, a queued
reading), it says only as far as that thing's arrival, and waits; the sim
waits there too.

So what the companion does is a function of the messages alone, never of
how many of them a busy host let pile up in its socket, and the fake applies
what it is sent at a time fixed by these reports (`fakeautopilot.server`). A
flight at any ``--speedup``, on an idle or a loaded host, is then the same
flight: the companion's CPU costs it no sim time, as it would cost none at
1x on a fast host.

It is for the simulator only. PX4 and ArduPilot ignore a SYSTEM_TIME without
a wall time, so a report reaching a real vehicle does nothing.
"""

from __future__ import annotations

import asyncio
import time
from collections.abc import Callable

from companion.mavlink.clock import AutopilotClock
from companion.mavlink.connection import MavLink

__all__ = ["KEEPALIVE_S", "LockstepGate"]

# Event-loop rounds for what came to be dispatched and handled: a reading's
# chain (intake, placing, the tracking loop, the setpoint stream) and a clock
# timeout's (the sleeper woken, the scope cancelled, the block's next send).
SETTLE_ROUNDS = 8
MAX_SETTLE_ROUNDS = 1000
RECHECK_S = 0.001  # while something is held, look again this often [s, wall]
KEEPALIVE_S = 0.5  # a silence this long is filled by saying again how far we are [s, wall] ...
KEEPALIVE_FOR_S = 60.0  # ... for at most this long at one place: then the fake may run on


class LockstepGate:
    """Say how far in the autopilot's time everything received has been handled.

    `start` installs it as the link's ``gate`` (`MavLink.gate`): the link
    awaits it before taking in a message of a later time. `stop` when done.

    Parameters
    ----------
    link
        Where the reports go.
    clock
        The autopilot's clock.
    held_t
        The arrival [s, clock] of the oldest thing received and not yet
        answered, or None when nothing is.
    """

    def __init__(
        self, link: MavLink, clock: AutopilotClock, held_t: Callable[[], float | None]
    ) -> None:
        self.link = link
        self.clock = clock
        self.held_t = held_t
        self.sent = -1  # the furthest time said [ms, the autopilot's]
        self._said = _Said()
        self._keepalive: asyncio.Task[None] | None = None
        self._reboots = clock.reboots  # the autopilot's reboots seen (its time restarts)

    def start(self) -> None:
        """Install it on the link, say where we are (the sim waits from now), keep it alive."""
        self.link.gate = self
        self._report(self.clock.latest_boot_ms or 0)
        self._keepalive = asyncio.get_running_loop().create_task(self.keepalive())

    def stop(self) -> None:
        """Take it off the link: the fake waits for us no more after its grace."""
        if self.link.gate is self:
            self.link.gate = None
        if self._keepalive is not None:
            self._keepalive.cancel()
            self._keepalive = None

    async def __call__(self) -> None:
        """Let what came settle, wait out what is held, then say the time reached."""
        reached = self.clock.latest_boot_ms
        if reached is None:
            return
        if self.clock.reboots != self._reboots:  # its time_boot_ms started again: so do we
            self._reboots, self.sent = self.clock.reboots, -1
        await _settle()
        while (hold := self.held_t()) is not None:
            # held, even by what arrived at the time reached: no later time comes in,
            # and we have handled everything only up to just before what is held
            held_ms = self.clock.autopilot_ms(hold)
            if held_ms is None:
                break
            if (handled := min(held_ms - 1, reached)) > self.sent:
                self._report(handled)
            elif self._said.stuck():
                break  # a hold that never ends is a fault: take in the time again
            elif self._said.again():
                self._report(self.sent, again=True)
            await asyncio.sleep(RECHECK_S)
        else:
            await _settle()  # what the end of the hold set off (the setpoint it answers with)
        if reached > self.sent:
            self._report(reached)

    async def keepalive(self) -> None:
        """Forever: fill a silence by saying again where we are (a compute holding the sim).

        The fake stops waiting for a client silent for 2 s of wall time, and
        a closure's estimate at field scale holds the sim for 6-18 s.
        """
        while True:
            await asyncio.sleep(KEEPALIVE_S / 2)
            # only ever the place already said: a new one is the gate's to say, once
            # what came has been handled (a busy host can stall us mid-step for 0.5 s)
            if self.sent >= 0 and self._said.again():
                self._report(self.sent, again=True)

    def _report(self, boot_ms: int, *, again: bool = False) -> None:
        self.link.send(self.link.codec.mav.system_time_encode(0, boot_ms & 0xFFFFFFFF))
        if not again:
            self.sent = boot_ms
            self._said.moved()


async def _settle() -> None:
    """Run the event loop until nothing is ready to run: what came has been handled.

    At least ``SETTLE_ROUNDS`` rounds; then on while CPython's loop has
    callbacks ready (its ``_ready``: there is no public way to ask), so that
    a chain one round longer than usual is not cut off on one host and not
    on another. At most ``MAX_SETTLE_ROUNDS``.
    """
    for _ in range(SETTLE_ROUNDS):
        await asyncio.sleep(0)
    ready = getattr(asyncio.get_running_loop(), "_ready", None)
    if ready is None:
        return
    for _ in range(MAX_SETTLE_ROUNDS):
        if not ready:
            return
        await asyncio.sleep(0)


class _Said:
    """When the last report went, and since when it has said the same place [s, wall].

    A compute at field scale holds the sim for seconds and the fake stops
    waiting after 2 s of silence: so the place is said again every
    ``KEEPALIVE_S``. But never for more than ``KEEPALIVE_FOR_S`` at one
    place: a hold that never ends is a fault, and the fake must still be able
    to run on past it.
    """

    def __init__(self) -> None:
        self.last_wall_s = time.monotonic()
        self.since_wall_s = self.last_wall_s

    def moved(self) -> None:
        self.last_wall_s = self.since_wall_s = time.monotonic()

    def stuck(self) -> bool:
        return time.monotonic() - self.since_wall_s > KEEPALIVE_FOR_S

    def again(self) -> bool:
        now = time.monotonic()
        if now - self.last_wall_s < KEEPALIVE_S or self.stuck():
            return False
        self.last_wall_s = now
        return True
