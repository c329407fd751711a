"""Where the vehicle was at a given autopilot time: a bounded, interpolating history.

A sensor reading carries the autopilot's ``time_boot_ms`` of when it was
taken; by the time it arrives the vehicle has moved on. `History` keeps the
recent position samples keyed by ``time_boot_ms`` and answers `History.at`
by linear interpolation between the two samples around the asked time::

    p(t) = p0 + (p1 - p0) * (t - t0) / (t1 - t0),   t0 <= t <= t1

It answers None rather than guess: before the first sample, after the last,
or across a gap longer than `max_gap_ms` (a link dropout). A jump back in
time of more than `reboot_ms` means the autopilot rebooted; the history
then starts afresh.

Examples
--------
>>> from companion.mavlink.state import LocalPosition
>>> h = History[LocalPosition]()
>>> h.add(LocalPosition(1000, 0.0, 0.0, -10.0))
>>> h.add(LocalPosition(1100, 1.0, 2.0, -10.0))
>>> h.at(1025)
LocalPosition(time_boot_ms=1025, north_m=0.25, east_m=0.5, down_m=-10.0)
>>> h.at(1200) is None
True
"""

from __future__ import annotations

import bisect
import collections
import dataclasses
import itertools
from typing import Any, Generic, Protocol, TypeVar

__all__ = ["History", "TimedSample"]


class TimedSample(Protocol):
    """A frozen dataclass with ``time_boot_ms`` [ms] and float fields."""

    @property
    def time_boot_ms(self) -> int: ...


S = TypeVar("S", bound=TimedSample)


class History(Generic[S]):
    """Recent samples by autopilot time, with interpolation.

    Parameters
    ----------
    maxlen
        Samples kept (the oldest go first); 6000 is 10 min at 10 Hz.
    max_gap_ms
        Longest gap between two samples to interpolate across [ms].
    reboot_ms
        A step back in time larger than this clears the history [ms]; a
        smaller one is a reordered sample and is put in its place.
    """

    def __init__(
        self, maxlen: int = 6000, *, max_gap_ms: int = 1000, reboot_ms: int = 5000
    ) -> None:
        if maxlen < 2:
            raise ValueError(f"maxlen must be >= 2, got {maxlen}")
        self.maxlen = maxlen
        self.max_gap_ms = max_gap_ms
        self.reboot_ms = reboot_ms
        self._times: collections.deque[int] = collections.deque()
        self._samples: collections.deque[S] = collections.deque()

    def __len__(self) -> int:
        return len(self._times)

    @property
    def span_ms(self) -> tuple[int, int] | None:
        """``(first, last)`` sample times [ms], or None when empty."""
        return (self._times[0], self._times[-1]) if self._times else None

    def since(self, time_boot_ms: int) -> list[S]:
        """The samples at or after ``time_boot_ms`` [ms], oldest first."""
        i = bisect.bisect_left(self._times, time_boot_ms)
        return list(itertools.islice(self._samples, i, None))

    def add(self, sample: S) -> None:
        """Record `sample` (in time order; see `reboot_ms` for steps back)."""
        t = sample.time_boot_ms
        if self._times and t <= self._times[-1]:
            if self._times[-1] - t > self.reboot_ms:
                self.clear()
            else:
                i = bisect.bisect_left(self._times, t)
                if i < len(self._times) and self._times[i] == t:
                    self._samples[i] = sample  # same time: the newer message wins
                else:
                    self._times.insert(i, t)
                    self._samples.insert(i, sample)
                    self._trim()
                return
        self._times.append(t)
        self._samples.append(sample)
        self._trim()

    def _trim(self) -> None:
        while len(self._times) > self.maxlen:
            self._times.popleft()
            self._samples.popleft()

    def clear(self) -> None:
        """Forget every sample."""
        self._times.clear()
        self._samples.clear()

    def at(self, time_boot_ms: int) -> S | None:
        """The sample at `time_boot_ms` [ms], interpolated; None if not known.

        Returns
        -------
        sample or None
            A sample of the same type with ``time_boot_ms`` set to the asked
            time and every other field interpolated linearly.
        """
        times = self._times
        i = bisect.bisect_left(times, time_boot_ms)
        if i < len(times) and times[i] == time_boot_ms:
            return self._samples[i]
        if i == 0 or i == len(times):
            return None
        t0, t1 = times[i - 1], times[i]
        if t1 - t0 > self.max_gap_ms:
            return None
        s0, s1 = self._samples[i - 1], self._samples[i]
        w = (time_boot_ms - t0) / (t1 - t0)  # [0..1]
        values: dict[str, Any] = {"time_boot_ms": time_boot_ms}
        for field in dataclasses.fields(s0):  # type: ignore[arg-type]
            if field.name != "time_boot_ms":
                a, b = getattr(s0, field.name), getattr(s1, field.name)
                values[field.name] = a + (b - a) * w  # p0 + (p1 - p0) w
        return dataclasses.replace(s0, **values)  # type: ignore[type-var]
