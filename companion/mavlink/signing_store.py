"""The last signing timestamp, kept on disk: a companion that reboots never signs into the past.

A MAVLink 2 receiver drops a signed frame whose timestamp is not newer than
the last it took on that stream (a replay), and a new stream more than a
minute behind its own timestamp (the C library PX4 and ArduPilot use). A
companion computer often has no real-time clock: it boots with whatever
time it had (1970, or the image's build date) until NTP or GNSS sets it, and
signs from the wall clock, so its frames are replays to an autopilot that
took newer ones from it before. The MAVLink signing spec's answer: keep the
timestamp in persistent storage and never send one below it. `TimestampStore`
does that for one key:

- `initial`: the timestamp to start from, the later of the wall clock's and
  the one kept plus `RESTART_MARGIN` (the frames sent after the last save,
  which a crash never wrote, cannot have gone further);
- `save`: the timestamp now, written at most once a second of wall time (the
  link calls it with each heartbeat), atomically (a file renamed over the old
  one), so a power cut leaves the last whole value; `flush` at the end.

A file that cannot be read is said (logged) and treated as absent; one that
cannot be written is said once and the flight goes on: signing still works,
only the next restart's clock is not covered.

Examples
--------
>>> import tempfile, pathlib
>>> from companion.mavlink.signing import SIGNING_EPOCH_UNIX_S
>>> path = pathlib.Path(tempfile.mkdtemp()) / "key.timestamp"
>>> store = TimestampStore(path, wall=lambda: SIGNING_EPOCH_UNIX_S + 100.0)
>>> store.initial()                       # nothing kept: the wall clock's
10000000
>>> store.flush(12_345_678)
>>> behind = TimestampStore(path, wall=lambda: SIGNING_EPOCH_UNIX_S + 1.0)  # an old clock
>>> behind.initial() == 12_345_678 + RESTART_MARGIN
True
"""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Callable
from pathlib import Path

from companion.mavlink.signing import signing_timestamp

__all__ = ["RESTART_MARGIN", "SAVE_EVERY_S", "TimestampStore"]

logger = logging.getLogger(__name__)

SAVE_EVERY_S = 1.0
"""Wall time between two writes of the timestamp [s]."""

RESTART_MARGIN = 10 * 100_000
"""Added to the timestamp kept, at a restart [10 us]: 10 s, far more than a second of frames
sent (one tick each) and of newer timestamps taken from the autopilot (its clock's second)."""


class TimestampStore:
    """One key's last signing timestamp, in a file (see the module docstring).

    Parameters
    ----------
    path
        The file; its folder is made when first written.
    wall
        The wall clock [s since 1970]; None: `time.time`, looked up at each call.
    """

    def __init__(self, path: Path, *, wall: Callable[[], float] | None = None) -> None:
        self.path = Path(path)
        self.wall = wall if wall is not None else _wall_now
        self.kept: int | None = self._read()
        self._last_save: float | None = None
        self._last_value: int | None = None
        self._failed = False

    def _read(self) -> int | None:
        try:
            text = self.path.read_text(encoding="ascii").strip()
        except FileNotFoundError:
            return None
        except (OSError, UnicodeDecodeError) as exc:
            logger.warning("%s: cannot read the signing timestamp (%s): not used", self.path, exc)
            return None
        try:
            value = int(text)
        except ValueError:
            logger.warning("%s: not a signing timestamp (%r): not used", self.path, text[:40])
            return None
        return value if value >= 0 else None

    def initial(self) -> int:
        """The timestamp to sign from now [10 us since 2015-01-01]: never below the one kept."""
        now = signing_timestamp(self.wall())
        if self.kept is None:
            return now
        floor = self.kept + RESTART_MARGIN
        if floor > now:
            logger.info(
                "%s: the clock is %.0f s behind the last signing timestamp kept: signing from that",
                self.path,
                (floor - now) / 100_000,
            )
        return max(now, floor)

    def save(self, timestamp: int) -> None:
        """Keep `timestamp`, if a second of wall time has passed since the last write."""
        now = time.monotonic()
        if self._last_save is not None and now - self._last_save < SAVE_EVERY_S:
            return
        self._last_save = now
        self._write(timestamp)

    def flush(self, timestamp: int) -> None:
        """Keep `timestamp` now (the link's end)."""
        self._write(timestamp)

    def _write(self, timestamp: int) -> None:
        if timestamp == self._last_value or self._failed:
            return
        if self.kept is not None and timestamp < self.kept:
            return  # never move the floor down
        tmp = self.path.with_name(self.path.name + ".tmp")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            with tmp.open("w", encoding="ascii") as fh:
                fh.write(f"{timestamp}\n")
                fh.flush()
                os.fsync(fh.fileno())
            os.replace(tmp, self.path)
        except OSError as exc:
            self._failed = True
            logger.warning(
                "%s: cannot keep the signing timestamp (%s): a restart with an old clock "
                "will sign behind it",
                self.path,
                exc,
            )
            return
        self._last_value = timestamp
        self.kept = timestamp


def _wall_now() -> float:
    return time.time()
