"""A Cartesian contour follower: fly along the isoline itself, measuring on the move.

The paper's tracker steps around a reference point in polar coordinates, so it
can only follow a boundary that point sees whole. This one follows the level
set ``{z = beta}`` in the plane, keeping the region on its left (counter-
clockwise), from a local estimate of the field built from the last readings:

==============  ==============================================  ==============
symbol          meaning                                         code
==============  ==============================================  ==============
p               vehicle position at the reading                 ``m.xy_m``
a, g            fitted value at p, gradient                     ``value``, ``gradient``
e               (a - beta) / beta, normalised error             ``error``
d               (a - beta) / abs(g): cross-track distance [m]   ``cross_track_m``
tau             unit tangent: slope of the q behind p           ``tangent_rad``
psi             commanded heading [rad]                         ``heading_rad``
L_c             approach length [m]                             ``approach_length_m``
omega_max       turn-rate limit [rad/s]                         ``max_turn_rate_rad_s``
==============  ==============================================  ==============

The tangent is not the plane's (its direction across the path is poorly
known) but the slope of the boundary points ``q`` of the last
``tangent_window_m`` of path (:meth:`ContourTracker._local_boundary`). Each reading
moves the heading towards ``psi_d = angle(tau) - atan(d / L_c)``
(``steering: intercept``, a vector-field guidance law: along the tangent on the
boundary, turning outward when inside and inward when outside), by at most
``omega_max dt``, and puts the target ``lookahead_m`` ahead of the vehicle along
``psi``. With ``steering: pursuit``, ``psi_d`` instead points at the local
boundary curve ``pursuit_lookahead_m`` ahead of where the vehicle will be
``pursuit_predict_s`` later (:meth:`ContourTracker._pursuit_heading`): a
smoother, shorter flight on rounded boundaries, which cuts narrow necks and
bays (docs/contour.md, "Steering"). The local
model is a weighted least-squares plane through the readings of the last
``fit_window_s`` seconds, with a ridge prior pulling the gradient towards its
previous value, so the component across a straight stretch of path (which
the readings there cannot see) is kept rather than lost.

The start: a small probe circle through x0 gives the first gradient (and, with
``threshold: start``, beta = z(x0), as in the paper). With a threshold given,
the vehicle then climbs or descends the gradient until the reading crosses
beta. The loop closes when the vehicle is back within ``closure_radius_m`` of
one of the loop's first readings, travelling the same way as it did there,
after having been ``closure_away_m`` from it (see :meth:`ContourTracker._check_closure`
for which readings, and why the turn of the heading is reported but not relied on). A budget on
path and time ends any flight that does not close.

The estimate (:meth:`ContourTracker.estimate`) places seeds along the path
on the level set ``ln beta`` of a field model of every reading, and fits a
closed Fourier curve to the placed points, with a pointwise uncertainty band;
the pieces are in :mod:`companion.tracking.contour_estimate`. A fit that
crosses itself gives way to the field model's level set.

Once closed, where the budget allows, the vehicle flies a second look
(:meth:`ContourTracker._plan_second_look`): back to the stretch of boundary
whose band is widest, if it is over ``second_look_min_band_ratio`` times the
median (where the loop cut across a neck or a bay), at a fraction of cruise
speed, and the estimate is made again with those readings too.

>>> import math
>>> from companion.config import ContourConfig
>>> tracker = ContourTracker(ContourConfig(), start_m=(2.0, 0.0))
>>> tracker.start().target.measure
False
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from companion.config import ContourConfig, EstimatorConfig
from companion.estimation import resample_ring, ring_crossings
from companion.tracking.base import BoundaryEstimate, PartialBoundary
from companion.tracking.contour_estimate import (
    COUNT_FLOOR,
    LEVEL_SET_WIDER,
    MIN_GRADIENT_PER_M,
    BandedFit,
    LogFieldModel,
    fit_with_band,
    level_set_near_path,
    nearest_parameter,
    stretch_gap_m,
)
from companion.tracking.records import (
    NO_LEVEL_AT_START,
    Measurement,
    PositionTarget,
    TrackerState,
    TrackerStatus,
)
from companion.tracking.verify import Check, Verdict, judge_estimate, loop_checks

__all__ = [
    "PLANNED_AT_EDGE",
    "ContourTracker",
    "LocalBoundary",
    "fit_local_plane",
]

FloatArray = NDArray[np.float64]
TWO_PI = 2.0 * math.pi
PRIOR_LENGTH_M = 0.1  # the gradient prior weighs as much as the window's readings at 0.1 m
PROBE_LEAD_RAD = 2.0  # the probe target leads the vehicle round the circle by this angle
PROBE_SPREAD_M = 0.06  # the probe ends once the readings spread this far in both directions
SEED_SPACING_M = 0.05  # the level set is sought from a seed this often along the path
ANCHOR_READINGS = 1  # the closure anchors begin this many readings into the loop ...
ANCHOR_FRACTION = 0.25  # ... and run to this fraction of the loop's path so far
TRAVEL_READINGS = 3  # the direction of travel is taken over this many readings
CLOSURE_ALIGN_RAD = 1.2  # closing, the heading is within this of the loop's first heading
TANGENT_RIDGE = 0.05  # the boundary points' quadratic: ridge on its curvature term [m^4]
TANGENT_MIN_SPAN = 0.3  # ... fitted once the points span this fraction of the window
TANGENT_READINGS = 40  # ... of at most this many latest readings
MAX_STRETCH_GAP_M = 1.0  # a placed point nearer a stretch of path this far from its own is dropped
SECOND_LOOK_JOIN_M = 0.25  # a second look's transit ends this near its entry ...
SECOND_LOOK_TAIL_M = 0.6  # ... and the look this far past its stretch ...
SECOND_LOOK_REJOIN_M = 0.3  # ... once the vehicle is this near the estimate there
# closure is believed once the estimate rests on readings all the way round: no stretch
# of it longer than GAP_WINDOWS fit windows (fit_window_s at cruise) is further than
# COVER_WINDOWS of one from a placed reading (companion.tracking.verify, "coverage")
GAP_WINDOWS = 3.0
COVER_WINDOWS = 0.5
# a closure whose loop is shorter than its estimate did not go round it: fly on at once.
# The other checks (a fit that crosses itself, a loop that does not wind round its
# estimate, a stretch with no reading) fail too where the loop cut a lobe off, which
# is what a second look mends, so they are judged on the final estimate (_close)
CLOSURE_CHECKS = ("path_covers_perimeter",)
SEEK_TIME_FACTOR = 3.0  # the search along the gradient ends after this x its length at cruise
AT_COUNT_FLOOR = (
    f"beta = {{beta:g}} is at or under {COUNT_FLOOR:g} count, where the field model of ln "
    f"counts floors every reading: no boundary to follow there; give mission.threshold over "
    f"{COUNT_FLOOR:g}"
)
PLANNED_AT_EDGE = "level set closed along the grid's edge"  # a planned_on: _plan_second_look


def _wrap_pi(angle: float) -> float:
    return (angle + math.pi) % TWO_PI - math.pi


def _arc_apart(a: Any, b: Any, perimeter_m: float) -> Any:
    """How far apart arc lengths ``a`` and ``b`` are round a closed curve [m]."""
    return np.abs((a - b + perimeter_m / 2) % perimeter_m - perimeter_m / 2)


def _tangent_of(gradient: FloatArray) -> float:
    """The level set's direction, region on the left: the gradient turned by -90 deg [rad]."""
    return math.atan2(-float(gradient[0]), float(gradient[1]))


