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

The estimate (:mod:`companion.tracking.contour_boundary`) places seeds along
the path on the level set ``ln beta`` of a field model of every reading, and
fits a closed Fourier curve to the placed points, with a pointwise
uncertainty band; the pieces are in :mod:`companion.tracking.contour_estimate`.
A fit that crosses itself gives way to the field model's level set.

Once closed, where the budget allows, the vehicle flies second looks
(:mod:`companion.tracking.contour_looks`): back to the stretch of boundary
whose band is widest, where the loop may have cut across a neck, a bay or a
saddle, at a fraction of cruise speed, and the estimate is made again with
those readings too. This module is the flight itself: the probe, the climb
to beta, the guidance law along the boundary, the closure and its verdict.

>>> import math
>>> from companion.config import ContourConfig
>>> tracker = ContourTracker(ContourConfig(), start_m=(2.0, 0.0))
>>> tracker.start().target.measure
False
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from companion.config import ContourConfig, EstimatorConfig
from companion.tracking.base import BoundaryEstimate
from companion.tracking.contour_estimate import COUNT_FLOOR, MIN_GRADIENT_PER_M, BandedFit
from companion.tracking.contour_ground import GroundSurveys
from companion.tracking.contour_local import LocalBoundary, fit_local_plane
from companion.tracking.contour_looks import PLANNED_AT_EDGE, SECOND_LOOK_TAIL_M
from companion.tracking.contour_search import Search, search_end
from companion.tracking.fence_plan import Fence, at_fence, planned_target
from companion.tracking.ground import GroundView
from companion.tracking.records import (
    NO_LEVEL_AT_START,
    Measurement,
    PositionTarget,
    TrackerState,
    TrackerStatus,
)
from companion.tracking.verify import Verdict

__all__ = [
    "PLANNED_AT_EDGE",
    "SECOND_LOOK_TAIL_M",
    "ContourTracker",
    "LocalBoundary",
    "fit_local_plane",
]

FloatArray = NDArray[np.float64]
TWO_PI = 2.0 * math.pi
PRIOR_LENGTH_M = 0.1  # the gradient prior weighs as much as the window's readings at 0.1 m
PROBE_LEAD_RAD = 2.0  # the probe target leads the vehicle round the circle by this angle
PROBE_SPREAD_M = 0.06  # the probe ends once the readings spread this far in both directions
ANCHOR_READINGS = 1  # the closure anchors begin this many readings into the loop ...
ANCHOR_FRACTION = 0.25  # ... and run to this fraction of the loop's path so far
TRAVEL_READINGS = 3  # the direction of travel is taken over this many readings
CLOSURE_ALIGN_RAD = 1.2  # closing, the heading is within this of the loop's first heading
TANGENT_RIDGE = 0.05  # the boundary points' quadratic: ridge on its curvature term [m^4]
TANGENT_MIN_SPAN = 0.3  # ... fitted once the points span this fraction of the window
# a closure whose loop is shorter than its estimate did not go round it: fly on at once.
# The other checks (a fit that crosses itself, a loop that does not wind round its
# estimate, a stretch with no reading) fail too where the loop cut a lobe off, which
# is what a second look mends, so they are judged on the final estimate (_close)
CLOSURE_CHECKS = ("path_covers_perimeter",)
AT_COUNT_FLOOR = (
    f"beta = {{beta:g}} is at or under {COUNT_FLOOR:g} count, where the field model of ln "
    f"counts floors every reading: no boundary to follow there; give mission.threshold over "
    f"{COUNT_FLOOR:g}"
)


def _wrap_pi(angle: float) -> float:
    return (angle + math.pi) % TWO_PI - math.pi


def _tangent_of(gradient: FloatArray) -> float:
    """The level set's direction, region on the left: the gradient turned by -90 deg [rad]."""
    return math.atan2(-float(gradient[0]), float(gradient[1]))


