"""The survey baseline: a boustrophedon (lawnmower) over a box, then a contour of the map.

What a crew flies when it does not trust a boundary follower: parallel lines
along x across the box ``box_m``, ``line_spacing_m`` apart, alternating in
direction, readings taken continuously all the way. The boundary is then the
level set ``{z = beta}`` of a map of the readings on a grid, traced by
contourpy; of its closed rings the one enclosing the largest area is the
answer (small rings are noise). The map is kriged by default, with the
contour follower's own field model (a Gaussian process on ``ln z`` that
smooths the counts' noise); scipy's ``griddata`` (``linear``, ``cubic``),
through every reading, closes less often on noisy counts and stops
improving near 0.1 m however dense the lines (docs/contour.md, "Measured").

It is a continuous-mode :class:`~companion.tracking.base.Tracker`: the
target is the current line's end, and every reading is kept.

>>> from companion.config import LawnmowerConfig
>>> cfg = LawnmowerConfig(box_m=((0.0, 0.0), (2.0, 1.0)), line_spacing_m=0.5)
>>> [tuple(round(v, 2) for v in p) for p in survey_waypoints(cfg, start_m=(0.0, 0.0))]
[(0.0, 0.0), (2.0, 0.0), (2.0, 0.5), (0.0, 0.5), (0.0, 1.0), (2.0, 1.0)]
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from contourpy import contour_generator
from numpy.typing import NDArray
from scipy.interpolate import griddata

from companion.config import EstimatorConfig, Interpolation, LawnmowerConfig
from companion.estimation import largest_closed_ring
from companion.evaluation import path_length_m
from companion.tracking.base import BoundaryEstimate, PartialBoundary
from companion.tracking.contour_estimate import (
    COUNT_FLOOR,
    GRID_CELLS,
    MAX_MODEL_READINGS,
    LogFieldModel,
)
from companion.tracking.ground import GroundView
from companion.tracking.records import Measurement, PositionTarget, TrackerState, TrackerStatus
from companion.tracking.verify import Check

__all__ = [
    "LawnmowerTracker",
    "contour_from_readings",
    "kriged_map",
    "partial_from_readings",
    "survey_waypoints",
]

FloatArray = NDArray[np.float64]


def survey_waypoints(
    cfg: LawnmowerConfig, *, start_m: tuple[float, float]
) -> list[tuple[float, float]]:
    """The lines' ends in flight order, beginning at the box corner nearest the start [m]."""
    (x0, y0), (x1, y1) = cfg.box_m
    lines = math.floor((y1 - y0) / cfg.line_spacing_m + 1e-9) + 1
    ys = [y0 + k * cfg.line_spacing_m for k in range(lines)]
    if abs(start_m[1] - y1) < abs(start_m[1] - y0):
        ys = ys[::-1]
    left_first = abs(start_m[0] - x0) <= abs(start_m[0] - x1)
    points = []
    for k, y in enumerate(ys):
        ends = (x0, x1) if (k % 2 == 0) == left_first else (x1, x0)
        points += [(ends[0], y), (ends[1], y)]
    return points


