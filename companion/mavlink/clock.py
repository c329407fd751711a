"""Time sources for the asyncio shell: the autopilot's, real, sped-up, and fake.

Every rate, wait and timeout in the link layer goes through a `Clock`, never
through ``time`` or bare ``asyncio.sleep``, so the companion can fly a
simulator that runs N times faster than real time, and tests can step time
by hand (`FakeClock`) without sleeping.

In flight the companion runs on `AutopilotClock`: the autopilot's own time,
read from the ``time_boot_ms`` of the messages it streams. A lockstep SITL
(PX4's lockstep scheduler, ArduPilot's ``--speedup``) or the fake autopilot
on a host that cannot keep up runs slower than asked, and a companion on a
sped-up wall clock (`ScaledClock`) would see its timeouts, budgets and rates
run early by as much. The autopilot's clock changes no outcome: ``--speedup``
is only its first guess, until the autopilot is heard.

A clock has three operations, all in clock seconds:

- ``now()`` — monotonic time [s];
- ``await sleep(dt)`` — wait `dt` [s];
- ``async with timeout(dt):`` — raise ``TimeoutError`` if the block is still
  running after `dt` [s] (like ``asyncio.timeout``).

Examples
--------
>>> clock = ScaledClock(speedup=10.0)
>>> clock.speedup
10.0
>>> fake = FakeClock(start=100.0)
>>> fake.now()
100.0
"""

from __future__ import annotations

import asyncio
import heapq
import itertools
import time
from collections import deque
from collections.abc import AsyncIterator, Callable
from contextlib import AbstractAsyncContextManager, asynccontextmanager
from typing import Any, Protocol

__all__ = ["AutopilotClock", "Clock", "FakeClock", "ScaledClock"]

# time may move only with messages: a sleep waits at least this long between looks
_MIN_WAIT_S = 0.0005  # [s, wall]
# ... and looks again at least this often [s, wall]: the rate it divides by is the
# one measured of late, and after a stall (a simulator held while a closure's
# estimate was computed) that rate is near 0; the time runs on at full speed again
# the moment the stall ends, and a streamer waking 100 s later lost its vehicle.
_MAX_WAIT_S = 0.02


class Clock(Protocol):
    """What the link layer needs from a time source; all times in clock seconds."""

    def now(self) -> float:
        """Monotonic time [s]."""
        ...

    async def sleep(self, dt: float) -> None:
        """Wait `dt` [s] of clock time."""
        ...

    def timeout(self, dt: float | None) -> AbstractAsyncContextManager[object]:
        """Context manager raising ``TimeoutError`` after `dt` [s]; ``None`` waits forever."""
        ...


class ScaledClock:
    """Real monotonic time, optionally sped up for a simulator running at N x real time.

    ``ScaledClock()`` is the real clock. With ``speedup=N``, `now` advances N
    clock seconds per real second and `sleep`/`timeout` wait ``dt / N`` real
    seconds, so rates and timeouts follow the simulator's time.

    Parameters
    ----------
    speedup
        Clock seconds per real second, > 0.
    """

    def __init__(self, speedup: float = 1.0) -> None:
        if not speedup > 0:
            raise ValueError(f"speedup must be > 0, got {speedup}")
        self.speedup = float(speedup)
        self._origin = time.monotonic()  # [s, real]

    def now(self) -> float:
        """Clock time since this clock was made [s]."""
        return (time.monotonic() - self._origin) * self.speedup

    async def sleep(self, dt: float) -> None:
        """Wait `dt` clock seconds (``dt / speedup`` real seconds)."""
        await asyncio.sleep(max(dt, 0.0) / self.speedup)

    def timeout(self, dt: float | None) -> AbstractAsyncContextManager[object]:
        """``asyncio.timeout`` of `dt` clock seconds; ``None`` for no limit."""
        return asyncio.timeout(None if dt is None else max(dt, 0.0) / self.speedup)


