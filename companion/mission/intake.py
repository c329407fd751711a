"""Sensor readings: accepted, rejected and counted, placed where taken.

The radiation sensor publishes NAMED_VALUE_FLOAT (see docs/mavlink.md), or
is read by the companion itself from a source of ``companion.sensors``
(``sensor.source``: a serial line, a TCP socket, a RadiaCode), whose readings
come in through :meth:`ReadingIntake.take` and from there go the way a
MAVLink reading goes. Only
messages with the configured name from the configured sensor component
count: PX4 re-emits every NAMED_VALUE_FLOAT under its own ids (1/1), and a
router may duplicate frames, so echoes and repeats are dropped, not counted
twice. A reading is placed where the vehicle was at the reading's
``time_boot_ms`` (interpolating the position history), not where the vehicle
is when it arrives. Readings that are NaN, negative or outside the sensor's
``valid_range`` are rejected and counted by reason. Every reading of the
configured sensor, good or rejected, is handed to ``on_reading`` as it is
taken in (the runner writes each to ``flight.jsonl``), so a flight's record
holds every reading that reached the companion, not only those the tracker
used.

Pure: no I/O, no clock.

>>> from companion.config import SensorConfig
>>> intake = ReadingIntake(SensorConfig(), autopilot_system_id=1)
>>> class Msg:
...     name, value, time_boot_ms = "RAD_CPS", float("nan"), 1000
...     def get_type(self): return "NAMED_VALUE_FLOAT"
>>> intake.accept(Msg(), 1, 158) is None
True
>>> dict(intake.rejected)
{'nan': 1}
>>> intake.take(1200, None, "unparsed") is None, intake.take(1400, 25.0)
(True, RawReading(time_boot_ms=1400, value=25.0))
>>> intake.take(1500, 30.0, now_ms=9000) is None  # measured 7.5 s before it came in
True
>>> intake.take(1400, 25.0) is not None  # two lines read at once: not a router's repeat
True
>>> dict(intake.rejected)
{'nan': 1, 'unparsed': 1, 'stale': 1}
"""

from __future__ import annotations

import math
from collections import Counter, deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from companion.config import SensorConfig

__all__ = ["STALE_MS", "RawReading", "Reading", "ReadingIntake"]

_RECENT = 64  # (time_boot_ms, value) pairs remembered to drop duplicates
_WAIT_FOR_POSITION_MS = 2000  # a reading newer than every position may wait this long
STALE_MS = 5000  # a source's reading measured this long before it came in is not used [ms]


@dataclass(frozen=True)
class RawReading:
    """A valid reading not yet placed: its autopilot time [ms] and value [counts]."""

    time_boot_ms: int
    value: float


@dataclass(frozen=True)
class Reading:
    """One accepted sensor reading, placed in the mission frame."""

    time_boot_ms: int  # autopilot time the reading was taken [ms]
    xy_m: tuple[float, float]  # where the vehicle was then [m]
    value: float  # [counts]


