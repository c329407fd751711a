"""A mission flown in parts: what a flight record says of where its loop stopped.

``companion fly MISSION --resume DIR`` continues the flight whose record is
``DIR/flight.jsonl``: after a crash (the companion killed mid-loop) or a
planned landing (the runner's battery swap). Each further part is appended
to the same file, opened by a ``resume`` record::

    {"kind": "mission", ...}            part 1: the mission, as always first
    {"kind": "phase", ...} ...          part 1's records (cut off by a kill, or
    {"kind": "end", ...}                ending with its ``end``: a battery swap)
    {"kind": "resume", "part": 2, ...}  part 2: from here, a second flight
    {"kind": "phase", ...} ...
    {"kind": "end", ...}                the whole mission's outcome

The measurements of every part are the tracker's inputs, in order, on one
time axis: a later part's are shifted to follow on from the last reading
before it (the ``resume`` record says by how much), so the tracker fed them
all, by the resumed runner or by ``companion replay``, is rebuilt exactly
as the flight left it and then continued. :func:`read_flight` reads that;
:func:`mission_differences` says how a mission file differs from the one
recorded; :func:`resume_refusal` says why a record cannot be resumed.
Nothing here flies or opens a link.

>>> mission_differences({"a": 1, "b": {"c": 2}}, {"a": 1, "b": {"c": 3}})
['b.c: 2 in the record, 3 here']
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from companion.config import ConfigError, MissionFile
from companion.evaluation import path_length_m
from companion.mission.record import measurement_of, read_records
from companion.tracking.base import Tracker, make_tracker
from companion.tracking.records import Measurement, PathRow, TrackerState, TrackerStatus

__all__ = [
    "COMPARED",
    "FlightPart",
    "ResumePoint",
    "ResumeRefused",
    "Resumed",
    "mission_differences",
    "read_flight",
    "resume_flight",
    "resume_refusal",
]

# What of a mission must be the same for a resume to continue its loop: the
# site, the sensor, the loop's every key and the simulated world. Not the
# link (how it is reached: a signing key given another way) nor the
# simulator's vehicle and faults (a swapped battery, another fault plan).
COMPARED = ("name", "origin", "sensor", "mission", "sim.field")


@dataclass(frozen=True)
class FlightPart:
    """One flight of a mission flown in parts, as its records tell it.

    ``flight_time_s`` runs from its transit (the end of its climb, where the
    time budget starts) to its end record, or to its last record where it
    was killed; ``path_length_m`` is the vehicle's path over its ``track``
    records (to within a second of where a kill stopped it).
    """

    part: int
    samples: int
    path_length_m: float
    tracked_path_length_m: float
    flight_time_s: float
    utc_start: str
    utc_end: str
    ended: str  # its end record's outcome, or "killed" (none: the companion died)
    failsafe: str | None = None
    track_m: list[tuple[float, float]] = field(default_factory=list, repr=False)  # for the map

    def summary(self) -> dict[str, Any]:
        return {
            "part": self.part,
            "samples": self.samples,
            "path_length_m": self.path_length_m,
            "tracked_path_length_m": self.tracked_path_length_m,
            "flight_time_s": self.flight_time_s,
            "utc_start": self.utc_start,
            "utc_end": self.utc_end,
            "ended": self.ended,
            "failsafe": self.failsafe,
        }


@dataclass(frozen=True)
class ResumePoint:
    """Where a recorded flight stopped: every reading so far, and its parts.

    Attributes
    ----------
    mission
        The mission as recorded (its ``mission`` record).
    measurements
        The tracker's inputs so far, in order, on the tracker's time axis.
    rows
        Each one's (t [s], UTC, height above home [m]) for path_local.csv.
    accuracies_m
        The position accuracy (GPS_RAW_INT h_acc) at each reading that had one [m].
    parts
        The flights so far.
    end
        The last part's end record, if it had one (None: it was killed).
    """

    mission: dict[str, Any]
    measurements: list[Measurement] = field(default_factory=list)
    rows: list[PathRow] = field(default_factory=list)
    accuracies_m: list[float] = field(default_factory=list)
    parts: list[FlightPart] = field(default_factory=list)
    end: dict[str, Any] | None = None

    @property
    def stop_m(self) -> tuple[float, float] | None:
        """Where the last reading was taken [m]: where the loop stopped; None if none was."""
        return None if not self.measurements else self.measurements[-1].xy_m

    @property
    def last_t(self) -> float | None:
        """The last reading's time on the tracker's axis [s]; None if none was taken."""
        return None if not self.measurements else self.measurements[-1].t

    @property
    def flight_time_s(self) -> float:
        """The flights so far, together [s]."""
        return sum(p.flight_time_s for p in self.parts)


def read_flight(path: Path) -> ResumePoint:
    """What the flight record at ``path`` says of where its loop stopped.

    A last line cut off mid-write is skipped (:func:`read_records`).

    Raises
    ------
    ConfigError
        It cannot be read, has no mission record, or a measurement without
        its fields (the message names the file and the record).
    """
    try:
        records = [r for r in read_records(path) if isinstance(r, dict)]
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(path, "", f"cannot read it: {exc}") from exc
    head = next((r for r in records if r.get("kind") == "mission"), None)
    if head is None or not isinstance(head.get("mission"), dict):
        raise ConfigError(path, "", "no mission record: not a flight.jsonl")
    point = ResumePoint(mission=head["mission"])
    part: list[dict[str, Any]] = []
    number = 1
    for i, r in enumerate(records):
        kind = r.get("kind")
        if kind == "resume":
            point.parts.append(_part(number, part))
            part, number = [], number + 1
        elif kind == "measurement":
            m = measurement_of(r, path, i)
            point.measurements.append(m)
            height = r.get("height_m")
            point.rows.append((m.t, str(r.get("utc", "")), None if height is None else height))
            accuracy = r.get("h_acc_m")
            if isinstance(accuracy, int | float) and math.isfinite(accuracy):
                point.accuracies_m.append(float(accuracy))
        part.append(r)
    point.parts.append(_part(number, part))
    ends = [r for r in part if r.get("kind") == "end"]
    return ResumePoint(
        point.mission, point.measurements, point.rows, point.accuracies_m, point.parts,
        ends[-1] if ends else None,
    )  # fmt: skip


def _part(number: int, records: list[dict[str, Any]]) -> FlightPart:
    """One part's figures from its records."""
    measured = [r for r in records if r.get("kind") == "measurement"]
    clocked = [r["t"] for r in records if r.get("kind") != "measurement" and _finite(r.get("t"))]
    transit = next(
        (r["t"] for r in records if r.get("kind") == "phase" and r.get("phase") == "transit"),
        None,
    )
    end = next((r for r in reversed(records) if r.get("kind") == "end"), None)
    track: list[tuple[float, float]] = []
    for r in records:
        if r.get("kind") == "track":
            track += [(float(x), float(y)) for x, y in r.get("xy_m", [])]
    flown_s = 0.0
    if transit is not None and _finite(transit) and clocked:
        flown_s = max(0.0, float(clocked[-1]) - float(transit))
    utcs = [str(r["utc"]) for r in records if r.get("utc")]  # phases' and readings' UTC
    return FlightPart(
        part=number,
        samples=len(measured),
        path_length_m=path_length_m(track) if len(track) > 1 else 0.0,
        tracked_path_length_m=path_length_m([tuple(r["xy_m"]) for r in measured])
        if len(measured) > 1
        else 0.0,
        flight_time_s=flown_s,
        utc_start=utcs[0] if utcs else "",
        utc_end=str((end or {}).get("utc_end") or (utcs[-1] if utcs else "")),
        ended="killed" if end is None else str(end.get("outcome", "")),
        failsafe=None if end is None else end.get("failsafe"),
        track_m=track,
    )