class AutopilotClock:
    """The autopilot's time [s], from the ``time_boot_ms`` of the messages it streams.

    `observe` is given every message received. Those of the autopilot
    (component 1 of the system `follow` names, or of the first system heard)
    that carry its boot time (``TIMED``) set the clock; between them it runs
    on at the rate measured over the last ``window_s`` of wall time, so a
    link that goes quiet still times out. Before the autopilot is heard it
    runs at ``speedup_hint`` x wall time. Time never goes back but once: it
    starts at 0, stays continuous when the autopilot is first heard (in
    ``lockstep`` it becomes the autopilot's boot time then, the one step back)
    and when it reboots (its boot time restarting), and holds rather than
    step back when a message says it ran ahead.

    Between messages it runs on by at most ``hold_s`` of the autopilot's
    time, until ``stall_s`` of wall time has passed with nothing heard; then
    on at the measured rate (the link was lost, or the simulator stopped:
    the link failsafe must still fire). A lockstep simulator whose host
    falls behind stops its own time, and a companion that ran on at full
    rate through that stall would call it a lost link. In ``lockstep`` with
    the fake autopilot (`fakeautopilot.lockstep`), which waits for the
    companion, ``hold_s`` is 0: the clock is the autopilot's last time, and
    its sleeps are woken by the message whose time reaches them.

    Parameters
    ----------
    speedup_hint
        The simulator's speed-up as asked for (1 for a real vehicle).
    window_s
        Wall time over which the autopilot's rate is measured [s].
    lockstep
        Run on by nothing between messages (above).
    hold_s
        Autopilot time the clock runs on by between messages, short of a stall [s].
    stall_s
        Wall time without a message after which the clock runs on at full rate [s].
    wall
        The wall clock (``time.monotonic``; tests pass their own).
    """

    TIMED = frozenset({"ATTITUDE", "GLOBAL_POSITION_INT", "LOCAL_POSITION_NED", "SYSTEM_TIME"})
    """Messages whose ``time_boot_ms`` is the autopilot's clock when sent."""

    REBOOT_JUMP_S = 1.0  # boot time going back by more than this: the autopilot rebooted

    def __init__(
        self,
        speedup_hint: float = 1.0,
        *,
        window_s: float = 1.0,
        lockstep: bool = False,
        hold_s: float = 0.25,
        stall_s: float = 1.0,
        wall: Callable[[], float] = time.monotonic,
    ) -> None:
        if not speedup_hint > 0:
            raise ValueError(f"speedup_hint must be > 0, got {speedup_hint}")
        self.speedup_hint = float(speedup_hint)
        self.window_s = window_s
        self.lockstep = lockstep
        self.hold_s = 0.0 if lockstep else hold_s
        self.stall_s = stall_s
        # in lockstep: whether the companion is holding the simulator (a compute under way);
        # its silence is then ours, and the clock waits with it (the runner sets this)
        self.holding: Callable[[], bool] = lambda: False
        self._wall = wall
        self._origin = wall()
        self._system_id: int | None = None
        self._offset_s: float | None = None  # our time - the autopilot's boot time [s]
        self._boot_s: float | None = None  # its latest boot time [s] ...
        self._boot_wall: float = 0.0  # ... and when it came [s, wall]
        self._rate = self.speedup_hint  # autopilot seconds per wall second
        self._samples: deque[tuple[float, float]] = deque()  # (wall, boot time) [s]
        self._last = 0.0
        self.reboots = 0
        # lockstep: sleepers (deadline [s], order, future), woken by the messages' time
        self._timers: list[tuple[float, int, asyncio.Future[None]]] = []
        self._order = itertools.count()

    @property
    def rate(self) -> float:
        """Autopilot seconds per wall second, as measured (the hint until it is heard)."""
        return self._rate

    @property
    def latest_boot_ms(self) -> int | None:
        """The autopilot's latest ``time_boot_ms`` heard; None until it is heard."""
        return None if self._boot_s is None else round(self._boot_s * 1000.0)

    @property
    def following(self) -> bool:
        """Whether the autopilot's time has been heard."""
        return self._boot_s is not None

    def follow(self, system_id: int) -> None:
        """Take the time of this system's autopilot only (discovery found it)."""
        if system_id != self._system_id:
            self._system_id = system_id
            self._samples.clear()  # its time, not another's, from here

    def boot_s_of(self, msg: Any) -> float | None:
        """The autopilot's boot time [s] ``msg`` carries, if it is one of its timed ones."""
        if msg.get_srcComponent() != 1 or msg.get_type() not in self.TIMED:
            return None
        if self._system_id is not None and msg.get_srcSystem() != self._system_id:
            return None
        return int(msg.time_boot_ms) / 1000.0

    @classmethod
    def later(cls, boot_s: float, than_s: float | None) -> bool:
        """Whether boot time ``boot_s`` moves the clock on from ``than_s`` (a reboot too)."""
        return than_s is None or not than_s - cls.REBOOT_JUMP_S <= boot_s <= than_s

    def observe(self, msg: Any) -> None:
        """Take one received message: the autopilot's timed ones set the clock."""
        boot_s = self.boot_s_of(msg)
        if boot_s is None:
            return
        if self._system_id is None:
            self._system_id = msg.get_srcSystem()
        wall = self._wall()
        if self._boot_s is None or self._offset_s is None:
            if self.lockstep:
                # the autopilot's boot time itself, once going back to it: an offset
                # set by the host's start-up would round each run's sums differently,
                # and a timer due at 13.78 s would fire at 13.80 s on one run only
                self._offset_s = 0.0
                self._last = boot_s
            else:
                self._offset_s = self._scaled(wall) - boot_s  # continuous with the hint's time
        elif boot_s < self._boot_s - self.REBOOT_JUMP_S:
            self._offset_s = self.now() - boot_s  # rebooted: carry on from where we are
            self._samples.clear()
            self.reboots += 1
        elif boot_s < self._boot_s:
            return  # an older message, reordered
        self._boot_s, self._boot_wall = boot_s, wall
        self._measure(wall, boot_s)
        self._wake_due()

    def _wake_due(self) -> None:
        """Lockstep: wake, in deadline order, the sleepers this message's time has reached."""
        timers = self._timers
        if not timers:
            return
        now = self.now()
        while timers and timers[0][0] <= now:
            _, _, woken = heapq.heappop(timers)
            if not woken.done():
                woken.set_result(None)

    def _measure(self, wall: float, boot_s: float) -> None:
        samples = self._samples
        samples.append((wall, boot_s))
        while len(samples) > 2 and wall - samples[1][0] >= self.window_s:
            samples.popleft()
        first_wall, first_boot = samples[0]
        if wall - first_wall >= 0.2 * self.window_s and boot_s > first_boot:
            self._rate = (boot_s - first_boot) / (wall - first_wall)

    def _scaled(self, wall: float) -> float:
        return (wall - self._origin) * self.speedup_hint

    def now(self) -> float:
        """Our time [s]: the autopilot's boot time plus a fixed offset, once it is heard."""
        wall = self._wall()
        if self._boot_s is None or self._offset_s is None:
            t = self._scaled(wall)
        else:
            if self.lockstep and self.holding():
                self._boot_wall = wall  # the sim waits for us: no silence to run on through
            quiet = wall - self._boot_wall
            ahead = min(quiet * self._rate, self.hold_s)
            if quiet > self.stall_s:
                ahead = self.hold_s + (quiet - self.stall_s) * self._rate
            t = self._boot_s + self._offset_s + ahead
        self._last = max(self._last, t)
        return self._last

    def autopilot_ms(self, t: float | None = None) -> int | None:
        """The autopilot's ``time_boot_ms`` at our time ``t`` (now); None until it is heard."""
        if self._offset_s is None:
            return None
        return max(0, int(((self.now() if t is None else t) - self._offset_s) * 1000.0))

    async def sleep(self, dt: float) -> None:
        """Wait until our time has moved on by `dt` [s]; rechecked as the rate changes."""
        if dt <= 0:
            await asyncio.sleep(0)
            return
        deadline = self.now() + dt
        if self.lockstep:
            await self._sleep_in_lockstep(deadline)
            return
        while (left := deadline - self.now()) > 0:
            await asyncio.sleep(min(max(left / self._rate, _MIN_WAIT_S), _MAX_WAIT_S))

    async def _sleep_in_lockstep(self, deadline: float) -> None:
        """Woken by the message whose time reaches ``deadline``, and by nothing else.

        So a timer fires at a time fixed by the messages, not by when the
        host got round to looking (`companion.mavlink.lockstep`). The look
        every ``_MAX_WAIT_S`` is for a link that went quiet: the time then
        runs on by itself after ``stall_s``, and the link failsafe must fire.
        """
        woken: asyncio.Future[None] = asyncio.get_running_loop().create_future()
        heapq.heappush(self._timers, (deadline, next(self._order), woken))
        try:
            while not woken.done() and deadline > self.now():
                await asyncio.wait((woken,), timeout=_MAX_WAIT_S)
        finally:
            woken.cancel()

    def timeout(self, dt: float | None) -> AbstractAsyncContextManager[object]:
        """Raise ``TimeoutError`` in the block once our time passes ``now + dt``."""
        return self._timeout(dt)

    def _timeout(self, dt: float | None) -> AbstractAsyncContextManager[None]:
        return _expiring(None if dt is None else lambda: asyncio.ensure_future(self.sleep(dt)))


