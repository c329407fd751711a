"""Offline simulation: the tracking core flown against the field emulator in-process.

Two kinds of motion, one per tracker mode:

- ``step``: point to point. The vehicle goes straight to each target at cruise
  speed, dwells, and reads the field there (the paper's experiments,
  ``benchmarks/paper_table1.py``, are made of these).
- ``continuous``: the vehicle is the fake autopilot's point mass
  (:mod:`fakeautopilot.dynamics`, speed capped at the cruise speed and the
  airframe's ``sim.vehicle`` limits, acceleration limited) chasing the
  tracker's latest target; the sensor reads at ``sensor.rate_hz`` with
  jittered timestamps and the odd dropped reading, each reading placed where
  the vehicle was when it was taken, and every one fed to the tracker.

No MAVLink, no clock: the same seed gives the same flight. This is what
``companion simulate`` runs.

This module and the CLI are the only places in ``companion`` that import the
simulator (its field, ``fakeautopilot.field``, and here its point-mass
dynamics, ``fakeautopilot.dynamics``): a real flight never does.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from matplotlib.path import Path as PolygonPath
from numpy.typing import ArrayLike, NDArray

from companion.config import FieldTooLargeError, MissionConfig, MissionFile
from companion.estimation import region_measures, signed_area
from companion.evaluation import (
    hausdorff_m,
    highest_reading,
    mean_distance_m,
    path_length_m,
    resample_polyline,
)
from companion.tracking.base import PartialBoundary, Tracker, make_tracker, visible_ring
from companion.tracking.records import Measurement, PositionTarget, TrackerState, TrackerStatus
from companion.tracking.verify import judged_estimate, outcome_label
from fakeautopilot.dynamics import Kinematics, MotionLimits, PositionCommand, advance
from fakeautopilot.field import AerialField, RadiationField, build_field
from fakeautopilot.sensor import IntegratingField, RateCounter

__all__ = [
    "FieldLike",
    "SensorTiming",
    "SimulationResult",
    "band_coverage",
    "map_grid",
    "mission_field",
    "random_starts",
    "score_against_truth",
    "simulate",
    "truth_rings",
]

FloatArray = NDArray[np.float64]


class FieldLike(Protocol):
    """Anything that can be read like the sensor."""

    def reading(self, xy_m: Any, rng: np.random.Generator) -> float: ...


@dataclass
class SimulationResult:
    """One simulated mission: what was flown, what was read, what was estimated."""

    method: str
    estimator: str
    status: TrackerStatus
    path: list[tuple[float, float, float]]  # every visited (x, y, reading), in order
    explored_m: FloatArray  # the points the estimator fits (N, 2): Tracker.boundary_points()
    estimate_m: FloatArray | None  # closed ring, None if the loop never closed
    reference_m: tuple[float, float] | None
    beta: float | None
    delta_theta: list[tuple[float, float]]  # (t [s], delta_theta [rad]) per tracking step
    flight_time_s: float
    truth_m: FloatArray | None = None
    metrics: dict[str, float] = field(default_factory=dict)
    flown_length_m: float | None = None  # continuous mode: the vehicle's own path [m]
    inner_m: FloatArray | None = None  # the estimate's uncertainty band, where it has one
    outer_m: FloatArray | None = None
    first_pass_m: FloatArray | None = None  # contour: the estimate before the second look
    partial: PartialBoundary | None = None  # no estimate: the stretch of boundary followed
    visible_m: FloatArray | None = None  # at field scale: the line seen, beside the ground's
    extra: dict[str, Any] = field(default_factory=dict)  # band and second-look detail
    quality: dict[str, Any] | None = None  # the boundary's checks (verify.quality_record)

    def summary(self) -> dict[str, Any]:
        """The ``summary.json`` record."""
        return {
            "method": self.method,
            "estimator": self.estimator,
            "outcome": outcome_label(
                self.status.state, self.quality, closed_boundary=self.estimate_m is not None
            ),
            "quality": self.quality,
            "status": self.status.state.value,
            "message": self.status.message,
            "beta": self.beta,
            "reference_m": list(self.reference_m) if self.reference_m else None,
            "samples": len(self.path),
            # step trackers: their samples on the boundary; the contour follower:
            # its loop's readings placed on the level set (more than it took)
            "boundary_points": len(self.explored_m),
            "path_length_m": self.path_length_m,
            "tracked_path_length_m": self.path_length_m,  # offline the whole flight tracks
            "flight_time_s": self.flight_time_s,
            "highest_reading": highest_reading(self.path),
            **(
                {}
                if self.estimate_m is None
                else region_measures(self.estimate_m, self.inner_m, self.outer_m)
            ),
            **self.metrics,
            **self.extra,
        }

    @property
    def path_length_m(self) -> float:
        """Flown path [m]: the vehicle's own (continuous) or target to target (step)."""
        if self.flown_length_m is not None:
            return self.flown_length_m
        return path_length_m([(x, y) for x, y, _ in self.path])


