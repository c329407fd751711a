"""Offline simulation: the tracking core flown against the field emulator in-process.

Motion is point to point: the vehicle goes straight to each target at cruise
speed, dwells, and reads the field there. No MAVLink, no clock: the same
seed gives the same flight. This is what ``companion simulate`` runs and what
the paper's experiments (``benchmarks/paper_table1.py``) are made of.

This module and the CLI are the only places in ``companion`` that import the
simulator's field (``fakeautopilot.field``): a real flight never does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from companion.config import MissionFile
from companion.evaluation import hausdorff_m, mean_distance_m, path_length_m
from companion.tracking.base import make_tracker
from companion.tracking.records import Measurement, TrackerStatus
from fakeautopilot.field import RadiationField

__all__ = [
    "FieldLike",
    "SimulationResult",
    "random_starts",
    "score_against_truth",
    "simulate",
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
    explored_m: FloatArray  # tracking samples (N, 2)
    estimate_m: FloatArray | None  # closed ring, None if the loop never closed
    reference_m: tuple[float, float] | None
    beta: float | None
    delta_theta: list[tuple[float, float]]  # (t [s], delta_theta [rad]) per tracking step
    flight_time_s: float
    truth_m: FloatArray | None = None
    metrics: dict[str, float] = field(default_factory=dict)

    def summary(self) -> dict[str, Any]:
        """The ``summary.json`` record."""
        return {
            "method": self.method,
            "estimator": self.estimator,
            "status": self.status.state.value,
            "message": self.status.message,
            "beta": self.beta,
            "reference_m": list(self.reference_m) if self.reference_m else None,
            "samples": len(self.path),
            "tracking_samples": len(self.explored_m),
            "path_length_m": path_length_m([(x, y) for x, y, _ in self.path]),
            "flight_time_s": self.flight_time_s,
            **self.metrics,
        }


def simulate(
    mission: MissionFile,
    *,
    field_model: FieldLike | None = None,
    rng: np.random.Generator | None = None,
    score: bool = True,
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
    """
    m = mission.mission
    the_field: FieldLike = field_model or RadiationField.from_config(mission.sim.field)
    rng = rng or np.random.default_rng(mission.sim.field.seed + 1)
    tracker = make_tracker(mission)
    status = tracker.start()
    position = m.start_m
    t = 0.0
    path: list[tuple[float, float, float]] = []
    while status.target is not None:
        target = status.target.xy_m
        t += math.dist(position, target) / m.cruise_speed_m_s + m.sample_dwell_s
        position = target
        value = the_field.reading(np.asarray(position), rng)
        path.append((position[0], position[1], value))
        status = tracker.step(Measurement(t, position, value))
    explored = tracker.boundary_points()
    found = tracker.estimate(m.estimator)
    estimate = None if found is None else found.ring_m
    result = SimulationResult(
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
    )
    if score and isinstance(the_field, RadiationField) and tracker.beta is not None:
        score_against_truth(result, the_field, m.start_m)
    return result


def score_against_truth(
    result: SimulationResult, the_field: RadiationField, start_m: tuple[float, float]
) -> None:
    """Fill ``result.truth_m`` and its metrics (Hausdorff, mean distance, perimeter ratio)."""
    assert result.beta is not None
    try:
        truth = the_field.truth_boundary(result.beta, near_m=start_m)
    except ValueError:
        return
    result.truth_m = truth
    perimeter = path_length_m(truth)
    result.metrics["true_perimeter_m"] = perimeter
    flown = path_length_m([(x, y) for x, y, _ in result.path])
    result.metrics["perimeter_ratio"] = flown / perimeter
    if result.estimate_m is not None:
        result.metrics["hausdorff_m"] = hausdorff_m(result.estimate_m, truth)
        result.metrics["mean_distance_m"] = mean_distance_m(result.estimate_m, truth)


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
