"""The paper's tracker, driven directly: thousands of steps, no I/O."""

import math

import numpy as np
import pytest

from companion.config import AcquireConfig, MissionFile, TrackerConfig
from companion.estimation import fit_periodic
from companion.evaluation import hausdorff_m
from companion.simulation import simulate
from companion.tracking import Measurement, PolarTracker, TrackerState

RADIUS = 2.0


class CircularField:
    """z = 1000 exp(-r^2 / 2 s^2): its isolines are circles around (1, -1)."""

    centre = np.array([1.0, -1.0])

    def __init__(self, noise_std=0.0):
        self.noise_std = noise_std

    def expected(self, xy):
        r2 = float(np.sum((np.asarray(xy) - self.centre) ** 2))
        return 1000.0 * math.exp(-r2 / (2 * 1.5**2))

    def reading(self, xy, rng):
        return self.expected(xy) + (rng.normal(0, self.noise_std) if self.noise_std else 0.0)


BETA = CircularField().expected(CircularField.centre + np.array([RADIUS, 0.0]))


def circle(radius, centre, n=800):
    t = np.linspace(0, 2 * np.pi, n)
    return np.c_[centre[0] + radius * np.cos(t), centre[1] + radius * np.sin(t)]


def mission(method, **mission_keys):
    return MissionFile.model_validate(
        {"mission": {"start_m": [3.0, -1.0], "tracker": {"method": method}, **mission_keys}}
    )


@pytest.mark.parametrize("method", ["deterministic", "adaptive", "adaptive_ekf"])
def test_tracker_closes_its_loop_on_a_circular_field_and_recovers_the_radius(method):
    field = CircularField(noise_std=0.01 * BETA)
    result = simulate(mission(method), field_model=field, rng=np.random.default_rng(1))
    assert result.status.state is TrackerState.CLOSED
    assert result.status.swept_fraction == 1.0
    assert result.estimate_m is not None
    # the O_ref search climbed inside the region
    assert field.expected(result.reference_m) > BETA
    radii = np.hypot(*(result.estimate_m - CircularField.centre).T)
    assert np.mean(radii) == pytest.approx(RADIUS, abs=0.05)
    assert hausdorff_m(result.estimate_m, circle(RADIUS, CircularField.centre)) < 0.15


def test_theta_increases_monotonically_and_terminates_after_one_turn():
    field = CircularField()
    tracker = PolarTracker(
        TrackerConfig(method="adaptive"),
        AcquireConfig(),
        start_m=(3.0, -1.0),
        reference_m=(1.0, -1.0),
    )
    status = tracker.start()
    thetas = []
    steps = 0
    while status.target is not None:
        xy = status.target.xy_m
        status = tracker.step(Measurement(steps, xy, field.expected(xy)))
        thetas.append(tracker.theta_rad)
        steps += 1
        assert steps < 1000
    assert status.state is TrackerState.CLOSED
    assert np.all(np.diff(thetas) > 0)
    assert thetas[-1] - thetas[0] < 2 * np.pi + TrackerConfig().delta_theta_max_rad
    # on a circle about O_ref the PID holds the radius
    assert np.allclose([p.rho_m for p in tracker.explored[5:]], RADIUS, atol=0.02)


def test_beta_is_the_first_reading_when_the_threshold_is_start():
    field = CircularField()
    tracker = PolarTracker(TrackerConfig(), AcquireConfig(), start_m=(3.0, -1.0))
    status = tracker.start()
    status = tracker.step(Measurement(0.0, status.target.xy_m, field.expected((3.0, -1.0))))
    assert status.beta == pytest.approx(BETA)
    assert status.state is TrackerState.ACQUIRING  # now climbing for O_ref


@pytest.mark.parametrize("method", ["deterministic", "adaptive_ekf", "contour"])
def test_a_start_that_reads_nothing_ends_with_no_region_not_a_crash(method):
    # threshold: start takes beta = z(x0); a 0 there bounds no region (it divided by zero)
    nothing = type("Nothing", (), {"reading": lambda self, xy, rng: 0.0})()
    result = simulate(mission(method), field_model=nothing, score=False)
    assert result.status.state is TrackerState.NO_REGION
    assert "reading at the start x0 is 0" in result.status.message
    assert result.estimate_m is None and len(result.path) == 1


def test_a_start_with_nothing_above_beta_ends_with_no_region_not_a_hang():
    flat = type("Flat", (), {"reading": lambda self, xy, rng: 10.0})()
    result = simulate(mission("adaptive_ekf", threshold=50.0), field_model=flat, score=False)
    assert result.status.state is TrackerState.NO_REGION
    assert "no reading above beta=50" in result.status.message
    assert result.estimate_m is None
    assert len(result.path) < 200  # the search is bounded


def test_a_tracker_that_cannot_close_ends_on_its_budget():
    # a reading that never settles: rho chases noise but theta still advances;
    # with a tiny angular step the budget ends first.
    field = CircularField()
    cfg = {
        "method": "deterministic",
        "delta_theta0_rad": 0.001,
        "delta_theta_min_rad": 0.001,
        "max_steps": 50,
    }
    m = MissionFile.model_validate(
        {"mission": {"start_m": [3.0, -1.0], "reference_point_m": [1.0, -1.0], "tracker": cfg}}
    )
    result = simulate(m, field_model=field, score=False)
    assert result.status.state is TrackerState.BUDGET_EXHAUSTED
    assert result.status.samples == 50


def test_the_paper_scene_is_tracked_within_its_table_bounds():
    from companion.config import load_mission

    result = simulate(load_mission("missions/paper-scene2.yaml"))
    assert result.status.state is TrackerState.CLOSED
    assert result.metrics["hausdorff_m"] < 0.46  # 2x the paper's 0.23 m


def test_periodic_fit_of_the_explored_points_closes():
    result = simulate(mission("adaptive_ekf"), field_model=CircularField())
    ring = fit_periodic(result.explored_m)
    assert np.allclose(ring[0], ring[-1])