@dataclass(frozen=True)
class SensorTiming:
    """How the simulated sensor's readings arrive in continuous mode.

    Attributes
    ----------
    jitter_fraction
        Each interval is the period times 1 + U(-j, j).
    drop_probability
        Chance that a reading is lost (never reaches the tracker).
    physics_step_s
        Integration step of the vehicle [s].
    command_delay_s
        How long after a reading the tracker's answer takes effect [s]: the
        link's latency, which through MAVLink is the telemetry's and the
        setpoint's way (0: at once, as in the paper's simulation).
    """

    jitter_fraction: float = 0.1
    drop_probability: float = 0.02
    physics_step_s: float = 0.02
    command_delay_s: float = 0.0


def simulate(
    mission: MissionFile,
    *,
    field_model: FieldLike | None = None,
    rng: np.random.Generator | None = None,
    score: bool = True,
    timing: SensorTiming | None = None,
    tracker: Tracker | None = None,
) -> SimulationResult:
    """Fly ``mission`` offline and score it against the ground truth.

    Parameters
    ----------
    mission
        The mission file (its ``sim.field`` builds the field unless one is given).
    field_model
        A field to read instead of the mission's (tests use analytic ones).
    rng
        Generator for the sensor noise; seeded from the field's seed if None.
    score
        Compare with the ground truth when the field is a :class:`RadiationField`.
    timing
        Continuous mode: the sensor's jitter and drops (:class:`SensorTiming`).
    tracker
        The tracker to fly, fresh; the mission's (``make_tracker``) if None.
        Benchmarks pass instrumented ones and read them afterwards.
    """
    m = mission.mission
    the_field: FieldLike = field_model or mission_field(mission)
    rng = rng or np.random.default_rng(mission.sim.field.seed + 1)
    tracker = tracker or make_tracker(mission)
    if tracker.mode == "continuous":
        result = _fly_continuous(mission, tracker, the_field, rng, timing or SensorTiming())
    else:
        result = _fly_steps(mission, tracker, the_field, rng)
    if m.tracker.method == "contour":
        result.extra["steering"] = m.tracker.contour.steering
    if score and isinstance(the_field, RadiationField | AerialField) and tracker.beta is not None:
        score_against_truth(result, the_field, m.start_m, ground=mission.mission.threshold)
    return result


def _fly_steps(
    mission: MissionFile, tracker: Tracker, the_field: FieldLike, rng: np.random.Generator
) -> SimulationResult:
    """Step mode: straight to each target at cruise speed, dwell, read (unchanged since Table 1)."""
    m = mission.mission
    status = tracker.start()
    position = m.start_m
    t = 0.0
    path: list[tuple[float, float, float]] = []
    while status.target is not None:
        target = status.target.xy_m
        t += math.dist(position, target) / m.cruise_speed_m_s + m.sample_dwell_s
        position = target
        if isinstance(the_field, IntegratingField):  # held still for the dwell
            period_s = max(m.sample_dwell_s, 1.0 / mission.sensor.rate_hz)
            rate = the_field.rate_cps(np.asarray(position), m.altitude_m)
            value = the_field.counts_cps(rate, period_s, rng)
        else:
            value = the_field.reading(np.asarray(position), rng)
        path.append((position[0], position[1], value))
        status = tracker.step(Measurement(t, position, value))
    explored = tracker.boundary_points()
    found, quality, partial = judged_estimate(tracker, tracker.estimate(m.estimator))
    estimate = None if found is None else found.ring_m
    return SimulationResult(
        method=m.tracker.method,
        estimator=m.estimator.method,
        status=status,
        path=path,
        explored_m=explored,
        estimate_m=estimate,
        reference_m=tracker.reference_m,
        beta=tracker.beta,
        delta_theta=[(p.t, p.delta_theta_rad) for p in getattr(tracker, "explored", [])],
        flight_time_s=t,
        partial=partial,
        quality=quality,
    )