def contour_from_readings(
    points_m: FloatArray,
    values: FloatArray,
    beta: float,
    box_m: tuple[tuple[float, float], tuple[float, float]],
    *,
    grid_spacing_m: float = 0.05,
    method: Interpolation = "kriging",
    kriging_length_m: float = 0.9,
    band_sigmas: float = 2.0,
    max_readings: int = MAX_MODEL_READINGS,
    counts_per_unit: float = 1.0,
) -> BoundaryEstimate | None:
    """The largest closed ring (M, 2) [m] of ``{z = beta}`` in the interpolated readings.

    ``linear`` and ``cubic`` are scipy's ``griddata``, through every reading;
    ``kriging`` is the contour follower's own field model
    (:class:`~companion.tracking.contour_estimate.LogFieldModel`: a quadratic
    trend plus a Gaussian process on ``ln z``, with a count's noise), which
    smooths the readings' noise instead of passing through it, and gives the
    ring a band ``band_sigmas`` standard deviations across it, as the
    follower's level set has (:meth:`LogFieldModel.band`); over
    ``max_readings`` readings, it is fitted to means of consecutive runs of
    them, in the order flown (on a survey of 2000 m, 10,000 readings at 5 Hz,
    a run is 7 readings, 1.2 m of line; its map takes about 16 s).
    ``counts_per_unit`` is the counts a unit of reading stands for (the
    sensor's period, for cps). Returns None when no closed ring exists (the
    region is not inside the box).

    >>> xy = np.stack(np.meshgrid(np.linspace(-2, 2, 21), np.linspace(-2, 2, 21)), -1)
    >>> xy = xy.reshape(-1, 2)
    >>> z = 100 * np.exp(-np.sum(xy**2, axis=1) / 2)
    >>> found = contour_from_readings(xy, z, 100 * np.exp(-0.5), ((-2, -2), (2, 2)))
    >>> bool(abs(np.hypot(*found.ring_m.T).mean() - 1.0) < 0.02)
    True
    """
    if method == "kriging":
        model, xs, ys, u = kriged_map(
            points_m, values, box_m, grid_spacing_m, kriging_length_m, max_readings,
            counts_per_unit=counts_per_unit,
        )  # fmt: skip
        ring = largest_closed_ring(xs, ys, u, math.log(max(beta, COUNT_FLOOR)))
        return None if ring is None else BoundaryEstimate(ring, *model.band(ring, band_sigmas))
    xs, ys = _grid(box_m, grid_spacing_m)
    z = griddata(points_m, values, tuple(np.meshgrid(xs, ys)), method=method)
    ring = largest_closed_ring(xs, ys, np.ma.masked_invalid(z), beta)
    return None if ring is None else BoundaryEstimate(ring)


def kriged_map(
    points_m: FloatArray,
    values: FloatArray,
    box_m: tuple[tuple[float, float], tuple[float, float]],
    grid_spacing_m: float,
    kriging_length_m: float,
    max_readings: int = MAX_MODEL_READINGS,
    *,
    counts_per_unit: float = 1.0,
) -> tuple[LogFieldModel, FloatArray, FloatArray, FloatArray]:
    """The field model of the readings and its mean ``u`` on a grid over ``box_m``.

    The process costs N^3 to fit and N per grid cell: a long survey is
    averaged in runs of consecutive readings (to at most ``max_readings``),
    and a wide box is traced on no more cells across than the follower's
    level set (``GRID_CELLS``). Returns (model, xs (nx,), ys (ny,), u (ny, nx)).
    """
    (x0, y0), (x1, y1) = box_m
    grid_spacing_m = max(grid_spacing_m, max(x1 - x0, y1 - y0) / GRID_CELLS)
    xs, ys = _grid(box_m, grid_spacing_m)
    xx, yy = np.meshgrid(xs, ys)
    model = LogFieldModel(
        points_m,
        values,
        length_m=kriging_length_m,
        counts_per_unit=counts_per_unit,
        max_readings=max_readings,
    )
    u = model.mean(np.c_[xx.ravel(), yy.ravel()]).reshape(xx.shape)
    return model, xs, ys, u


def _grid(
    box_m: tuple[tuple[float, float], tuple[float, float]], spacing_m: float
) -> tuple[FloatArray, FloatArray]:
    """The grid's xs and ys over ``box_m``, ``spacing_m`` apart, its far edges included."""
    (x0, y0), (x1, y1) = box_m
    xs = np.arange(x0, x1 + spacing_m / 2, spacing_m)
    return xs, np.arange(y0, y1 + spacing_m / 2, spacing_m)