def _finite(value: Any) -> bool:
    return isinstance(value, int | float) and math.isfinite(value)


def mission_differences(recorded: dict[str, Any], given: dict[str, Any], at: str = "") -> list[str]:
    """Every key whose value differs between two missions (as ``model_dump(mode="json")``).

    Each as ``key: <recorded> in the record, <given> here``, dotted.
    """
    out: list[str] = []
    for key in sorted(set(recorded) | set(given), key=str):
        name = f"{at}.{key}" if at else str(key)
        a, b = recorded.get(key), given.get(key)
        if isinstance(a, dict) and isinstance(b, dict):
            out += mission_differences(a, b, name)
        elif a != b:
            out.append(f"{name}: {a!r} in the record, {b!r} here")
    return out


def compared(mission: dict[str, Any]) -> dict[str, Any]:
    """The parts of a mission (``model_dump(mode="json")``) a resume must find the same."""
    out: dict[str, Any] = {}
    for key in COMPARED:
        head, _, tail = key.partition(".")
        value = mission.get(head)
        if tail:
            value = value.get(tail) if isinstance(value, dict) else None
            out.setdefault(head, {})[tail] = value
        else:
            out[head] = value
    return out


def resume_refusal(point: ResumePoint) -> str | None:
    """Why the flight recorded cannot be resumed; None if it can.

    A flight that ended ``done`` is finished; one whose tracker ended (the
    loop closed, its budget ran out, no region) has no loop left to fly:
    ``companion replay`` writes its outputs.
    """
    end = point.end
    if end is None:
        return None
    outcome = end.get("outcome")
    if outcome == "done":
        return f"the flight already ended done ({end.get('samples', 0)} samples): nothing to resume"
    status = end.get("status")
    if status in {s.value for s in TrackerState if s.terminal}:
        return (
            f"the flight ended {outcome} with its tracker {status}: no loop is left to fly "
            "(companion replay writes its outputs)"
        )
    return None