def _command(target: PositionTarget, m: MissionConfig) -> PositionCommand:
    """The fake airframe's command for the tracker's ``target``, at its speed or cruise."""
    tx, ty = target.xy_m
    speed_m_s = m.cruise_speed_m_s
    if target.speed_m_s is not None:
        speed_m_s = min(speed_m_s, target.speed_m_s)
    return PositionCommand((ty, tx, -m.altitude_m), speed_limit_m_s=speed_m_s)


_RATE_SAMPLES = 10  # an integrating detector's rate is sampled this often a reading


def _fly_continuous(
    mission: MissionFile,
    tracker: Tracker,
    the_field: FieldLike,
    rng: np.random.Generator,
    timing: SensorTiming,
) -> SimulationResult:
    """Continuous mode: a point mass chases the target; every reading is fed as it comes."""
    m = mission.mission
    vehicle = mission.sim.vehicle
    limits = MotionLimits(
        speed_horizontal_m_s=min(m.cruise_speed_m_s, vehicle.max_speed_horizontal_m_s),
        speed_up_m_s=vehicle.max_speed_up_m_s,
        speed_down_m_s=vehicle.max_speed_down_m_s,
        accel_horizontal_m_s2=vehicle.max_accel_horizontal_m_s2,
        accel_vertical_m_s2=vehicle.max_accel_vertical_m_s2,
    )
    period_s = 1.0 / mission.sensor.rate_hz
    timing_rng = np.random.default_rng(mission.sim.field.seed + 7)
    x0, y0 = m.start_m
    state = Kinematics.at_rest((y0, x0, -m.altitude_m))  # NED: north = y, east = x
    status = tracker.start()
    t = 0.0
    flown_m = 0.0
    path: list[tuple[float, float, float]] = []
    turns: list[tuple[float, float]] = []
    flying = status.target  # the answer the vehicle flies by (later, with a delay)
    pending: deque[tuple[float, PositionTarget]] = deque()  # answers not yet in effect
    counter = RateCounter(the_field) if isinstance(the_field, IntegratingField) else None

    def count(t: float) -> None:
        if counter is not None:
            north, east, down = state.position_ned_m
            counter.add((east, north), -down, t)

    count(0.0)
    while status.target is not None and t < m.time_budget_s:
        interval_s = period_s * (1.0 + timing_rng.uniform(-1.0, 1.0) * timing.jitter_fraction)
        before = state.position_ned_m
        start_s, end_s = t, t + interval_s
        # an integrating detector counts along the way: its rate is sampled this often
        marks = deque(start_s + interval_s * np.arange(1, _RATE_SAMPLES) / _RATE_SAMPLES)
        while t < end_s - 1e-9:  # fly to the reading, switching targets as they take effect
            while pending and pending[0][0] <= t + 1e-9:
                flying = pending.popleft()[1]
            until_s = min(end_s, pending[0][0]) if pending else end_s
            if counter is not None and marks:
                until_s = min(until_s, marks[0])
            assert flying is not None
            state = advance(state, _command(flying, m), limits, until_s - t, timing.physics_step_s)
            t = until_s
            while marks and marks[0] <= t + 1e-9:
                marks.popleft()
                count(t)
        flown_m += math.hypot(
            state.position_ned_m[0] - before[0], state.position_ned_m[1] - before[1]
        )
        count(t)
        if path and timing_rng.uniform() < timing.drop_probability:
            if counter is not None:
                counter.reading(interval_s, rng)  # counted, and lost
            continue  # the reading was lost: the vehicle flew on, the tracker saw nothing
        north, east, _ = state.position_ned_m
        if counter is not None:
            value = counter.reading(interval_s, rng)
        else:
            value = the_field.reading(np.array([east, north]), rng)
        path.append((east, north, value))
        status = tracker.step(Measurement(t, (east, north), value))
        turns.append((t, status.delta_theta_rad))
        if status.target is not None:
            if timing.command_delay_s > 0:
                pending.append((t + timing.command_delay_s, status.target))
            else:
                flying = status.target
    if status.target is not None:
        status = TrackerStatus(
            state=TrackerState.BUDGET_EXHAUSTED,
            target=None,
            beta=status.beta,
            reference_m=status.reference_m,
            swept_fraction=status.swept_fraction,
            delta_theta_rad=status.delta_theta_rad,
            samples=status.samples,
            message=f"mission.time_budget_s ({m.time_budget_s:g} s) ran out",
        )
    found, quality, partial = judged_estimate(
        tracker, tracker.estimate(m.estimator) if status.state is TrackerState.CLOSED else None
    )
    result = SimulationResult(
        method=m.tracker.method,
        estimator=m.estimator.method,
        status=status,
        path=path,
        explored_m=tracker.boundary_points(),
        estimate_m=None if found is None else found.ring_m,
        reference_m=tracker.reference_m,
        beta=tracker.beta,
        delta_theta=turns,
        flight_time_s=t,
        flown_length_m=flown_m,
        inner_m=None if found is None else found.inner_m,
        outer_m=None if found is None else found.outer_m,
        partial=partial,
        quality=quality,
        visible_m=None if found is None else visible_ring(tracker),
    )
    first_pass = getattr(tracker, "first_estimate", None)
    if first_pass is not None:
        result.first_pass_m = first_pass.ring_m
    estimate_from = getattr(tracker, "estimate_from", None)
    if found is not None and estimate_from is not None:
        result.extra["estimate_from"] = estimate_from
    note = getattr(tracker, "estimate_note", "")  # why, where it made no estimate too
    if note:
        result.extra["estimate_note"] = note
    second_look = getattr(tracker, "second_look", None)
    if second_look:
        result.extra["second_look"] = dict(second_look)
    survey = getattr(tracker, "ground_survey", None)
    if survey:
        result.extra["ground_survey"] = dict(survey)
    if getattr(tracker, "fence", None) is not None:
        result.extra["targets_planned_at_fence"] = tracker.fence_planned  # type: ignore[attr-defined]
    width = None if found is None else found.half_width_m()
    if width is not None:
        result.extra["band_half_width_mean_m"] = float(width.mean())
        result.extra["band_half_width_max_m"] = float(width.max())
    return result