def partial_from_readings(
    points_m: FloatArray,
    values: FloatArray,
    beta: float,
    box_m: tuple[tuple[float, float], tuple[float, float]],
    *,
    grid_spacing_m: float = 0.05,
    kriging_length_m: float = 0.9,
    band_sigmas: float = 2.0,
    counts_per_unit: float = 1.0,
) -> PartialBoundary | None:
    """The longest line of ``{z = beta}`` in the kriged map of what the readings cover.

    For a survey with no closed ring: one cut short, or a region that runs
    out of the box. The map is traced over the part of ``box_m`` the
    readings span (their bounding box), not over lines never flown; its
    line carries a band as the closed ring's does (:meth:`LogFieldModel.across`).
    None where no line of beta crosses the covered part.
    """
    (bx0, by0), (bx1, by1) = box_m
    (x0, y0), (x1, y1) = points_m.min(axis=0), points_m.max(axis=0)
    covered = ((max(x0, bx0), max(y0, by0)), (min(x1, bx1), min(y1, by1)))
    (cx0, cy0), (cx1, cy1) = covered
    if cx1 - cx0 < grid_spacing_m or cy1 - cy0 < grid_spacing_m:
        return None
    model, xs, ys, u = kriged_map(
        points_m, values, covered, grid_spacing_m, kriging_length_m,
        counts_per_unit=counts_per_unit,
    )  # fmt: skip
    level = math.log(max(beta, COUNT_FLOOR))
    lines = [np.asarray(raw, dtype=np.float64) for raw in contour_generator(xs, ys, u).lines(level)]
    lines = [line for line in lines if len(line) >= 2]
    if not lines:
        return None
    line = max(lines, key=path_length_m)
    return PartialBoundary(line, model.across(line, band_sigmas)[1])


