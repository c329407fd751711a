"""What every tracker offers the code that flies it, and the factory that picks one.

Two kinds of tracker exist, told apart by :attr:`Tracker.mode`:

- ``"step"``: the paper's way. Each target is flown to, the vehicle settles
  there, and one measurement (averaged over the dwell) is fed back.
- ``"continuous"``: the vehicle keeps flying towards the latest target and
  every sensor reading is fed back as it arrives, placed where it was taken.

Both are sans-IO: they take :class:`Measurement` records and return
:class:`TrackerStatus` records, and never read a clock.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Literal, Protocol

import numpy as np
from numpy.typing import NDArray

from companion.tracking.records import Measurement, TrackerState, TrackerStatus

if TYPE_CHECKING:
    from companion.config import MissionFile

__all__ = ["Tracker", "make_tracker"]


class Tracker(Protocol):
    """The interface the simulation and the mission runner drive."""

    mode: Literal["step", "continuous"]
    state: TrackerState
    beta: float | None
    reference_m: tuple[float, float] | None

    def start(self) -> TrackerStatus:
        """The first target (the start x0)."""
        ...

    def step(self, m: Measurement) -> TrackerStatus:
        """Consume one measurement; say what to do next."""
        ...

    def boundary_points(self) -> NDArray[np.float64]:
        """The points (N, 2) [m] the estimator fits, in flight order."""
        ...


def make_tracker(mission: MissionFile) -> Tracker:
    """The tracker a mission file asks for (``mission.tracker.method``)."""
    from companion.tracking.polar import PolarTracker

    m = mission.mission
    beta = None if m.threshold == "start" else float(m.threshold)
    return PolarTracker(
        m.tracker, m.acquire, start_m=m.start_m, beta=beta, reference_m=m.reference_point_m
    )
