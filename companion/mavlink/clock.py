"""Time sources for the asyncio shell: real, sped-up, and fake.

Every rate, wait and timeout in the link layer goes through a `Clock`, never
through ``time`` or bare ``asyncio.sleep``, so the companion can fly a
simulator that runs N times faster than real time (`ScaledClock`) and tests
can step time by hand (`FakeClock`) without sleeping.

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
from collections.abc import AsyncIterator
from contextlib import AbstractAsyncContextManager, asynccontextmanager
from typing import Protocol

__all__ = ["Clock", "FakeClock", "ScaledClock"]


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

    @asynccontextmanager
    async def _timeout(self, dt: float | None) -> AsyncIterator[None]:
        async with asyncio.timeout(None) as scope:
            if dt is None:
                yield
                return
            loop = asyncio.get_running_loop()
            if dt <= 0:
                scope.reschedule(loop.time())
            future = self._timer(dt)

            def expire(done: asyncio.Future[None]) -> None:
                if not done.cancelled():
                    scope.reschedule(loop.time())

            future.add_done_callback(expire)
            try:
                yield
            finally:
                future.cancel()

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
