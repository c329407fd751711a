"""What a soak checks, from files alone: readings lost, and the vehicle left safe or not.

The fake autopilot's journal (``fakeautopilot --journal``, see
``fakeautopilot/journal.py``) says what the sensor sent and what the vehicle
did; each companion's ``flight.jsonl`` says what it took in (a ``reading``
record for every reading, rejected ones too). Nothing here takes the
companion's word for what happened to the vehicle.

A reading is identified by ``(time_boot_ms, value)``, the value as float32
and NaN as null on both sides. A reading counts as *expected* when the link
let it out (``copies`` >= 1) while a companion was connected: from its
``preflight`` phase (it has found the autopilot and takes readings in) to
its ``end`` record (or, for a companion killed, its last record; a file a
resumed companion appended to holds one run from each ``mission`` or
``resume`` record), less
``margin_s`` at each edge for what was on the wire then. The companion's
clock is the autopilot's, continuous through a reboot, so its window is put
on the sim's time by the offset of the readings matched at each end. An
expected reading not in any ``flight.jsonl`` is *lost*.

Used by ``benchmarks/soak.py`` and by ``tests/integration/test_soak.py``.
"""

from __future__ import annotations

import json
import statistics
from collections import Counter
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

Key = tuple[int, float | None]  # a reading: its time_boot_ms and value

SAFE_MODES = frozenset({"RETURN", "LAND"})  # the autopilot itself is bringing it down


def records(path: Path) -> Iterator[dict[str, Any]]:
    """The JSON lines of ``path``; a torn last line (a process killed mid-write) is skipped."""
    with path.open(encoding="utf-8") as fh:
        for line in fh:
            try:
                yield json.loads(line)
            except json.JSONDecodeError:
                continue


@dataclass(frozen=True)
class Window:
    """Sim time [s] in which one companion was connected and taking readings in."""

    start_s: float
    end_s: float

    def holds(self, t: float) -> bool:
        return self.start_s <= t <= self.end_s


@dataclass
class ReadingTally:
    """The sensor's readings against the companions' records."""

    sent: int = 0  # readings the sensor published
    lost_on_link: int = 0  # ... that the link faults lost (copies 0)
    outside: int = 0  # ... let out while no companion was connected
    expected: int = 0  # ... let out while one was: each must be recorded
    recorded: int = 0  # expected and found in a flight.jsonl
    rejected: int = 0  # ... of which recorded as rejected
    lost: list[dict[str, Any]] = field(default_factory=list)  # expected, not found
    windows: list[Window] = field(default_factory=list)


def runs(flight: list[dict[str, Any]]) -> list[list[dict[str, Any]]]:
    """A flight record cut at each ``mission`` or ``resume`` record: one list a companion's run.

    ``companion fly --resume`` appends its part to the same file after a
    ``resume`` record: the time between the parts, while no companion was
    alive, is in no run's window.
    """
    out: list[list[dict[str, Any]]] = []
    for r in flight:
        if r.get("kind") in ("mission", "resume") or not out:
            out.append([])
        out[-1].append(r)
    return out


def _flight_window(
    flight: list[dict[str, Any]], sent_t: dict[Key, list[float]], margin_s: float
) -> Window | None:
    start = next((r["t"] for r in flight if r.get("phase") == "preflight"), None)
    if start is None:
        return None
    end_record = next((r for r in reversed(flight) if r.get("kind") == "end"), None)
    end = flight[-1]["t"] if end_record is None else end_record["t"]
    # the companion's clock less the sim's, from the readings it took in
    offsets = [
        r["t"] - sent_t[key][0]
        for r in flight
        if r.get("kind") == "reading" and (key := (r["time_boot_ms"], r["value"])) in sent_t
    ]
    if not offsets:
        return Window(start + margin_s, end - margin_s)
    first = statistics.median(offsets[:20])
    last = statistics.median(offsets[-20:])
    return Window(start - first + margin_s, end - last - margin_s)


def tally_readings(
    journal: Path, flights: Iterable[Path], *, margin_s: float = 0.25
) -> ReadingTally:
    """Every reading the fake sent, found or not in the ``flights``' records."""
    sent = [r for r in records(journal) if r.get("kind") == "reading"]
    sent_t: dict[Key, list[float]] = {}
    for r in sent:
        sent_t.setdefault((r["time_boot_ms"], r["value"]), []).append(r["t"])
    got: Counter[Key] = Counter()
    rejected: Counter[Key] = Counter()
    tally = ReadingTally(sent=len(sent))
    for path in flights:
        if not path.exists():
            continue
        flight = list(records(path))
        for run in runs(flight):
            window = _flight_window(run, sent_t, margin_s)
            if window is not None:
                tally.windows.append(window)
        for r in flight:
            if r.get("kind") == "reading":
                key = (r["time_boot_ms"], r["value"])
                got[key] += 1
                rejected[key] += r.get("rejected") is not None
    for r in sent:
        if r["copies"] == 0:
            tally.lost_on_link += 1
            continue
        if not any(w.holds(r["t"]) for w in tally.windows):
            tally.outside += 1
            continue
        tally.expected += 1
        key = (r["time_boot_ms"], r["value"])
        if got[key] > 0:
            got[key] -= 1
            tally.recorded += 1
            if rejected[key] > 0:
                rejected[key] -= 1
                tally.rejected += 1
        else:
            tally.lost.append(r)
    return tally


@dataclass(frozen=True)
class VehicleEnd:
    """The vehicle as the fake's journal last saw it, and whether that is safe."""

    mode: str
    armed: bool
    landed: str
    height_m: float
    t_s: float

    @property
    def on_ground(self) -> bool:
        return self.landed == "ON_GROUND"

    @property
    def safe(self) -> bool:
        """Landed and disarmed, or the autopilot itself returning or landing it."""
        return (self.on_ground and not self.armed) or self.mode in SAFE_MODES

    def describe(self) -> str:
        if self.on_ground:
            return f"landed {'ARMED' if self.armed else 'disarmed'} ({self.mode.lower()})"
        return f"{self.mode.lower()} at {self.height_m:.1f} m"


def vehicle_end(journal: Path) -> VehicleEnd | None:
    """The ``final`` state of the journal (its last ``state`` if it was not closed)."""
    last = None
    for r in records(journal):
        if r.get("kind") in ("state", "final"):
            last = r
    if last is None:
        return None
    return VehicleEnd(last["mode"], last["armed"], last["landed"], last["height_m"], last["t"])
