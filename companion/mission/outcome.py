"""What a flight produced: the mission runner's answer, and what the crew is told of it."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from companion.errors import FailsafeTriggered
from companion.evaluation import highest_reading, path_length_m
from companion.mission.phases import MissionPhase
from companion.mission.record import PathRow
from companion.tracking.base import BoundaryEstimate, PartialBoundary
from companion.tracking.records import TrackerStatus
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
    path: list[tuple[float, float, float]] = field(default_factory=list)  # measured points
    path_rows: list[PathRow] = field(default_factory=list)  # their (t, UTC, height)
    utc_start: str = ""
    utc_end: str = ""
    track_m: list[tuple[float, float]] = field(default_factory=list)  # vehicle positions
    flight_time_s: float = 0.0
    counters: dict[str, Any] = field(default_factory=dict)
    events: list[str] = field(default_factory=list)
    quality: dict[str, Any] | None = None  # the boundary's checks (verify.quality_record)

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
        s = self.status
        return {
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
