"""The sim clock: sim time advances in steps, each due at a wall-clock deadline.

``t`` is sim seconds since start. With ``speedup`` N the step ending at sim
time ``t`` is due at wall time ``wall_start + t / N``. The shell sleeps until
that deadline, then ``advance``s; when it cannot keep up, sim time falls
behind the schedule instead of jumping (``lag_s`` says by how much), so the
dynamics and rates stay exact and ``achieved_speedup`` is honest.

The clock is pure: wall time is passed in.

>>> clock = SimClock(speedup=10.0, wall_start_s=100.0)
>>> clock.deadline_s(1.0)
100.1
>>> clock.advance(1.0); clock.t
1.0
>>> round(clock.achieved_speedup(100.2), 6)
5.0
"""

from __future__ import annotations

__all__ = ["SimClock"]


class SimClock:
    """Sim time [s] run ``speedup`` times faster than the wall clock from ``wall_start_s``."""

    def __init__(self, speedup: float = 1.0, wall_start_s: float = 0.0) -> None:
        if not speedup > 0:
            raise ValueError("speedup must be > 0")
        self.speedup = speedup
        self.wall_start_s = wall_start_s
        self.t = 0.0

    def deadline_s(self, t: float) -> float:
        """Wall time [s] at which sim time ``t`` is due."""
        return self.wall_start_s + t / self.speedup

    def advance(self, t: float) -> None:
        """Move sim time forward to ``t`` (never back)."""
        if t > self.t:
            self.t = t

    def lag_s(self, wall_now_s: float) -> float:
        """How far sim time is behind its schedule [sim s] (0 when on time)."""
        return max(0.0, (wall_now_s - self.wall_start_s) * self.speedup - self.t)

    def achieved_speedup(self, wall_now_s: float) -> float:
        """Sim time per wall time since start."""
        elapsed = wall_now_s - self.wall_start_s
        return self.t / elapsed if elapsed > 0 else 0.0