class LawnmowerTracker:
    """The boustrophedon survey (a continuous-mode tracker).

    Parameters
    ----------
    cfg
        The box, line spacing and budget (``mission.tracker.lawnmower``).
    start_m
        Where the vehicle begins [m]; with beta None, the first reading there is beta.
    beta
        The threshold [counts]; None for beta = z(x0).
    counts_per_unit
        The counts one unit of reading stands for (:attr:`SensorConfig.counts_per_unit`).
    ground
        For a dose-rate threshold read from the air: the detector's kernel and
        the crew's threshold. The boundary handed over is then the ground's
        line (`companion.tracking.ground`), and the map's line of the readings
        (the isoline the detector sees) is kept as ``visible_estimate``.
    """

    def __init__(
        self,
        cfg: LawnmowerConfig,
        *,
        start_m: tuple[float, float],
        beta: float | None = None,
        counts_per_unit: float = 1.0,
        ground: GroundView | None = None,
    ) -> None:
        self.mode: Literal["step", "continuous"] = "continuous"
        self.ground = ground
        self.visible_estimate: BoundaryEstimate | None = None
        self.estimate_from = "map"  # "ground model" once the ground's line is handed over
        self.cfg = cfg
        self.start_m = start_m
        self.beta = beta
        self.counts_per_unit = counts_per_unit
        self.reference_m: tuple[float, float] | None = None
        self.state = TrackerState.TRACKING
        self.message = ""
        self.waypoints = survey_waypoints(cfg, start_m=start_m)
        self.next_waypoint = 0
        self.readings: list[Measurement] = []
        self.path_m = 0.0
        self.estimate_note = ""  # why a finished survey has no closed boundary, for the crew

    def start(self) -> TrackerStatus:
        """The first target: the first line's start."""
        return self._status()

    def step(self, m: Measurement) -> TrackerStatus:
        """Keep the reading; move on to the next line end once this one is reached."""
        if self.state.terminal:
            return self._status()
        if self.readings:
            self.path_m += math.dist(self.readings[-1].xy_m, m.xy_m)
        self.readings.append(m)
        if self.beta is None:
            self.beta = m.value
        if math.dist(m.xy_m, self.waypoints[self.next_waypoint]) <= self.cfg.waypoint_tolerance_m:
            self.next_waypoint += 1
            if self.next_waypoint == len(self.waypoints):
                self._finish(TrackerState.CLOSED, "")
                return self._status()
        elapsed_s = m.t - self.readings[0].t
        if self.path_m > self.cfg.max_path_m or elapsed_s > self.cfg.max_time_s:
            self._finish(
                TrackerState.BUDGET_EXHAUSTED,
                f"survey unfinished after {self.path_m:.1f} m and {elapsed_s:.0f} s",
            )
        return self._status()

    @property
    def swept_fraction(self) -> float:
        return self.next_waypoint / len(self.waypoints)

    def boundary_points(self) -> FloatArray:
        """Every reading's position (N, 2) [m]: the survey has no boundary samples as such."""
        return np.array([r.xy_m for r in self.readings], dtype=np.float64).reshape(-1, 2)

    def estimate(self, cfg: EstimatorConfig) -> BoundaryEstimate | None:
        """The level set of the interpolated survey; None if unfinished or not closed in the box."""
        if self.state is not TrackerState.CLOSED or self.beta is None or len(self.readings) < 4:
            return None
        found = contour_from_readings(
            self.boundary_points(),
            np.array([r.value for r in self.readings]),
            self.beta,
            self.cfg.box_m,
            grid_spacing_m=self.cfg.grid_spacing_m,
            method=self.cfg.interpolation,
            kriging_length_m=self.cfg.kriging_length_m,
            band_sigmas=self.cfg.band_sigmas,
            counts_per_unit=self.counts_per_unit,
        )
        self.estimate_note = (
            ""
            if found is not None
            else f"no line of beta={self.beta:g} closes inside lawnmower.box_m: the region "
            "runs out of the box (or is not in it); widen the box"
        )
        if found is None or self.ground is None:
            return found
        self.visible_estimate = found
        on_ground = self.ground.estimate(
            self.boundary_points(),
            np.array([r.value for r in self.readings]),
            self.counts_per_unit,
            near_m=found.ring_m,
            sigmas=self.cfg.band_sigmas,
        )
        if on_ground is None:
            self.estimate_note = (
                f"the ground model's line of {self.ground.threshold_uSv_h:g} uSv/h does not "
                "close near the map's: the boundary is the line the detector sees"
            )
            return found
        self.estimate_from = "ground model"
        ring, inner, outer = on_ground
        return BoundaryEstimate(ring, inner, outer)

    def loop_checks(self, ring_m: FloatArray) -> list[Check]:
        """A survey flies no loop: only the polygon's own checks judge its map's line."""
        return []

    def partial_boundary(self) -> PartialBoundary | None:
        """The longest line of beta in the kriged map of the readings so far.

        For a survey without an estimate (cut short, or a region that runs
        out of the box; :func:`partial_from_readings`). None with a
        ``griddata`` map (it has no band and frays) or under 4 readings.
        """
        if self.beta is None or len(self.readings) < 4 or self.cfg.interpolation != "kriging":
            return None
        return partial_from_readings(
            self.boundary_points(),
            np.array([r.value for r in self.readings]),
            self.beta,
            self.cfg.box_m,
            grid_spacing_m=self.cfg.grid_spacing_m,
            kriging_length_m=self.cfg.kriging_length_m,
            band_sigmas=self.cfg.band_sigmas,
            counts_per_unit=self.counts_per_unit,
        )

    def _finish(self, state: TrackerState, message: str) -> None:
        self.state = state
        self.message = message

    def _status(self) -> TrackerStatus:
        done = self.state.terminal
        return TrackerStatus(
            state=self.state,
            target=None if done else PositionTarget(self.waypoints[self.next_waypoint], False),
            beta=self.beta,
            reference_m=None,
            swept_fraction=self.swept_fraction,
            delta_theta_rad=0.0,
            samples=len(self.readings),
            message=self.message,
        )