def fit_local_plane(
    offsets_m: FloatArray,
    values: FloatArray,
    weights: FloatArray,
    prior_gradient: FloatArray,
    prior_weight: float,
) -> tuple[float, FloatArray]:
    """Weighted least-squares plane ``z = a + g . d`` with a ridge prior on ``g``.

    Minimises ``sum_i w_i (z_i - a - g . d_i)^2 + lambda abs(g - g0)^2``.

    Parameters
    ----------
    offsets_m
        Reading positions relative to the point of interest, d_i (N, 2) [m].
    values
        Readings z_i (N,) [counts].
    weights
        w_i (N,).
    prior_gradient
        g0 (2,) [counts/m].
    prior_weight
        lambda [counts^0 m^2 per unit weight].

    Returns
    -------
    a : float
        The value at the point of interest [counts].
    g : ndarray (2,)
        The gradient [counts/m].

    >>> d = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    >>> a, g = fit_local_plane(d, 3.0 + 2.0 * d[:, 0] - d[:, 1], np.ones(3), np.zeros(2), 0.0)
    >>> round(a, 6), np.round(g, 6).tolist()
    (3.0, [2.0, -1.0])
    """
    design = np.c_[np.ones(len(values)), offsets_m]
    weighted = design.T * weights
    normal = weighted @ design
    rhs = weighted @ values
    # (A^T W A + Lambda) [a, g] = A^T W z + Lambda [0, g0]
    normal[1:, 1:] += prior_weight * np.eye(2)
    rhs[1:] += prior_weight * prior_gradient
    solution = np.linalg.lstsq(normal, rhs, rcond=None)[0]
    return float(solution[0]), np.asarray(solution[1:], dtype=np.float64)


@dataclass(frozen=True)
class LocalBoundary:
    """The boundary just behind the vehicle: ``y = a + b x + c x^2`` in a local frame.

    Attributes
    ----------
    origin_m : ndarray (2,)
        The frame's origin, the newest boundary point q [m].
    frame_rad : float
        Direction of the frame's x axis (the plane's tangent) [rad]; y is to its left.
    coefficients : tuple
        (a [m], b, c [1/m]).

    >>> local = LocalBoundary(np.zeros(2), math.pi / 2, (0.0, 0.0, 0.5))  # x axis north
    >>> [round(v, 9) for v in local.frame(np.array([-1.0, 2.0]))], local.y(1.0)
    ([2.0, 1.0], 0.5)
    """

    origin_m: FloatArray
    frame_rad: float
    coefficients: tuple[float, float, float]

    def frame(self, xy_m: FloatArray) -> tuple[float, float]:
        """``xy_m`` (2,) [m] in the local frame: (along, left) [m]."""
        c, s = math.cos(self.frame_rad), math.sin(self.frame_rad)
        dx, dy = np.asarray(xy_m, dtype=np.float64) - self.origin_m
        return float(c * dx + s * dy), float(-s * dx + c * dy)

    def y(self, x: float) -> float:
        """The boundary's offset to the left at ``x`` along the frame [m]."""
        a, b, c = self.coefficients
        return a + b * x + c * x * x