class ReadingIntake:
    """Filters, validates and places the sensor's NAMED_VALUE_FLOAT messages.

    Attributes
    ----------
    accepted : int
        Readings passed on.
    rejected : Counter
        Rejections by reason: ``nan``, ``negative``, ``out_of_range``,
        ``duplicate``, ``no_position_yet`` (taken before the autopilot gave
        any position), ``unplaced`` (no position will cover its time); from a
        source of the companion's own, also ``unparsed`` (a line that is no
        reading in its format) and ``stale`` (measured more than
        ``STALE_MS`` before it reached the companion: a device's backlog).
    ignored : Counter
        Messages that were not ours at all: ``echo`` (right name, from the
        autopilot itself: PX4's re-emission), ``other_sender`` (right name,
        from any other system or component than the configured sensor's:
        a second sensor, another vehicle, a spoofer) and ``other_name``.
    """

    def __init__(
        self,
        cfg: SensorConfig,
        *,
        autopilot_system_id: int,
        on_reading: Callable[[int, float, str], None] | None = None,
    ) -> None:
        self.cfg = cfg
        self.system_id = autopilot_system_id
        # each reading of ours as taken in: (time_boot_ms, value, why rejected or "")
        self.on_reading = on_reading
        self.accepted = 0
        self.rejected: Counter[str] = Counter()
        self.ignored: Counter[str] = Counter()
        self._recent: deque[tuple[int, float]] = deque(maxlen=_RECENT)

    def accept(self, msg: Any, source_system: int, source_component: int) -> RawReading | None:
        """The reading in ``msg``, or None (and a count) if it does not qualify."""
        if msg.get_type() != "NAMED_VALUE_FLOAT":
            return None
        name = msg.name.decode(errors="replace") if isinstance(msg.name, bytes) else msg.name
        if name.rstrip("\x00") != self.cfg.name:
            self.ignored["other_name"] += 1
            return None
        if source_component != self.cfg.component_id or source_system != self.system_id:
            echo = (source_system, source_component) == (self.system_id, 1)
            self.ignored["echo" if echo else "other_sender"] += 1
            return None
        return self._judge(int(msg.time_boot_ms), float(msg.value), "", dedupe=True)

    def take(
        self,
        time_boot_ms: int | None,
        value: float | None,
        problem: str = "",
        *,
        now_ms: int | None = None,
    ) -> RawReading | None:
        """A reading from a source of the companion's own (``companion.sensors``), or None.

        ``time_boot_ms`` is the autopilot's time it was measured (None: the
        autopilot not heard yet, so no position either); ``value`` None with
        ``problem`` the reason it is none (``unparsed``); ``now_ms`` the
        autopilot's time now, to reject a ``stale`` reading. Never a
        ``duplicate``: no router repeats a source's readings, and a line is
        stamped as it arrives, so a backlog read at once has one stamp for
        several readings, equal values among them.
        """
        if time_boot_ms is None:
            problem = problem or "no_position_yet"
        elif not problem and now_ms is not None and now_ms - time_boot_ms > STALE_MS:
            problem = "stale"
        when = -1 if time_boot_ms is None else time_boot_ms
        value = math.nan if value is None else float(value)
        return self._judge(when, value, problem, dedupe=False)

    def _judge(
        self, time_boot_ms: int, value: float, problem: str, *, dedupe: bool
    ) -> RawReading | None:
        """Record the reading, count it if rejected, else pass it on."""
        key = (time_boot_ms, value)
        repeated = dedupe and key in self._recent
        reason = problem or self._invalid(value) or ("duplicate" if repeated else "")
        if self.on_reading is not None:
            self.on_reading(key[0], value, reason)
        if reason:
            self.rejected[reason] += 1
            return None
        self._recent.append(key)
        return RawReading(*key)

    def place(
        self,
        raw: RawReading,
        position_at: Callable[[int], tuple[float, float] | None],
        latest_position_ms: int | None,
    ) -> Reading | RawReading | None:
        """Place ``raw`` where the vehicle was when it was taken.

        Returns the placed :class:`Reading`; ``raw`` itself when its time is
        newer than the newest position (ask again when positions arrive); or
        None when no position will ever cover it: counted ``no_position_yet``
        while the autopilot has given no position at all (on the ground
        before its fix), ``unplaced`` after that.
        """
        xy = position_at(raw.time_boot_ms)
        if xy is not None:
            self.accepted += 1
            return Reading(raw.time_boot_ms, xy, raw.value)
        if (
            latest_position_ms is not None
            and 0 < raw.time_boot_ms - latest_position_ms <= _WAIT_FOR_POSITION_MS
        ):
            return raw
        self.rejected["unplaced" if latest_position_ms is not None else "no_position_yet"] += 1
        return None

    def _invalid(self, value: float) -> str:
        low, high = self.cfg.valid_range
        if not math.isfinite(value):
            return "nan"
        if value < 0:
            return "negative"
        if not low <= value <= high:
            return "out_of_range"
        return ""