def score_against_truth(
    result: SimulationResult,
    the_field: RadiationField | AerialField,
    start_m: tuple[float, float],
    *,
    ground: object = None,
) -> None:
    """Fill ``result.truth_m`` and its metrics (Hausdorff, mean distance, perimeter ratio).

    With ``ground`` a dose-rate threshold (``mission.threshold`` as
    ``{value, units}``) the truth is the map's own isoline at that dose rate:
    the score says how far the drawn boundary is from the one on the ground,
    the detector's footprint included. The isoline the detector sees from
    the flight height (the reading's level set at ``beta``) is scored apart,
    as ``hausdorff_visible_m``. Otherwise the truth is that level set.
    """
    assert result.beta is not None
    rings = truth_rings(the_field, result.beta, start_m, ground)
    if rings is None:
        return
    truth, visible = rings
    result.truth_m = truth
    perimeter = path_length_m(truth)
    result.metrics["true_perimeter_m"] = perimeter
    result.metrics["true_area_m2"] = abs(signed_area(truth))
    result.metrics["perimeter_ratio"] = result.path_length_m / perimeter
    if result.estimate_m is not None:
        result.metrics["hausdorff_m"] = hausdorff_m(result.estimate_m, truth)
        result.metrics["mean_distance_m"] = mean_distance_m(result.estimate_m, truth)
        if visible is not truth:
            result.metrics["hausdorff_visible_m"] = hausdorff_m(result.estimate_m, visible)
            result.metrics["visible_to_ground_hausdorff_m"] = hausdorff_m(visible, truth)
    if result.inner_m is not None and result.outer_m is not None:
        result.metrics["band_coverage"] = band_coverage(truth, result.inner_m, result.outer_m)
    if result.first_pass_m is not None and "second_look" in result.extra:
        look = result.extra["second_look"]
        look["hausdorff_first_pass_m"] = hausdorff_m(result.first_pass_m, truth)
        look["mean_distance_first_pass_m"] = mean_distance_m(result.first_pass_m, truth)


