"""The flight record: every input to the tracker and every output, as JSON lines.

Each line is written and flushed as it happens, so a crash (a SIGKILL, an
out-of-memory) loses nothing already measured but the line being written;
every record but the readings' is fsync'd at once, and the readings at least
once a second, so a power cut loses at most a second of them. ``companion
replay`` re-runs the tracker and the estimation from it, and ``companion fly
--resume`` continues the flight from it. The first line holds the resolved
mission.

Record kinds: ``mission``, ``phase``, ``reading`` (every sensor reading as
it reached the companion, with why it was rejected, if it was),
``measurement`` (a tracker input), ``status`` (a tracker output), ``event``
(failsafes and other news), ``track`` (the vehicle's positions since the
last), ``boundary`` (the closed boundary as judged, its band and its area),
``end`` (the outcome); ``resume`` opens each further part of a
mission flown in parts, appended to the same file
(``companion.mission.resume``).
"""

from __future__ import annotations

import datetime
import json
import math
import os
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from types import TracebackType
from typing import Any, TextIO

from companion.config import ConfigError
from companion.tracking.records import Measurement, TrackerStatus

__all__ = ["FlightRecord", "cut_torn_line", "read_records", "utc_now"]


def utc_now() -> str:
    """The wall clock's UTC, ISO 8601 to the second: when a crew's record says it happened."""
    return datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")


def _clean(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_clean(v) for v in value]
    return value


_SYNC_EVERY_S = 1.0  # readings are fsync'd at least this often [s, wall]
_UNSYNCED = frozenset({"reading", "measurement", "status", "track"})  # the frequent kinds


class FlightRecord:
    """An append-only JSON-lines file; use as a context manager.

    Opened on a file whose last line was cut off mid-write (the flight
    before was killed), it first cuts that line away, so the records
    appended after it start on a line of their own.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        # each record as written, to whoever follows the flight (the live map)
        self.listeners: list[Callable[[dict[str, Any]], None]] = []
        self._fh: TextIO | None = None
        self._synced_at = -math.inf  # [s, wall]

    def __enter__(self) -> FlightRecord:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        cut_torn_line(self.path)
        self._fh = self.path.open("a", encoding="utf-8")
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None

    def write(self, kind: str, t: float, **data: Any) -> None:
        """Append one record of ``kind`` at time ``t`` [s] and flush it to disk."""
        if self._fh is None:
            raise RuntimeError(f"{self.path}: flight record is not open")
        record = _clean({"kind": kind, "t": t, **data})
        self._fh.write(json.dumps(record) + "\n")
        self._fh.flush()
        for listener in self.listeners:
            listener(record)
        now = time.monotonic()
        if kind not in _UNSYNCED or now - self._synced_at >= _SYNC_EVERY_S:
            os.fsync(self._fh.fileno())
            self._synced_at = now

    def reading(self, t: float, time_boot_ms: int, value: float, rejected: str = "") -> None:
        """One sensor reading as taken in at ``t`` [s]: ``rejected`` names why, if it was."""
        self.write("reading", t, time_boot_ms=time_boot_ms, value=value, rejected=rejected or None)

    def measurement(self, m: Measurement, **extra: Any) -> None:
        """A tracker input, with ``extra`` about it (its height, the position's accuracy)."""
        self.write("measurement", m.t, xy_m=list(m.xy_m), value=m.value, utc=utc_now(), **extra)

    def status(self, t: float, s: TrackerStatus) -> None:
        self.write(
            "status",
            t,
            state=s.state.value,
            target_m=None if s.target is None else list(s.target.xy_m),
            beta=s.beta,
            reference_m=None if s.reference_m is None else list(s.reference_m),
            swept_fraction=s.swept_fraction,
            samples=s.samples,
            message=s.message,
        )


def cut_torn_line(path: Path) -> int:
    """Cut a last line that has no newline (a write a kill cut short); the bytes cut.

    >>> import tempfile
    >>> f = Path(tempfile.mkdtemp()) / "flight.jsonl"
    >>> _ = f.write_text('{"kind": "phase"}\\n{"kind": "meas')
    >>> cut_torn_line(f), f.read_text()
    (14, '{"kind": "phase"}\\n')
    """
    if not path.exists():
        return 0
    with path.open("rb+") as fh:
        size = fh.seek(0, os.SEEK_END)
        if size == 0:
            return 0
        fh.seek(size - 1)
        if fh.read(1) == b"\n":
            return 0
        # the last newline, read backwards in blocks
        end = size
        while end > 0:
            start = max(0, end - 65536)
            fh.seek(start)
            block = fh.read(end - start)
            at = block.rfind(b"\n")
            if at >= 0:
                keep = start + at + 1
                break
            end = start
        else:
            keep = 0
        fh.truncate(keep)
        return size - keep


def read_records(path: str | Path) -> Iterator[dict[str, Any]]:
    """The records of a flight file; a torn last line (a crash mid-write) is skipped."""
    with Path(path).open(encoding="utf-8") as fh:
        for line in fh:
            try:
                yield json.loads(line)
            except json.JSONDecodeError:
                continue


def measurement_of(record: dict[str, Any], path: Path, index: int) -> Measurement:
    """The tracker input a ``measurement`` record holds (record ``index`` of ``path``, from 0).

    Raises
    ------
    ConfigError
        If it lacks its ``t``, ``xy_m`` or ``value``, naming the file and the record.
    """
    try:
        return Measurement(
            float(record["t"]),
            (float(record["xy_m"][0]), float(record["xy_m"][1])),
            float(record["value"]),
        )
    except (KeyError, IndexError, TypeError, ValueError) as exc:
        raise ConfigError(
            path, f"record {index + 1}", f"a measurement without t, xy_m and value: {exc!r}"
        ) from exc