class ContourTracker(GroundSurveys):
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
    counts_per_unit
        The counts one unit of reading stands for (the sensor's period, for a
        reading in cps: :attr:`~companion.config.SensorConfig.counts_per_unit`):
        the field model's noise.
    ground
        At field scale (a dose-rate threshold through a calibrated detector):
        the ground's view, for the ground survey and the ground's line
        (:mod:`companion.tracking.contour_ground`); None hands over the loop's.
    fence
        The geofence (``mission.geofence``): the look-ahead is planned inside
        it, and a search along the gradient ends at it (``fence_plan``).
    """

    def __init__(
        self,
        cfg: ContourConfig,
        *,
        start_m: tuple[float, float],
        beta: float | None = None,
        speed_m_s: float = 1.0,
        scale: float = 1.0,
        counts_per_unit: float = 1.0,
        ground: GroundView | None = None,
        fence: Fence | None = None,
    ) -> None:
        self.mode: Literal["step", "continuous"] = "continuous"
        self.fence = fence  # the look-ahead is planned inside it (fence_plan)
        self.fence_planned = 0  # look-ahead targets the fence moved
        self._seek_turn_rad = 0.0  # the search's heading turned, net
        self.cfg = cfg
        self.speed_m_s = speed_m_s
        self.scale = scale
        self.counts_per_unit = counts_per_unit
        self.start_m = start_m
        self.beta = beta
        self._beta_from_start = beta is None
        self.reference_m: tuple[float, float] | None = None
        self.state = TrackerState.ACQUIRING
        # probe -> (seek) -> follow -> (second_look) -> (ground_survey) -> done
        self.phase = "probe"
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
        self._look_band: FloatArray | None = None  # the band of the estimate it steers by
        self._init_boundary()  # the estimate's state (LoopBoundary)
        self._init_ground(ground)  # the ground survey's (GroundSurveys)
        self.false_closures: list[dict[str, Any]] = []  # closures that failed them, in order
        self.last_false_verdict: Verdict | None = None  # the last of them's checks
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
        # closure: per anchor its reading, where it is, the way on from it and how far
        # the vehicle has been from it since (arrays: every step reads them all); per
        # loop reading, the path to it, the way on from it and (as anchors need it) where
        self._anchor_reading: list[int] = []
        self._anchor_xy: FloatArray = np.zeros((0, 2))
        self._anchor_way: FloatArray = np.zeros(0)
        self._away: FloatArray = np.zeros(0)
        self._loop_xy: FloatArray = np.zeros((0, 2))
        # (path [m], point) of the boundary behind, for tangent_window_m
        self._boundary_behind: deque[tuple[float, FloatArray]] = deque()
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
        elif self.phase == "ground_survey":
            self._fly_survey(m)
        elif self.phase == "seek":
            self._seek(m, value, gradient, dt)
        else:
            self._follow(m, value, gradient, dt)
        if not self.state.terminal:
            elapsed_s = m.t - self.readings[0].t
            over = self.path_m > self.cfg.max_path_m or elapsed_s > self.cfg.max_time_s
            if over and self.phase == "ground_survey":
                self._end_survey_early()
            elif over and self.loop_end is not None:  # closed: a second look ends here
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

    # -- the local field model -------------------------------------------------

    def _local_model(self, m: Measurement) -> tuple[float, FloatArray]:
        """Value and gradient at ``m.xy_m`` from the readings of the last ``fit_window_s``."""
        first = len(self.readings)  # the window is a time, whatever the sensor's rate
        while first > 0 and m.t - self.readings[first - 1].t <= self.cfg.fit_window_s:
            first -= 1
        window = self.readings[first:]
        here = np.asarray(m.xy_m)
        offsets = np.array([r.xy_m for r in window]) - here
        values = np.log(np.maximum([r.value for r in window], COUNT_FLOOR))
        # newer readings weigh more: a linear ramp over the window
        weights = 1.0 - np.array([m.t - r.t for r in window]) / (1.5 * self.cfg.fit_window_s)
        prior = float(weights.sum()) * (self.scale * PRIOR_LENGTH_M) ** 2
        if self.phase == "probe":
            prior *= 1e-3  # nothing is known yet: let the probe's readings speak
        return fit_local_plane(offsets, values, weights, self._gradient, prior)

    # -- phases -----------------------------------------------------------------

    def _ahead(self, m: Measurement) -> PositionTarget:
        speed_m_s = None
        if self.phase == "second_look":
            speed_m_s = self.cfg.second_look_speed_fraction * self.speed_m_s
        xy, moved = planned_target(
            self.fence,
            m.xy_m,
            self.heading_rad,
            self.cfg.lookahead_m,
            steer=self.phase != "seek",  # a search climbs the gradient, or stops at the fence
            prefer=self._last_turn_rad,
        )
        self.fence_planned += moved
        return PositionTarget(xy, measure=False, speed_m_s=speed_m_s)

    def _turn_towards(self, desired_rad: float, dt: float) -> None:
        limit = self.cfg.max_turn_rate_rad_s * dt
        turn = min(max(_wrap_pi(desired_rad - self.heading_rad), -limit), limit)
        self.heading_rad += turn
        self._last_turn_rad = turn
        if self.phase in ("follow", "second_look"):
            self.turn_rad += turn
        elif self.phase == "seek":
            self._seek_turn_rad += turn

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
        self._turn_towards(
            math.atan2(self._seek_sign * gradient[1], self._seek_sign * gradient[0]), dt
        )
        self._target = self._ahead(m)
        why = search_end(
            Search(
                self.beta,
                self.path_m - self._seek_start_path_m,
                self.cfg.search_max_m,
                m.t - self._seek_start_t,
                self.speed_m_s,
                self._seek_turn_rad,
                self.fence is not None
                and at_fence(m.xy_m, self._target.xy_m, self.cfg.lookahead_m),
            )
        )
        if why is not None:
            self._finish(TrackerState.NO_REGION, why)

    def _begin_loop(self, m: Measurement, gradient: FloatArray) -> None:
        self.phase = "follow"
        self.loop_start = len(self.readings) - 1
        self._crossed_at_m = self.path_m
        self._next_anchor = self.loop_start + ANCHOR_READINGS
        self._loop_start_path_m = self.path_m
        self._loop_along = [0.0]
        self._loop_xy = np.zeros((0, 2))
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

        Each point weighs as the counts behind its reading (``counts_per_unit``:
        a reading in cps at 4 Hz is a quarter of a second's counts), so the
        ridge holds the same sway over a window read at any rate: read four
        times as often, the window has four times the points, each as noisy as
        a quarter of the counts make it.
        """
        window_m = self.cfg.tangent_window_m
        if window_m <= 0:
            return None
        plane_rad = _tangent_of(unit)
        q = np.asarray(m.xy_m) - cross_track_m * unit
        behind = self._boundary_behind
        behind.append((self.path_m, q))
        while self.path_m - behind[0][0] > window_m:  # the window is a length, at any rate
            behind.popleft()
        recent = [b for _, b in behind]
        tau = np.array([math.cos(plane_rad), math.sin(plane_rad)])
        offsets = np.array(recent) - q
        x, y = offsets @ tau, offsets @ np.array([-tau[1], tau[0]])
        if len(recent) < 4 or float(np.ptp(x)) < TANGENT_MIN_SPAN * window_m:
            return None
        design = np.c_[np.ones_like(x), x, x * x]
        ridge = TANGENT_RIDGE * self.scale**4  # the x^2 column grows as s^2, its normal as s^4
        weight = self.counts_per_unit
        normal = weight * (design.T @ design) + np.diag([1e-9, 1e-9, ridge])
        rhs = weight * (design.T @ y)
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
        new: list[int] = []
        while self._next_anchor - self.loop_start - ANCHOR_READINGS < len(self._loop_travel):
            anchor = self._next_anchor
            if self._loop_along[anchor - self.loop_start] > ANCHOR_FRACTION * along_now:
                break
            new.append(anchor)
            self._next_anchor += 1
        self._loop_along.append(along_now)
        if new:
            self._add_anchors(new)
        if not self._anchor_reading:
            return
        distances = np.hypot(*(self._anchor_xy - np.asarray(m.xy_m)).T)
        self._away = away = np.maximum(self._away, distances)
        travel = self._travel_rad()
        turned = np.abs((travel - self._anchor_way + math.pi) % TWO_PI - math.pi)
        near = (
            (distances <= self.cfg.closure_radius_m)
            & (turned <= CLOSURE_ALIGN_RAD)
            & (away >= self.cfg.closure_away_m)
        )
        if not near.any():
            self._closest_m = math.inf
            return
        k = int(np.argmin(np.where(near, distances, np.inf)))
        if distances[k] < self._closest_m:
            self._closest_m = float(distances[k])  # still closing in: wait for the closest approach
            self._closing_anchor = self._anchor_reading[k]
            return
        self.loop_end = len(self.readings) - 1
        self.anchor_index = self._closing_anchor
        verdict = self._judge(self.estimate(EstimatorConfig()))
        if any(c.name in CLOSURE_CHECKS for c in verdict.failed):
            self._reopen(verdict)
            return
        # which ends, once the looks are flown, in _close()
        self._plan_second_look(passed=verdict.passed)

    # -- is the closure true? ----------------------------------------------------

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
        self._away = np.zeros(len(self._anchor_reading))  # every anchor must be left again
        if len(self.false_closures) > self.cfg.closure_retries:
            self._finish(
                TrackerState.SUSPECT,
                f"the loop closed {len(self.false_closures)} times and failed its checks each "
                f"time, the last {verdict.describe()}",
            )

    def _close(self, *, last_chance: bool = False) -> None:
        """The final estimate's checks: closed if it passes, else fly on (or suspect).

        A loop whose checks passed at closure and failed after its second
        looks (their readings made no simple curve, or one the loop does not
        cover) keeps its own estimate: a look is flown to mend a loop, and
        the looks' readings are dropped where they spoil one.
        """
        verdict = self._judge(self.estimate(EstimatorConfig()))
        if not verdict.passed and self._looks_counted() and self.first_estimate is not None:
            self.looks_dropped = (
                f"the second looks' readings were left out: with them, {verdict.describe()}"
            )
            mine = self._judge(self.estimate(EstimatorConfig()))
            if mine.passed:
                self.second_look["dropped"] = self.looks_dropped
                self._closed()
                return
            self.looks_dropped = ""
        if verdict.passed:
            self._closed()
            return
        self._reopen(verdict)
        if last_chance and not self.state.terminal:
            self._finish(
                TrackerState.SUSPECT,
                f"the budget ended on a loop that failed its checks: {verdict.describe()}",
            )

    def _add_anchors(self, readings: list[int]) -> None:
        """The loop's readings ``readings`` become anchors, each with how far the vehicle
        has been from it since it was there."""
        have = len(self._loop_xy)
        fresh = [r.xy_m for r in self.readings[self.loop_start + have :]]
        if fresh:  # the loop's positions, each turned into an array once
            self._loop_xy = np.vstack([self._loop_xy, np.asarray(fresh, dtype=np.float64)])
        first = readings[0] - self.loop_start
        where = self._loop_xy[first : first + len(readings)]
        away = [
            float(np.max(np.hypot(*(self._loop_xy[i - self.loop_start :] - xy).T)))
            for i, xy in zip(readings, where, strict=True)
        ]
        ways = [self._loop_travel[i - self.loop_start - ANCHOR_READINGS] for i in readings]
        self._anchor_reading += readings
        self._anchor_xy = np.vstack([self._anchor_xy, where])
        self._anchor_way = np.append(self._anchor_way, ways)
        self._away = np.append(self._away, away)

    def _travel_rad(self) -> float:
        """Direction of travel over the last few readings [rad]."""
        a, b = self.readings[-1 - TRAVEL_READINGS].xy_m, self.readings[-1].xy_m
        return math.atan2(b[1] - a[1], b[0] - a[0])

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