def mission_field(mission: MissionFile) -> RadiationField | AerialField:
    """The simulated field of a mission, read from its altitude (``fakeautopilot.field``)."""
    return build_field(mission, altitude_m=mission.mission.altitude_m)


def map_grid(
    the_field: RadiationField | AerialField,
) -> tuple[tuple[FloatArray, FloatArray, FloatArray], str]:
    """The map to draw under a flight, and what it is.

    An aerial field's is its ground map, the dose rate 1 m above ground in
    uSv/h, on which the crew's threshold is one isoline; a disk field's is
    its expected reading.
    """
    xs, ys, z = the_field.grid()
    if isinstance(the_field, AerialField):
        xx, yy = np.meshgrid(xs, ys)
        dose = the_field.ground_dose(np.stack([xx, yy], axis=-1))
        return (xs, ys, np.asarray(dose, dtype=np.float64)), "the map: uSv/h at 1 m"
    return (xs, ys, z), "expected reading"


def truth_rings(
    the_field: RadiationField | AerialField,
    beta: float,
    start_m: tuple[float, float],
    threshold: object = None,
) -> tuple[FloatArray, FloatArray] | None:
    """(the truth, the isoline the detector sees) of the boundary through ``start_m``.

    The second is the expected reading's level set at ``beta``; the first is
    the same, or, for a dose-rate ``threshold``, the ground map's isoline at
    that dose rate. None if either has no closed ring there. A field too
    large to compute raises (``FieldTooLargeError`` names the key).
    """
    try:
        visible = the_field.truth_boundary(beta, near_m=start_m)
        uSv_h = getattr(threshold, "uSv_h", None)
        if uSv_h is None:
            return visible, visible
        return the_field.ground_boundary(uSv_h, near_m=start_m), visible
    except FieldTooLargeError:
        raise
    except ValueError:
        return None


def band_coverage(truth_m: ArrayLike, inner_m: ArrayLike, outer_m: ArrayLike) -> float:
    """Fraction of the true boundary's points inside the band (outside inner, inside outer)."""
    pts = resample_polyline(truth_m, 0.02)
    outside_inner = ~PolygonPath(np.asarray(inner_m)).contains_points(pts)
    inside_outer = PolygonPath(np.asarray(outer_m)).contains_points(pts)
    return float(np.mean(outside_inner & inside_outer))


def random_starts(
    the_field: RadiationField,
    count: int,
    rng: np.random.Generator,
    *,
    level_range: tuple[float, float] = (0.3, 0.6),
) -> list[tuple[float, float]]:
    """Random start positions x0 for the paper's experiments ("defined randomly").

    Each start lies on a ray from the field's peak in a uniformly random
    direction, where the expected reading falls to a uniformly random
    fraction of the peak in ``level_range``: so beta = z(x0) always defines a
    closed boundary of useful size around the peak.
    """
    peak = the_field.peak_m()
    top = float(the_field.expected(peak))
    starts = []
    for _ in range(count):
        direction = rng.uniform(0.0, 2.0 * math.pi)
        level = rng.uniform(*level_range) * top
        unit = np.array([math.cos(direction), math.sin(direction)])
        inside, outside = 0.0, 20.0
        for _ in range(50):  # bisection on the ray for E[z] = level
            mid = 0.5 * (inside + outside)
            if float(the_field.expected(peak + mid * unit)) > level:
                inside = mid
            else:
                outside = mid
        x, y = peak + inside * unit
        starts.append((float(x), float(y)))
    return starts