class FakeClock:
    """A clock that moves only when told to, for deterministic tests.

    Sleepers and timeouts wait until `advance` moves time past their
    deadline. `advance` wakes them in deadline order, and lets the event loop
    run a few rounds after each wake-up, so a task woken at ``t`` can schedule
    its next sleep before a later deadline fires.

    Parameters
    ----------
    start
        Initial time [s].
    settle_rounds
        Event-loop rounds (``asyncio.sleep(0)``) run after each wake-up and
        at the end of `advance`.
    """

    def __init__(self, start: float = 0.0, *, settle_rounds: int = 20) -> None:
        self._now = float(start)
        self._settle_rounds = settle_rounds
        self._timers: list[tuple[float, int, asyncio.Future[None]]] = []
        self._order = itertools.count()

    def now(self) -> float:
        """The current fake time [s]."""
        return self._now

    def _timer(self, dt: float) -> asyncio.Future[None]:
        future: asyncio.Future[None] = asyncio.get_running_loop().create_future()
        heapq.heappush(self._timers, (self._now + max(dt, 0.0), next(self._order), future))
        return future

    async def sleep(self, dt: float) -> None:
        """Wait until fake time has advanced by `dt` [s]."""
        if dt <= 0:
            await asyncio.sleep(0)
            return
        future = self._timer(dt)
        try:
            await future
        finally:
            future.cancel()

    def timeout(self, dt: float | None) -> AbstractAsyncContextManager[object]:
        """Raise ``TimeoutError`` in the block once fake time passes ``now + dt``."""
        return self._timeout(dt)

    def _timeout(self, dt: float | None) -> AbstractAsyncContextManager[None]:
        if dt is None:
            return _expiring(None)
        return _expiring(lambda: self._timer(dt), at_once=dt <= 0)

    @property
    def pending(self) -> int:
        """How many sleeps and timeouts are waiting."""
        return sum(1 for _, _, f in self._timers if not f.done())

    async def settle(self) -> None:
        """Let the event loop run `settle_rounds` rounds without moving time."""
        for _ in range(self._settle_rounds):
            await asyncio.sleep(0)

    async def advance(self, dt: float) -> None:
        """Move time forward by `dt` [s], waking every sleeper due on the way, in order."""
        if dt < 0:
            raise ValueError(f"time cannot go back (dt={dt})")
        target = self._now + dt
        await self.settle()
        while self._timers and self._timers[0][0] <= target:
            deadline, _, future = heapq.heappop(self._timers)
            if future.done():
                continue
            self._now = max(self._now, deadline)
            future.set_result(None)
            await self.settle()
        self._now = target
        await self.settle()


@asynccontextmanager
async def _expiring(
    start: Callable[[], asyncio.Future[None]] | None, *, at_once: bool = False
) -> AsyncIterator[None]:
    """``asyncio.timeout`` that fires when the future ``start()`` makes is done (None: never).

    A clock's timeout: the future is its wait for the deadline, on its own time.
    """
    async with asyncio.timeout(None) as scope:
        if start is None:
            yield
            return
        loop = asyncio.get_running_loop()
        if at_once:
            scope.reschedule(loop.time())
        timer = start()
        inside = True  # the callback runs soon after the wait ends: the block may be done

        def expire(done: asyncio.Future[None]) -> None:
            if inside and not done.cancelled():
                scope.reschedule(loop.time())

        timer.add_done_callback(expire)
        try:
            yield
        finally:
            inside = False
            timer.cancel()