class ResumeRefused(Exception):
    """A ``--resume`` that cannot continue the flight recorded (exit 2, nothing flies)."""


@dataclass
class Resumed:
    """A flight to continue: where it stopped, and its tracker rebuilt from its readings."""

    point: ResumePoint
    tracker: Tracker
    status: TrackerStatus

    @property
    def part(self) -> int:
        """The number of the flight about to be flown (2 for the first resume)."""
        return len(self.point.parts) + 1


def resume_flight(mission: MissionFile, record_path: Path) -> Resumed:
    """The flight recorded at ``record_path`` ready to continue with ``mission``.

    The recorded readings are fed, in order, to a fresh tracker, which is then
    where the flight's was when it stopped (the trackers are deterministic).

    Raises
    ------
    ConfigError
        The record cannot be read as a flight.
    ResumeRefused
        It has nothing left to fly (done, or its loop over), or ``mission``
        differs from the one it recorded (each key that differs named).
    """
    if not record_path.exists():
        raise ResumeRefused(f"{record_path}: no flight record to resume")
    point = read_flight(record_path)
    refusal = resume_refusal(point)
    if refusal is not None:
        raise ResumeRefused(f"{record_path}: {refusal}")
    differs = mission_differences(
        compared(point.mission), compared(mission.model_dump(mode="json"))
    )
    if differs:
        shown = "; ".join(differs[:5]) + (
            f"; and {len(differs) - 5} more" if len(differs) > 5 else ""
        )
        raise ResumeRefused(f"differs from the mission recorded in {record_path}: {shown}")
    tracker = make_tracker(mission)
    status = tracker.start()
    for m in point.measurements:
        status = tracker.step(m)
    if point.measurements and status.target is None:
        raise ResumeRefused(
            f"{record_path}: its tracker had ended ({status.state.value}) when the flight "
            "stopped: no loop is left to fly (companion replay writes its outputs)"
        )
    return Resumed(point, tracker, status)