class ContourTracker:
    """The contour follower (a continuous-mode :class:`~companion.tracking.base.Tracker`).

    Parameters
    ----------
    cfg
        Gains, windows and budget (``mission.tracker.contour``).
    start_m
        The start x0 [m].
    beta
        The threshold [counts]; None for beta = z(x0).
    speed_m_s
        The speed it is flown at [m/s] (``mission.cruise_speed_m_s``): what a
        second look would cost in time.
    scale
        The mission's length scale ``s`` (``mission.scale_m`` / 1 m): this
        module's own lengths (``PROBE_SPREAD_M`` ...) are the paper's times it,
        as the configuration's are (``companion.config.scale``).
    """

    def __init__(
        self,
        cfg: ContourConfig,
        *,
        start_m: tuple[float, float],
        beta: float | None = None,
        speed_m_s: float = 1.0,
        scale: float = 1.0,
    ) -> None:
        self.mode: Literal["step", "continuous"] = "continuous"
        self.cfg = cfg
        self.speed_m_s = speed_m_s
        self.scale = scale
        self.start_m = start_m
        self.beta = beta
        self._beta_from_start = beta is None
        self.reference_m: tuple[float, float] | None = None
        self.state = TrackerState.ACQUIRING
        self.phase = "probe"  # probe -> (seek) -> follow -> (second_look) -> done
        self.message = ""
        self.readings: list[Measurement] = []
        self.gradients: list[FloatArray] = []  # the causal gradient estimate at each reading
        self.heading_rad = 0.0
        self.turn_rad = 0.0  # heading turned since the loop began
        self.path_m = 0.0
        self.loop_start = 0  # index of the first reading of the loop
        self.loop_end: int | None = None  # index of the reading that closed it
        self.first_boundary_m: tuple[float, float] | None = None
        self.first_pass: BandedFit | None = None  # the closed fit at closure
        self.first_estimate: BoundaryEstimate | None = None  # the estimate at closure
        self.second_look: dict[str, Any] = {}  # what the second looks flew and bought
        self.second_looks: list[dict[str, Any]] = []  # each second look flown
        self._looked_at: list[FloatArray] = []  # the centre of each stretch looked at
        # the estimate a look steers by: ring, arc length, perimeter, entry, span, cap
        self._look_ring: tuple[FloatArray, FloatArray, float, int, float, float] | None = None
        self._look_start_path_m = 0.0
        self._fits: dict[tuple[int, EstimatorConfig], BandedFit | None] = {}  # (stop, cfg) -> fit
        self._level_sets: dict[tuple[int, EstimatorConfig, bool], BoundaryEstimate | None] = {}
        self._models: dict[tuple[int, int], LogFieldModel] = {}  # (start, stop) -> field model
        # (start, stop, loop_end) -> the placed points, their std and path (_placed)
        self._placed_kept: dict[
            tuple[int, int, int | None], tuple[FloatArray, FloatArray, FloatArray]
        ] = {}
        self.estimate_from = "fit"  # or "level set": see estimate()
        self.false_closures: list[dict[str, Any]] = []  # closures that failed them, in order
        self.last_false_verdict: Verdict | None = None  # the last of them's checks
        self.estimate_note = ""  # what the crew should know of how the estimate was made
        self._gradient = np.zeros(2)
        self._probe_centre = (start_m[0] - cfg.probe_radius_m, start_m[1])
        self._probe_swept_rad = 0.0
        self._probe_angle: float | None = None
        self._seek_sign = 0.0
        self._crossed_at_m = 0.0  # path [m] at the loop's last crossing of beta
        self._seek_start_path_m = 0.0
        self._seek_start_t = 0.0
        self._closest_m = math.inf
        self._closing_anchor = 0
        self.anchor_index = 0  # the reading the loop closed on (s = 0 of the estimate)
        # closure: (reading, where, way on) per anchor, and how far the vehicle has
        # been from each since; per loop reading, the path to it and the way on from it
        self._anchors: list[tuple[int, tuple[float, float], float]] = []
        # (path [m], q [m]) of the latest readings, for the tangent
        self._boundary_behind: deque[tuple[float, FloatArray]] = deque(maxlen=TANGENT_READINGS)
        self._away: list[float] = []
        self._loop_along: list[float] = []
        self._loop_travel: list[float] = []
        self._next_anchor = 0
        self._loop_start_path_m = 0.0
        self._last_turn_rad = 0.0
        self._target: PositionTarget | None = None
        self._curvature_prior = 0.0  # pursuit: the last local boundary's c [1/m]

    # -- protocol ------------------------------------------------------------

    def start(self) -> TrackerStatus:
        """The first target: x0 itself; the first reading there sets beta if asked."""
        self._target = PositionTarget(self.start_m, measure=False)
        return self._status()

    def step(self, m: Measurement) -> TrackerStatus:
        """Consume one reading, taken at ``m.xy_m`` at time ``m.t``; return the next target."""
        if self.state.terminal:
            return self._status()
        previous = self.readings[-1] if self.readings else None
        # the heading may turn by omega_max dt: dt is the gap since the last reading,
        # at most a fit window (a dropout's gap is not a licence to turn round)
        gap_s = 0.0 if previous is None else max(m.t - previous.t, 0.0)
        dt = min(gap_s, max(self.cfg.fit_window_s, 1.0))
        if previous is not None:
            self.path_m += math.dist(previous.xy_m, m.xy_m)
        self.readings.append(m)
        if self.beta is None:
            self.beta = m.value  # the paper: beta = z(x0)
            if self.beta <= 0:
                self._finish(TrackerState.NO_REGION, NO_LEVEL_AT_START)
                return self._status()
        if self.beta <= COUNT_FLOOR:
            # ln beta is the floor itself: every reading of 1 count or none reads as on
            # the boundary, and the vehicle would fly straight on, away from the site
            self._finish(TrackerState.NO_REGION, AT_COUNT_FLOOR.format(beta=self.beta))
            return self._status()
        value, gradient = self._local_model(m)
        self._gradient = gradient
        self.gradients.append(gradient)
        if self.phase == "probe":
            self._probe(m)
        elif self.phase == "transit":
            self._transit(m)
        elif self.phase == "seek":
            self._seek(m, value, gradient, dt)
        else:
            self._follow(m, value, gradient, dt)
        if not self.state.terminal:
            elapsed_s = m.t - self.readings[0].t
            over = self.path_m > self.cfg.max_path_m or elapsed_s > self.cfg.max_time_s
            if over and self.loop_end is not None:  # closed: a second look ends here
                self.second_look["ended"] = "at the tracker's path and time budget"
                self._close(last_chance=True)
            elif over and self.false_closures:
                self._finish(
                    TrackerState.SUSPECT,
                    f"no verified loop within {self.path_m:.1f} m and {elapsed_s:.0f} s: "
                    f"{len(self.false_closures)} closure(s) failed their checks, the last "
                    f"{self.false_closures[-1]['why']}",
                )
            elif over:
                self._finish(
                    TrackerState.BUDGET_EXHAUSTED,
                    f"no loop closure within {self.path_m:.1f} m and {elapsed_s:.0f} s",
                )
        return self._status()

    @property
    def swept_fraction(self) -> float:
        if self.loop_end is not None:
            return 1.0
        return min(1.0, max(0.0, self.turn_rad / TWO_PI))

    def boundary_points(self) -> FloatArray:
        """The loop's path placed on the level set (N, 2) [m], in flight order."""
        return self._placed_points(self.loop_start, len(self.readings))

    def partial_boundary(self) -> PartialBoundary | None:
        """The loop's readings placed on the level set, with their band, if it never closed.

        What a flight cut short (a failsafe, the budget, a lost boundary) knew
        of the stretch it followed: the same placed points and per-point
        standard deviation as the closed fit's, ``band_sigmas`` of them on
        each side. The field model of a part of a loop sees the region from
        one side only, so this band is less sure than a closed loop's.
        None once the loop closed (:meth:`estimate` is the answer) or before
        it began (the probe and the climb follow no boundary).
        """
        if self.loop_end is not None or self.first_boundary_m is None:
            return None
        points, std, _ = self._placed(self.loop_start, len(self.readings))
        if len(points) < 2:
            return None
        return PartialBoundary(points, self.cfg.band_sigmas * std)

    def estimate(self, cfg: EstimatorConfig) -> BoundaryEstimate | None:
        """The closed curve through the placed points, with its band; None unless closed.

        A boundary the follower went round is a simple closed curve, but the
        fit through the placed points can cross itself: where the path wove
        wide in a bay, or passed the same stretch twice, the flight order of
        the points is not their order along the boundary. The field model
        has no order: then the estimate is its level set near the path
        instead (:meth:`_level_set_estimate`), and ``estimate_from`` says so.
        After a second look the flight order is not the boundary's either
        (the look may have found a lobe the loop cut off), so the estimate is
        the level set of every reading, the transits' included.
        """
        looked = sum("flown_path_m" in look for look in self.second_looks)
        banded = self.banded_estimate(cfg, first_pass=looked > 0)
        if banded is None:
            return None
        crossings = ring_crossings(banded.ring_m)
        if crossings == 0 and not looked:
            self.estimate_from, self.estimate_note = "fit", ""
            return BoundaryEstimate(banded.ring_m, banded.inner_m, banded.outer_m)
        level_set = self._level_set(cfg)
        why = (
            f"after {looked} second look{'s' if looked > 1 else ''}"
            if looked
            else f"the closed fit crossed itself ({crossings}x)"
        )
        if level_set is None or ring_crossings(level_set.ring_m) > 0:
            self.estimate_from = "fit"
            self.estimate_note = (
                f"{why}, the field model's level set did not close: the estimate is the "
                "fit at closure; re-fly the loop"
            )
            return BoundaryEstimate(banded.ring_m, banded.inner_m, banded.outer_m)
        self.estimate_from = "level set"
        self.estimate_note = f"{why}: the estimate is the field model's level set near the path"
        return level_set

    def _level_set(
        self, cfg: EstimatorConfig, *, closed_at_edge: bool = False
    ) -> BoundaryEstimate | None:
        """:meth:`_level_set_estimate` of the readings so far, kept."""
        key = (len(self.readings), cfg, closed_at_edge)
        if key not in self._level_sets:
            self._level_sets[key] = self._level_set_estimate(cfg, closed_at_edge=closed_at_edge)
        return self._level_sets[key]

    def _level_set_estimate(
        self, cfg: EstimatorConfig, *, closed_at_edge: bool = False
    ) -> BoundaryEstimate | None:
        """The level set ``{mu = ln beta}`` of the loop's field model, with a band.

        The band's half-width at each point is ``band_sigmas`` standard
        deviations across the level set, ``sqrt(var(q)) / abs(grad mu(q))``,
        as for each placed point of the fit.
        """
        assert self.beta is not None
        model = self._field_model(self.loop_start, len(self.readings))
        level, near_m = math.log(self.beta), self.first_boundary_m  # the loop's own region
        if closed_at_edge:  # asked once the plain traces closed no line: only the last grid
            wider_m = LEVEL_SET_WIDER * self.cfg.max_shift_m
            line = model.level_set(
                level, model.xy, margin_m=wider_m, closed_at_edge=True, near_m=near_m
            )
        else:
            line = level_set_near_path(model, level, margin_m=self.cfg.max_shift_m, near_m=near_m)
        if line is None:
            return None
        ring = resample_ring(line, cfg.resample_points)
        return BoundaryEstimate(ring, *model.band(ring, self.cfg.band_sigmas))

    def banded_estimate(
        self, cfg: EstimatorConfig, *, first_pass: bool = False
    ) -> BandedFit | None:
        """:meth:`estimate` with the band's detail; ``first_pass`` ignores the second look.

        Each fit is kept: without a second look, the estimate is the fit made
        at closure (about 0.7 s of compute, not done twice).
        """
        if self.loop_end is None:
            return None
        stop = self.loop_end + 1 if first_pass else len(self.readings)
        key = (stop, cfg)
        if key not in self._fits:
            self._fits[key] = self._banded_fit(stop, cfg)
        return self._fits[key]

    def _banded_fit(self, stop: int, cfg: EstimatorConfig) -> BandedFit | None:
        """The closed fit of the loop's readings before ``stop``, with its band."""
        assert self.loop_end is not None
        points, std, flown = self._placed(self.loop_start, stop)
        if len(points) < 8:
            return None
        # the parameter: path flown along the first loop, normalised, s = 0 at the
        # anchor and 1 back at it (what was flown before the anchor wraps to s ~ 1);
        # later points (a second look) take their nearest place on the first pass's curve
        xy = np.array([r.xy_m for r in self.readings[self.loop_start : stop]])
        along = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
        anchor = along[self.anchor_index - self.loop_start]
        end = along[self.loop_end - self.loop_start]
        loop = flown <= end + 1e-9
        s = (flown - anchor) / max(float(end - anchor), 1e-9)
        if not loop.all() and self.first_pass is not None:
            s[~loop] = nearest_parameter(self.first_pass.fit, points[~loop])
        return fit_with_band(
            points,
            point_std_m=std,
            band_sigmas=self.cfg.band_sigmas,
            max_harmonics=cfg.max_harmonics,
            samples=cfg.resample_points,
            s=s,
        )

    # -- the local field model -------------------------------------------------

    def _local_model(self, m: Measurement) -> tuple[float, FloatArray]:
        """Value and gradient at ``m.xy_m`` from the readings of the last ``fit_window_s``."""
        window = [r for r in self.readings[-60:] if m.t - r.t <= self.cfg.fit_window_s]
        here = np.asarray(m.xy_m)
        offsets = np.array([r.xy_m for r in window]) - here
        values = np.log(np.maximum([r.value for r in window], COUNT_FLOOR))
        # newer readings weigh more: a linear ramp over the window
        weights = 1.0 - np.array([m.t - r.t for r in window]) / (1.5 * self.cfg.fit_window_s)
        prior = float(weights.sum()) * (self.scale * PRIOR_LENGTH_M) ** 2
        if self.phase == "probe":
            prior *= 1e-3  # nothing is known yet: let the probe's readings speak
        return fit_local_plane(offsets, values, weights, self._gradient, prior)

    def _placed_points(self, start: int, stop: int) -> FloatArray:
        """The path along readings start..stop-1 moved onto the level set."""
        return self._placed(start, stop)[0]

    def _placed(self, start: int, stop: int) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Seeds along the flown path, moved onto the level set (see :class:`LogFieldModel`).

        The seeds are the path between readings start..stop-1, every
        ``SEED_SPACING_M``; returns the placed points (K, 2) [m], their standard
        deviation across the level set [m] and the path flown to each seed [m].

        A placed point is dropped if the stretch of path nearest it lies more
        than ``MAX_STRETCH_GAP_M`` of path from its own seed (:func:`stretch_gap_m`).
        Where the vehicle cut into the region, its seeds there descend onto
        the boundary the path follows later, and the flight order would put
        those points in the wrong place of the closed fit (which then spikes
        across the region); the later pass has them in its own place.

        Kept: the estimate, the band and the closure's checks each ask for the
        same readings' points (seconds of compute on a long loop).
        """
        key = (start, stop, self.loop_end)
        if key not in self._placed_kept:
            self._placed_kept[key] = self._place(start, stop)
        return self._placed_kept[key]

    def _place(self, start: int, stop: int) -> tuple[FloatArray, FloatArray, FloatArray]:
        """:meth:`_placed`, computed."""
        assert self.beta is not None
        window = self.readings[start:stop]
        if len(window) < 3:
            return np.zeros((0, 2)), np.zeros(0), np.zeros(0)
        model = self._field_model(start, stop)
        xy = model.xy
        along = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
        flown = np.arange(0.0, along[-1] + 1e-9, self.scale * SEED_SPACING_M)
        seeds = np.c_[np.interp(flown, along, xy[:, 0]), np.interp(flown, along, xy[:, 1])]
        points, std, kept = model.level_points(
            seeds, math.log(self.beta), max_shift_m=self.cfg.max_shift_m
        )
        end = self.loop_end
        loop_length_m = (
            float(along[end - start]) if end is not None and start <= end < stop else math.inf
        )
        gap = stretch_gap_m(points, flown[kept], seeds, flown, loop_length_m)
        own = gap <= self.scale * MAX_STRETCH_GAP_M
        return points[own], std[own], flown[kept][own]

    def _field_model(self, start: int, stop: int) -> LogFieldModel:
        """The field model of readings start..stop-1, kept: the fit's placed points, the
        explored points and the level set of the same readings share one."""
        key = (start, stop)
        if key not in self._models:
            window = self.readings[start:stop]
            xy = np.array([r.xy_m for r in window], dtype=np.float64)
            z = np.array([r.value for r in window], dtype=np.float64)
            self._models[key] = LogFieldModel(xy, z, length_m=self.cfg.gp_length_m)
        return self._models[key]

    # -- phases -----------------------------------------------------------------

    def _ahead(self, m: Measurement) -> PositionTarget:
        x, y = m.xy_m
        look = self.cfg.lookahead_m
        speed_m_s = None
        if self.phase == "second_look":
            speed_m_s = self.cfg.second_look_speed_fraction * self.speed_m_s
        return PositionTarget(
            (x + look * math.cos(self.heading_rad), y + look * math.sin(self.heading_rad)),
            measure=False,
            speed_m_s=speed_m_s,
        )

    def _turn_towards(self, desired_rad: float, dt: float) -> None:
        limit = self.cfg.max_turn_rate_rad_s * dt
        turn = min(max(_wrap_pi(desired_rad - self.heading_rad), -limit), limit)
        self.heading_rad += turn
        self._last_turn_rad = turn
        if self.phase in ("follow", "second_look"):
            self.turn_rad += turn

    def _probe(self, m: Measurement) -> None:
        """Fly a small circle through x0 until the readings span both directions."""
        cx, cy = self._probe_centre
        angle = math.atan2(m.xy_m[1] - cy, m.xy_m[0] - cx)
        if self._probe_angle is not None:
            self._probe_swept_rad += abs(_wrap_pi(angle - self._probe_angle))
        self._probe_angle = angle
        xy = np.array([r.xy_m for r in self.readings])
        spread = np.sqrt(np.maximum(np.linalg.eigvalsh(np.cov(xy.T)), 0.0)) if len(xy) > 2 else [0]
        if (
            min(spread) >= self.scale * PROBE_SPREAD_M and len(xy) >= 6
        ) or self._probe_swept_rad >= TWO_PI:
            self._begin_after_probe(m)
            return
        r = self.cfg.probe_radius_m
        lead = angle + PROBE_LEAD_RAD
        self._target = PositionTarget((cx + r * math.cos(lead), cy + r * math.sin(lead)), False)

    def _begin_after_probe(self, m: Measurement) -> None:
        assert self.beta is not None
        g = self._gradient
        self.state = TrackerState.TRACKING
        if float(np.hypot(*g)) == 0.0:
            # every probe reading at the floor of ln max(z, 1): background, nothing to
            # climb; a heading picked blind would fly off the site (or sit at the fence)
            self._finish(
                TrackerState.NO_REGION,
                f"every reading round the start is background (at most {COUNT_FLOOR:g} "
                "count): no gradient to climb towards a region; start nearer it",
            )
            return
        value, _ = self._local_model(m)
        error = math.exp(value) / self.beta - 1.0
        if self._beta_from_start or abs(error) < 0.05:
            self._begin_loop(m, g)
        else:
            self.state = TrackerState.ACQUIRING
            self.phase = "seek"
            self._seek_sign = 1.0 if error < 0 else -1.0
            self.heading_rad = math.atan2(self._seek_sign * g[1], self._seek_sign * g[0])
            self._seek_start_path_m = self.path_m
            self._seek_start_t = m.t
            self._target = self._ahead(m)

    def _seek(self, m: Measurement, value: float, gradient: FloatArray, dt: float) -> None:
        """Climb (or descend) the gradient until the reading crosses beta."""
        assert self.beta is not None
        if (value - math.log(self.beta)) * self._seek_sign >= 0:
            self.state = TrackerState.TRACKING
            self._begin_loop(m, gradient)
            return
        if self.path_m - self._seek_start_path_m > self.cfg.search_max_m:
            self._finish(
                TrackerState.NO_REGION,
                f"no crossing of beta={self.beta:g} within {self.cfg.search_max_m:g} m "
                "along the gradient",
            )
            return
        # the search's time, too: a vehicle held back (a target the geofence moves
        # inside, a speed limit) covers no path, and would search until its battery ran low
        search_s = SEEK_TIME_FACTOR * self.cfg.search_max_m / self.speed_m_s
        if m.t - self._seek_start_t > search_s:
            self._finish(
                TrackerState.NO_REGION,
                f"no crossing of beta={self.beta:g} in {search_s:.0f} s of search along the "
                f"gradient ({self.path_m - self._seek_start_path_m:.1f} m flown of "
                f"{self.cfg.search_max_m:g} m: held back, by the geofence or a speed limit?)",
            )
            return
        self._turn_towards(
            math.atan2(self._seek_sign * gradient[1], self._seek_sign * gradient[0]), dt
        )
        self._target = self._ahead(m)

    def _begin_loop(self, m: Measurement, gradient: FloatArray) -> None:
        self.phase = "follow"
        self.loop_start = len(self.readings) - 1
        self._crossed_at_m = self.path_m
        self._next_anchor = self.loop_start + ANCHOR_READINGS
        self._loop_start_path_m = self.path_m
        self._loop_along = [0.0]
        self.first_boundary_m = m.xy_m
        self.heading_rad = _tangent_of(gradient)
        self.turn_rad = 0.0
        self._target = self._ahead(m)

    def _follow(self, m: Measurement, value: float, gradient: FloatArray, dt: float) -> None:
        """The guidance law of the module docstring, then closure and the second look."""
        assert self.beta is not None
        g_norm = max(float(np.hypot(*gradient)), MIN_GRADIENT_PER_M / self.scale)
        cross_track_m = (value - math.log(self.beta)) / g_norm  # d > 0: inside the region
        unit = gradient / g_norm
        local = self._local_boundary(m, cross_track_m, unit)
        if self.cfg.steering == "pursuit" and local is not None:
            desired_rad = self._pursuit_heading(m, local)
        else:
            tangent_rad = self._tangent(local, unit)
            # psi_d = angle(tau) - atan(d / L_c): inside, turn outward (right); outside, inward
            offset_m = self.cfg.second_look_offset_m if self.phase == "second_look" else 0.0
            desired_rad = tangent_rad - math.atan(
                (cross_track_m + offset_m) / self.cfg.approach_length_m
            )
        self._turn_towards(desired_rad, dt)
        self._target = self._ahead(m)
        if self.phase == "follow":
            if self.loop_end is None and self._lost(m):  # once closed, a loop is never lost
                return
            self._check_closure(m)
        elif self._second_look_done(m):
            self._end_second_look()

    def _lost(self, m: Measurement) -> bool:
        """End the loop, status lost, once its readings stay on one side of beta too long.

        A loop weaves across the boundary: on the benchmark's scenes no stretch
        of one reads on one side for over 9 m (the lobes; 4.6 m elsewhere). A
        field that is flat where the vehicle is (a sensor stuck, a threshold
        at the background) gives the law nothing to turn by, and it flies
        straight on, off the site: ``lost_after_m`` of that ends the loop.
        """
        assert self.beta is not None
        previous = self.readings[-2]
        if (previous.value >= self.beta) != (m.value >= self.beta):
            self._crossed_at_m = self.path_m
        elif self.path_m - self._crossed_at_m > self.cfg.lost_after_m:
            side = "above" if m.value >= self.beta else "below"
            self._finish(
                TrackerState.LOST,
                f"no reading of the last {self.cfg.lost_after_m:g} m of the loop crossed "
                f"beta={self.beta:g} (all {side} it): the boundary is lost",
            )
            return True
        return False

    def _local_boundary(
        self, m: Measurement, cross_track_m: float, unit: FloatArray
    ) -> LocalBoundary | None:
        """The boundary behind the vehicle: a quadratic through its last boundary points.

        The plane's gradient is poorly known across the path (the readings lie
        along it), and its direction is what the law turns by. Each reading's
        boundary point ``q = p - d g / abs(g)`` depends on that direction only
        through ``d``, which is small. So the boundary is ``y = a + b x + c x^2``
        fitted to the ``q`` of the last ``tangent_window_m`` of path, in the
        frame of the plane's tangent at the newest ``q``, with a ridge of
        ``TANGENT_RIDGE`` on ``c``; None until the points span
        ``TANGENT_MIN_SPAN`` of the window.

        The ridge pulls ``c`` towards zero for the intercept law: on a bend of
        1.4 m radius, with 5 points in the window, that turns the tangent about
        11 deg outward, and the vehicle rides about 0.1 m outside. That margin
        keeps it out of narrow necks and bays, and centring the ridge cut more
        of them (docs/contour.md, "Steering"). The pursuit law, which needs
        the curve ahead, pulls ``c`` towards the previous fit's instead.
        """
        window_m = self.cfg.tangent_window_m
        if window_m <= 0:
            return None
        plane_rad = _tangent_of(unit)
        q = np.asarray(m.xy_m) - cross_track_m * unit
        self._boundary_behind.append((self.path_m, q))
        recent = [b for s, b in self._boundary_behind if self.path_m - s <= window_m]
        tau = np.array([math.cos(plane_rad), math.sin(plane_rad)])
        offsets = np.array(recent) - q
        x, y = offsets @ tau, offsets @ np.array([-tau[1], tau[0]])
        if len(recent) < 4 or float(np.ptp(x)) < TANGENT_MIN_SPAN * window_m:
            return None
        design = np.c_[np.ones_like(x), x, x * x]
        ridge = TANGENT_RIDGE * self.scale**4  # the x^2 column grows as s^2, its normal as s^4
        normal = design.T @ design + np.diag([1e-9, 1e-9, ridge])
        rhs = design.T @ y
        if self.cfg.steering == "pursuit":
            rhs[2] += ridge * self._curvature_prior
        a, b, c = (float(v) for v in np.linalg.solve(normal, rhs))
        self._curvature_prior = c
        return LocalBoundary(origin_m=q, frame_rad=plane_rad, coefficients=(a, b, c))

    @staticmethod
    def _tangent(local: LocalBoundary | None, unit: FloatArray) -> float:
        """The boundary's direction at the vehicle [rad]: the local quadratic's slope at
        the newest boundary point, or the plane's tangent until there is one."""
        if local is None:
            return _tangent_of(unit)
        return local.frame_rad + math.atan(local.coefficients[1])

    def _pursuit_heading(self, m: Measurement, local: LocalBoundary) -> float:
        """Heading for the local boundary ``pursuit_lookahead_m`` on from where the vehicle
        will be ``pursuit_predict_s`` from now [rad].

        The quadratic carries the bend ahead (the intercept law has no
        feed-forward of it), and steering from the predicted position damps
        the loop: the vehicle's course lags its command by about 0.3 s, which
        is what makes the intercept law weave (docs/contour.md, "Steering").
        """
        here = np.asarray(m.xy_m, dtype=np.float64)
        previous = self.readings[-2]
        if m.t > previous.t:
            velocity = (here - np.asarray(previous.xy_m)) / (m.t - previous.t)
            here = here + self.cfg.pursuit_predict_s * velocity
        x, y = local.frame(here)
        look = self.cfg.pursuit_lookahead_m
        return local.frame_rad + math.atan2(local.y(x + look) - y, look)

    def _check_closure(self, m: Measurement) -> None:
        """Closed: back near an anchor, travelling the same way, past the closest approach.

        One loop of a simple closed curve turns the tangent by 2 pi, but the path
        is not the curve: a tight turn-about at a concave corner (a small loop in
        the path) adds 2 pi without going round, so the heading's turn cannot be
        counted on. What tells the return from a mere pass near an anchor is the
        direction of travel: on the far side of a thin neck, and on a turn-about,
        the vehicle goes the other way. The vehicle must also have been
        ``closure_away_m`` from the anchor since it was there.

        The anchors are the loop's readings in the first ``ANCHOR_FRACTION`` of
        the path flown so far, each with the way the vehicle went on from it. A
        vehicle that comes back wide of where the loop began (further than
        ``closure_radius_m`` from its first readings) still closes on the
        readings a little further on; and a turn-about, however tight, is always
        later in the loop than that fraction of it.
        """
        along_now = self.path_m - self._loop_start_path_m
        index = len(self.readings) - 1
        if index - self.loop_start >= ANCHOR_READINGS + TRAVEL_READINGS:
            # the reading TRAVEL_READINGS back now has the way it went on
            self._loop_travel.append(self._travel_rad())
        while self._next_anchor - self.loop_start - ANCHOR_READINGS < len(self._loop_travel):
            anchor = self._next_anchor
            if self._loop_along[anchor - self.loop_start] > ANCHOR_FRACTION * along_now:
                break
            way = self._loop_travel[anchor - self.loop_start - ANCHOR_READINGS]
            where = self.readings[anchor].xy_m
            since = np.array([r.xy_m for r in self.readings[anchor:]]) - where
            self._anchors.append((anchor, where, way))
            self._away.append(float(np.max(np.hypot(*since.T))))
            self._next_anchor += 1
        self._loop_along.append(along_now)
        if not self._anchors:
            return
        xy = np.array([a[1] for a in self._anchors])
        distances = np.hypot(*(xy - np.asarray(m.xy_m)).T)
        away = np.maximum(np.asarray(self._away), distances)
        self._away = away.tolist()
        ways = np.array([a[2] for a in self._anchors])
        travel = self._travel_rad()
        aligned = np.abs((travel - ways + math.pi) % TWO_PI - math.pi) <= CLOSURE_ALIGN_RAD
        near = (
            (distances <= self.cfg.closure_radius_m) & aligned & (away >= self.cfg.closure_away_m)
        )
        if not near.any():
            self._closest_m = math.inf
            return
        k = int(np.argmin(np.where(near, distances, np.inf)))
        if distances[k] < self._closest_m:
            self._closest_m = float(distances[k])  # still closing in: wait for the closest approach
            self._closing_anchor = self._anchors[k][0]
            return
        self.loop_end = len(self.readings) - 1
        self.anchor_index = self._closing_anchor
        verdict = self._judge(self.estimate(EstimatorConfig()))
        if any(c.name in CLOSURE_CHECKS for c in verdict.failed):
            self._reopen(verdict)
            return
        self._plan_second_look()  # which ends, once the looks are flown, in _close()

    # -- is the closure true? ----------------------------------------------------

    def loop_checks(self, ring_m: FloatArray) -> list[Check]:
        """The loop flown against ``ring_m``: it winds round it, is no shorter, covers it.

        The loop is the readings from its first to the one that closed it, or
        to the last once a second look flew. A look runs over part of the
        loop again and goes round a lobe the loop cut off, so the track then
        winds round some of the region twice and some once: ``winds_once`` is
        judged only without one. ``coverage`` counts the readings
        placed on the level set (:meth:`boundary_points`), within half a fit
        window (``fit_window_s`` at cruise) of the ring, and allows a stretch
        of three fit windows without one.
        """
        if self.loop_end is None:
            return [Check("closed", False, "the loop has not closed")]
        looked = any("flown_path_m" in look for look in self.second_looks)
        stop = len(self.readings) if looked else self.loop_end + 1
        window_m = self.cfg.fit_window_s * self.speed_m_s
        checks = loop_checks(
            ring_m,
            loop_m=np.array([r.xy_m for r in self.readings[self.loop_start : stop]]),
            boundary_points_m=self._placed_points(self.loop_start, stop),
            gap_limit_m=GAP_WINDOWS * window_m,
            cover_m=COVER_WINDOWS * window_m,
        )
        if looked:  # a look re-flies part of the loop and goes where it did not
            checks = [c for c in checks if c.name != "winds_once"]
        return checks

    def _judge(self, estimate: BoundaryEstimate | None) -> Verdict:
        """:func:`~companion.tracking.verify.judge_estimate` of ``estimate``; failed if None."""
        if estimate is None:
            return Verdict((Check("estimate", False, "no closed curve could be made of it"),))
        return judge_estimate(self, estimate)[1]

    def _reopen(self, verdict: Verdict) -> None:
        """A false closure: note it, and fly on round the loop (or give up after the retries).

        The vehicle was back near one of the loop's first readings, going the
        same way, but what it flew does not bound a region (``verdict`` says
        how). It follows the boundary on, and closes again only once it has
        been ``closure_away_m`` from an anchor since: the next closure is the
        next time round, with every reading so far in its estimate.
        """
        assert self.loop_end is not None
        self.last_false_verdict = verdict
        self.false_closures.append(
            {
                "reading": self.loop_end,
                "path_m": self.path_m,
                "failed": [c.name for c in verdict.failed],
                "why": verdict.describe(),
            }
        )
        self.loop_end = None
        self.first_pass = self.first_estimate = None
        self.estimate_from, self.estimate_note = "fit", ""
        self.phase = "follow"
        self._target = self._target or self._ahead(self.readings[-1])
        self._crossed_at_m = self.path_m
        self._closest_m = math.inf
        self._away = [0.0] * len(self._anchors)  # every anchor must be left again
        if len(self.false_closures) > self.cfg.closure_retries:
            self._finish(
                TrackerState.SUSPECT,
                f"the loop closed {len(self.false_closures)} times and failed its checks each "
                f"time, the last {verdict.describe()}",
            )

    def _close(self, *, last_chance: bool = False) -> None:
        """The final estimate's checks: closed if it passes, else fly on (or suspect)."""
        verdict = self._judge(self.estimate(EstimatorConfig()))
        if verdict.passed:
            self._finish(TrackerState.CLOSED, "")
            return
        self._reopen(verdict)
        if last_chance and not self.state.terminal:
            self._finish(
                TrackerState.SUSPECT,
                f"the budget ended on a loop that failed its checks: {verdict.describe()}",
            )

    def _travel_rad(self) -> float:
        """Direction of travel over the last few readings [rad]."""
        a, b = self.readings[-1 - TRAVEL_READINGS].xy_m, self.readings[-1].xy_m
        return math.atan2(b[1] - a[1], b[0] - a[0])

    def _plan_second_look(self) -> None:
        """After closing (or a second look): fly to the stretch with the widest band, or end.

        The stretch is the ``second_look_length_m`` of the estimate (fit or
        level set, whichever the crew would get now) with the widest mean
        band, anywhere on the loop, not yet looked at. It is worth a look only
        where its band is at least ``second_look_min_band_ratio`` times the
        estimate's median: a stretch that much less certain than the rest is
        where the vehicle cut across the region (a neck or a bay it could not
        turn into at cruise) rather than where the noise happened to be worse.
        The vehicle flies straight to the estimate ``second_look_lead_m``
        before the stretch, then follows the boundary from there at
        ``second_look_speed_fraction`` of cruise until it is back on the
        estimate past the stretch (:meth:`_follow`).
        """
        if self.first_pass is None:
            self.first_pass = self.banded_estimate(EstimatorConfig(), first_pass=True)
        estimate = self.estimate(EstimatorConfig())
        if not self.second_looks:
            self.first_estimate = estimate
        # the band that says where a look would buy most is the level set's, the
        # estimate a look leads to: where the loop cut something off, it runs where
        # no reading was, and its band there widens with the model's variance
        level_set = self._level_set(EstimatorConfig())
        planned_on = "level set"
        if level_set is None:
            # the model stays over beta to the grid's edge: the loop left part of the
            # region unflown. Closed along that edge, the line runs where no reading
            # was, and its band there is the widest (the crew still gets the fit)
            level_set = self._level_set(EstimatorConfig(), closed_at_edge=True)
            planned_on = PLANNED_AT_EDGE
        if level_set is not None and ring_crossings(level_set.ring_m) == 0:
            estimate = level_set
        else:
            planned_on = "fit"
        band = None if estimate is None else estimate.half_width_m()
        if estimate is None or band is None:
            self._close()
            return
        ring, half = estimate.ring_m[:-1], band[:-1]
        s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(estimate.ring_m, axis=0).T))])
        perimeter_m, s = float(s[-1]), s[:-1]
        window_m = self.cfg.second_look_length_m
        # the mean band over the window centred on each point (arc length, periodic)
        inside = _arc_apart(s[None, :], s[:, None], perimeter_m) <= window_m / 2
        windowed = (inside * half[None, :]).sum(axis=1) / inside.sum(axis=1)
        for seen in self._looked_at:
            windowed[np.hypot(*(ring - seen).T) < window_m] = -1.0
        worst = int(np.argmax(windowed))
        median = float(np.median(half))
        look: dict[str, Any] = {
            "stretch_band_before_m": float(windowed[worst]),
            "planned_on": planned_on,
        }
        if not self.second_looks:
            self.second_look = {
                "enabled": self.cfg.second_look,
                "planned_on": planned_on,
                "first_pass_band_mean_m": float(half.mean()),
                "first_pass_band_max_m": float(half.max()),
                "first_pass_band_median_m": median,
                "stretch_band_before_m": look["stretch_band_before_m"],
            }
        entry_s = s[worst] - window_m / 2 - self.cfg.second_look_lead_m
        entry = int(np.argmin(_arc_apart(s, entry_s, perimeter_m)))
        span_m = self.cfg.second_look_lead_m + window_m + self.scale * SECOND_LOOK_TAIL_M
        transit_m = math.dist(self.readings[-1].xy_m, tuple(ring[entry]))
        loop_m = self._loop_along[-1]  # the path from the loop's first reading to its last
        cap_m = max(self.cfg.second_look_max_fraction * loop_m, span_m)
        slow_m_s = self.cfg.second_look_speed_fraction * self.speed_m_s
        elapsed_s = self.readings[-1].t - self.readings[0].t
        skipped = None
        if not self.cfg.second_look or len(self.second_looks) >= self.cfg.second_look_count:
            skipped = "" if self.second_looks else "second_look is off"
        elif windowed[worst] < self.cfg.second_look_min_band_ratio * median:
            skipped = (
                f"the worst stretch's band ({windowed[worst]:.3f} m) is under "
                f"{self.cfg.second_look_min_band_ratio:g}x the estimate's median ({median:.3f} m)"
            )
        elif (
            self.path_m + transit_m + cap_m > self.cfg.max_path_m
            or elapsed_s + transit_m / self.speed_m_s + cap_m / slow_m_s > self.cfg.max_time_s
        ):
            skipped = "not within the tracker's path and time budget"
        if skipped is not None:
            if skipped and not self.second_looks:
                self.second_look["skipped"] = skipped
            self._close()
            return
        self._looked_at.append(ring[worst].copy())
        look.update(
            stretch_m=ring[inside[worst]].tolist(),
            centre_m=ring[worst].tolist(),
            transit_m=transit_m,
            first_reading=len(self.readings),  # its transit's first, as the flight's path counts
        )
        self.second_looks.append(look)
        self._look_ring = (ring, s, perimeter_m, entry, span_m, cap_m)
        self._look_start_path_m = self.path_m
        self.phase = "transit"
        self._target = PositionTarget((float(ring[entry][0]), float(ring[entry][1])), False)

    def _transit(self, m: Measurement) -> None:
        """Straight to the second look's entry; there, start following along the estimate."""
        assert self._look_ring is not None
        ring, _, _, entry, _, _ = self._look_ring
        here = ring[entry]
        if math.dist(m.xy_m, here) > self.scale * SECOND_LOOK_JOIN_M:
            self._target = PositionTarget((float(here[0]), float(here[1])), False)
            return
        ahead = ring[(entry + 2) % len(ring)]
        self.heading_rad = math.atan2(ahead[1] - here[1], ahead[0] - here[0])
        # the estimate says where the boundary runs here: the gradient points into
        # the region (left of the way on), as steep as it was along the loop; the
        # boundary points behind the vehicle are the transit's and say nothing of it
        steepness = float(np.median(np.hypot(*np.array(self.gradients[self.loop_start :]).T)))
        self._gradient = steepness * np.array(
            [-math.sin(self.heading_rad), math.cos(self.heading_rad)]
        )
        self._boundary_behind.clear()
        self.second_looks[-1]["transit_m"] = self.path_m - self._look_start_path_m  # as flown
        self._look_start_path_m = self.path_m
        self.phase = "second_look"
        self._target = self._ahead(m)

    def _second_look_done(self, m: Measurement) -> bool:
        """Back on the estimate past the stretch, or flown as far as allowed."""
        assert self._look_ring is not None
        ring, s, perimeter_m, entry, span_m, cap_m = self._look_ring
        flown_m = self.path_m - self._look_start_path_m
        distance = np.hypot(*(ring - np.asarray(m.xy_m)).T)
        nearest = int(np.argmin(distance))
        on_m = (s[nearest] - s[entry]) % perimeter_m
        rejoined = (
            distance[nearest] <= self.scale * SECOND_LOOK_REJOIN_M
            and span_m <= on_m < perimeter_m / 2 + span_m
            and flown_m >= 0.8 * span_m
        )
        return rejoined or flown_m >= cap_m

    def _end_second_look(self) -> None:
        """Note what the look flew and bought, then look again or end."""
        look = self.second_looks[-1]
        look["flown_path_m"] = self.path_m - self._look_start_path_m + look["transit_m"]
        self.second_look["flown_path_m"] = sum(x["flown_path_m"] for x in self.second_looks)
        self.second_look["looks"] = len(self.second_looks)
        final = self.estimate(EstimatorConfig())
        band = None if final is None else final.half_width_m()
        if final is not None and band is not None:
            ring, half = final.ring_m[:-1], band[:-1]
            for x in self.second_looks:
                stretch = np.asarray(x["stretch_m"])
                nearest = np.argmin(np.sum((stretch[:, None] - ring[None]) ** 2, axis=2), axis=1)
                x["stretch_band_after_m"] = float(half[nearest].mean())
            self.second_look["stretch_band_after_m"] = self.second_looks[0]["stretch_band_after_m"]
            self.second_look["final_band_mean_m"] = float(half.mean())
        self.second_look["stretches"] = [
            {k: v for k, v in x.items() if k != "stretch_m"} for x in self.second_looks
        ]
        self.phase = "follow"  # between looks
        self._plan_second_look()

    # -- status ----------------------------------------------------------------

    def _finish(self, state: TrackerState, message: str) -> None:
        self.state = state
        self.phase = "done"
        self.message = message
        self._target = None

    def _status(self) -> TrackerStatus:
        return TrackerStatus(
            state=self.state,
            target=self._target,
            beta=self.beta,
            reference_m=self.reference_m,
            swept_fraction=self.swept_fraction,
            delta_theta_rad=self._last_turn_rad,
            samples=len(self.readings),
            message=self.message,
        )
