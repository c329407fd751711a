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

from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal, Protocol

import numpy as np
from numpy.typing import NDArray

from companion.estimation import signed_area
from companion.evaluation import path_length_m
from companion.tracking.records import Measurement, TrackerState, TrackerStatus

if TYPE_CHECKING:
    from companion.config import EstimatorConfig, MissionFile
    from companion.tracking.ground import GroundView
    from companion.tracking.verify import Check

__all__ = ["BoundaryEstimate", "PartialBoundary", "Tracker", "make_tracker", "visible_ring"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class BoundaryEstimate:
    """The estimation phase's answer.

    Attributes
    ----------
    ring_m : ndarray (M, 2)
        The closed boundary [m], first point repeated last.
    inner_m, outer_m : ndarray (M, 2) or None
        Rings bounding the uncertainty band [m], where the estimator has one.
    """

    ring_m: FloatArray
    inner_m: FloatArray | None = None
    outer_m: FloatArray | None = None

    def half_width_m(self) -> FloatArray | None:
        """The band's half-width at each point of the rings (M,) [m]; None without a band."""
        if self.inner_m is None or self.outer_m is None:
            return None
        return np.hypot(*(self.outer_m - self.inner_m).T) / 2.0

    def widened(self, extra_m: float) -> BoundaryEstimate:
        """The same ring with ``extra_m`` added to its band's half-width in quadrature.

        An uncertainty of where the whole map lies (the vehicle's own
        position, which moves every reading alike) is independent of the
        field's: the half-width ``h`` becomes ``sqrt(h^2 + extra_m^2)``, across
        the ring as before. A ring without a band is returned as it is: a
        band of the position's alone would claim the field's known.
        """
        if extra_m <= 0.0 or self.inner_m is None or self.outer_m is None:
            return self
        gap = self.outer_m - self.inner_m  # outward, 2 h long
        half = np.hypot(*gap.T) / 2.0
        across = np.where(
            (half > 1e-12)[:, None],
            gap / np.maximum(2.0 * half, 1e-12)[:, None],
            _outward_normals(self.ring_m),
        )
        centre = (self.inner_m + self.outer_m) / 2.0
        wider = np.sqrt(half**2 + extra_m**2)[:, None]
        return BoundaryEstimate(self.ring_m, centre - wider * across, centre + wider * across)


def _outward_normals(ring_m: FloatArray) -> FloatArray:
    """Unit normals (N, 2) of a closed ring, pointing out of the region it encloses."""
    tangent = np.gradient(ring_m, axis=0)
    sign = 1.0 if signed_area(ring_m) > 0.0 else -1.0  # right of travel is outward round a CCW ring
    normal = sign * np.c_[tangent[:, 1], -tangent[:, 0]]
    return np.asarray(normal / np.maximum(np.hypot(*normal.T), 1e-12)[:, None], dtype=np.float64)


@dataclass(frozen=True)
class PartialBoundary:
    """The stretch of boundary a tracker followed without closing the loop.

    What a flight that ended early (a failsafe, the budget, a lost boundary)
    had measured of the boundary, as an open line: the crew's best
    knowledge of that stretch, not a region.

    Attributes
    ----------
    line_m : ndarray (N, 2)
        Points on the boundary [m], in flight order, not closed.
    half_width_m : ndarray (N,) or None
        The uncertainty band's half-width at each point [m], where the
        tracker has one.
    """

    line_m: FloatArray
    half_width_m: FloatArray | None = None

    @property
    def length_m(self) -> float:
        """The line's length [m]."""
        return path_length_m(self.line_m)

    def widened(self, extra_m: float) -> PartialBoundary:
        """The same line with ``extra_m`` added to its half-width in quadrature (if it has one)."""
        if extra_m <= 0.0 or self.half_width_m is None:
            return self
        return PartialBoundary(self.line_m, np.sqrt(self.half_width_m**2 + extra_m**2))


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

    def boundary_points(self) -> FloatArray:
        """The points (N, 2) [m] the estimator fits, in flight order."""
        ...

    def estimate(self, cfg: EstimatorConfig) -> BoundaryEstimate | None:
        """The closed boundary from what was explored; None if the loop never closed."""
        ...

    def partial_boundary(self) -> PartialBoundary | None:
        """The boundary followed so far, for a loop that has not closed; else None."""
        ...

    def loop_checks(self, ring_m: FloatArray) -> list[Check]:
        """What the loop flown says of the closed ``ring_m`` (:mod:`companion.tracking.verify`).

        A survey flies no loop: none.
        """
        ...


def visible_ring(tracker: Tracker) -> FloatArray | None:
    """The line the detector sees, where a tracker handed over the ground's instead; else None."""
    if getattr(tracker, "estimate_from", None) != "ground model":
        return None
    seen: BoundaryEstimate | None = getattr(tracker, "visible_estimate", None)
    return None if seen is None else seen.ring_m


def ground_view(mission: MissionFile) -> GroundView | None:
    """The ground's view of a mission whose threshold is a dose rate read through a calibrated
    detector (``sensor.calibration``), from its altitude; None otherwise (a threshold in counts,
    the paper's disk: the readings' own line is the boundary)."""
    from companion.tracking.ground import DetectorKernel, GroundView

    m, cal = mission.mission, mission.sensor.calibration
    uSv_h = getattr(m.threshold, "uSv_h", None)
    if uSv_h is None or cal is None:
        return None
    kernel = DetectorKernel(
        cal.cps_per_uSv_h, cal.background_cps, cal.air_attenuation_per_m, m.altitude_m
    )
    return GroundView(kernel, float(uSv_h), float(m.scale_m or kernel.radius_m(0.5)))


def make_tracker(mission: MissionFile) -> Tracker:
    """The tracker a mission file asks for (``mission.tracker.method``).

    ``contour`` and ``lawnmower`` are continuous-mode trackers; the paper's
    three (``deterministic``, ``adaptive``, ``adaptive_ekf``) are step-mode.
    """
    from companion.tracking.contour import ContourTracker
    from companion.tracking.lawnmower import LawnmowerTracker
    from companion.tracking.polar import PolarTracker

    m = mission.mission
    beta = mission.beta()
    if m.tracker.method == "contour":
        # the tracker's own time budget cannot outlast the mission's
        contour = m.tracker.contour
        contour = contour.model_copy(
            update={"max_time_s": min(contour.max_time_s, m.time_budget_s)}
        )
        return ContourTracker(
            contour,
            start_m=m.start_m,
            beta=beta,
            speed_m_s=m.cruise_speed_m_s,
            scale=m.scale_m or 1.0,
            counts_per_unit=mission.sensor.counts_per_unit,
            ground=ground_view(mission),
            fence=m.geofence,
        )
    if m.tracker.method == "lawnmower":
        return LawnmowerTracker(
            m.tracker.lawnmower,
            start_m=m.start_m,
            beta=beta,
            counts_per_unit=mission.sensor.counts_per_unit,
            ground=ground_view(mission),
        )
    return PolarTracker(
        m.tracker, m.acquire, start_m=m.start_m, beta=beta, reference_m=m.reference_point_m
    )
