"""What a flight produced: the mission runner's answer, and what the crew is told of it."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from companion.errors import FailsafeTriggered
from companion.estimation import region_measures
from companion.evaluation import highest_reading, path_length_m
from companion.mission.phases import MissionPhase
from companion.tracking.base import BoundaryEstimate, PartialBoundary
from companion.tracking.records import PathRow, TrackerStatus
from companion.tracking.verify import outcome_label

__all__ = ["MissionOutcome"]


@dataclass
class MissionOutcome:
    """What a flight produced."""

    phase: MissionPhase
    failsafe: FailsafeTriggered | None
    status: TrackerStatus | None
    estimate: BoundaryEstimate | None
    beta: float | None
    reference_m: tuple[float, float] | None
    partial: PartialBoundary | None = None  # the stretch followed, where no estimate was made
    # at field scale, where the boundary is the ground's line: the line seen from the air
    visible_m: NDArray[np.float64] | None = None
    path: list[tuple[float, float, float]] = field(default_factory=list)  # measured points
    path_rows: list[PathRow] = field(default_factory=list)  # their (t, UTC, height)
    utc_start: str = ""
    utc_end: str = ""
    track_m: list[tuple[float, float]] = field(default_factory=list)  # vehicle positions
    flight_time_s: float = 0.0
    counters: dict[str, Any] = field(default_factory=dict)
    events: list[str] = field(default_factory=list)
    quality: dict[str, Any] | None = None  # the boundary's checks (verify.quality_record)
    # resumed: the flights before this one (FlightPart.summary), this one's UTC start,
    # and the time budget they spent [s]
    earlier_parts: list[dict[str, Any]] = field(default_factory=list)
    earlier_tracks_m: list[list[tuple[float, float]]] = field(default_factory=list)  # their maps
    part_utc_start: str = ""
    budget_used_before_s: float = 0.0

    @property
    def ok(self) -> bool:
        return self.label == "done"

    @property
    def label(self) -> str:
        """What the crew is told: ``done`` only with a closed boundary that passed its checks.

        ``aborted`` after a failsafe; ``suspect`` when the loop closed but
        failed its checks (:mod:`companion.tracking.verify`); ``no_region``
        when the tracker found no region; ``incomplete`` when the loop ended
        without closing (its budget, a lost boundary).
        """
        return outcome_label(
            None if self.status is None else self.status.state,
            self.quality,
            closed_boundary=self.phase is MissionPhase.DONE and self.estimate is not None,
            aborted=self.phase is MissionPhase.ABORTED,
        )

    def summary(self) -> dict[str, Any]:
        """The summary.json keys of the flight (docs/outputs.md); of every part, if resumed."""
        s = self.status
        summary = {
            "outcome": self.label,
            "failsafe": None if self.failsafe is None else str(self.failsafe),
            "status": None if s is None else s.state.value,
            "message": "" if s is None else s.message,
            "beta": self.beta,
            "reference_m": None if self.reference_m is None else list(self.reference_m),
            "samples": len(self.path),
            "path_length_m": path_length_m(self.track_m),  # the whole flight's, transit and all
            # the measured points': the path the tracker flew, as offline
            "tracked_path_length_m": path_length_m([(x, y) for x, y, _ in self.path]),
            "flight_time_s": self.flight_time_s,
            "utc_start": self.utc_start,
            "utc_end": self.utc_end,
            "swept_fraction": 0.0 if s is None else s.swept_fraction,
            "highest_reading": highest_reading(self.path),
            "quality": self.quality,
            **self.counters,
        }
        if self.earlier_parts:
            summary.update(self._parts(summary))
        return summary

    def _parts(self, summary: dict[str, Any]) -> dict[str, Any]:
        """A mission flown in parts: each part's figures, and the paths and times summed."""
        before = sum(int(p["samples"]) for p in self.earlier_parts)
        this = {
            "part": len(self.earlier_parts) + 1,
            "samples": len(self.path) - before,
            "path_length_m": summary["path_length_m"],
            "tracked_path_length_m": path_length_m([(x, y) for x, y, _ in self.path[before:]]),
            "flight_time_s": self.flight_time_s,
            "utc_start": self.part_utc_start,
            "utc_end": self.utc_end,
            "ended": summary["outcome"],
            "failsafe": summary["failsafe"],
        }
        parts = [*self.earlier_parts, this]
        return {
            "parts": parts,
            "path_length_m": sum(float(p["path_length_m"]) for p in parts),
            "flight_time_s": sum(float(p["flight_time_s"]) for p in parts),
        }


def ground_station_boundary(ring_m: Any) -> str:
    """The closed boundary in one STATUSTEXT line (41 characters after "Isoline: ").

    >>> import numpy as np
    >>> ground_station_boundary(np.array([[0, 0], [4, 0], [4, 2], [0, 2], [0, 0]]))
    'closed: area 8.0 m2, perimeter 12.0 m'
    >>> ground_station_boundary(np.array([[0, 0], [400, 0], [400, 300], [0, 0]]))
    'closed: area 60000 m2, perimeter 1200 m'
    """
    measures = region_measures(ring_m)
    area, perimeter = measures["boundary_area_m2"], measures["boundary_perimeter_m"]
    return f"closed: area {_figure(area)} m2, perimeter {_figure(perimeter)} m"


def ground_station_outcome(label: str, failsafe: FailsafeTriggered | None) -> str:
    """The flight's outcome in one STATUSTEXT line: its label, and the failsafe's kind.

    >>> ground_station_outcome("done", None)
    'outcome: done'
    """
    return f"outcome: {label}" + ("" if failsafe is None else f" ({failsafe.kind})")


def _figure(value: float) -> str:
    """One decimal under 1000, none above: what fits a STATUSTEXT and a crew reads."""
    return f"{value:.1f}" if abs(value) < 1000 else f"{value:.0f}"
