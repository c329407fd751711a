"""A closed boundary is checked before it is believed (companion.tracking.verify, issue 19)."""

import math

import numpy as np
import pytest

from companion.config import EstimatorConfig, load_mission
from companion.tracking import ContourTracker, Measurement, TrackerState, make_tracker
from companion.tracking.base import BoundaryEstimate
from companion.tracking.verify import (
    clean_band,
    judge_estimate,
    judged_estimate,
    polygon_checks,
    verify,
    winding_numbers,
)


def circle(radius_m=1.0, n=400, centre=(0.0, 0.0)):
    t = np.linspace(0.0, 2 * math.pi, n + 1)
    return np.c_[centre[0] + radius_m * np.cos(t), centre[1] + radius_m * np.sin(t)]


def figure_eight(n=400):
    t = np.linspace(0.0, 2 * math.pi, n + 1)
    return np.c_[np.sin(t), np.sin(t) * np.cos(t)]


def failed(verdict):
    return {c.name for c in verdict.failed}


def test_a_loop_flown_round_its_boundary_passes_every_check():
    ring = circle()
    verdict = verify(
        ring,
        circle(0.9),
        circle(1.1),
        loop_m=circle(1.05)[:-5],
        boundary_points_m=ring[::4],
        gap_limit_m=1.0,
        cover_m=0.2,
    )
    assert verdict.passed, verdict.describe()
    assert verdict.as_dict()["verdict"] == "pass"
    assert set(verdict.as_dict()["checks"]) == {
        "simple",
        "counter_clockwise",
        "band_nested",
        "area_in_band",
        "winds_once",
        "path_covers_perimeter",
        "coverage",
        "follows_loop",
    }


def test_a_figure_eight_is_not_a_simple_boundary_and_its_area_cancels():
    ring = figure_eight()
    checks = {c.name: c for c in polygon_checks(ring, 0.9 * ring, 1.1 * ring)}
    assert not checks["simple"].passed
    assert not checks["band_nested"].passed
    assert not checks["area_in_band"].passed  # the signed area is about 0


def test_a_clockwise_ring_fails_its_orientation():
    assert "counter_clockwise" in failed(verify(circle()[::-1]))


def test_a_track_that_never_went_round_fails_winds_once():
    ring = circle()
    there_and_back = np.r_[np.c_[np.linspace(1, 2, 50), np.zeros(50)], [[1.5, 0.1]]]
    verdict = verify(ring, loop_m=there_and_back, boundary_points_m=ring, gap_limit_m=9, cover_m=9)
    assert "winds_once" in failed(verdict)
    assert winding_numbers(circle(), [(0.0, 0.0)])[0] == 1
    assert winding_numbers(circle()[::-1], [(0.0, 0.0)])[0] == -1


def test_a_boundary_longer_than_the_path_flown_fails():
    ring = circle()
    short = circle(0.8)  # winds round, but 0.8x the perimeter
    verdict = verify(ring, loop_m=short, boundary_points_m=ring, gap_limit_m=9, cover_m=9)
    assert failed(verdict) == {"path_covers_perimeter"}


def test_a_stretch_with_no_reading_near_it_fails_coverage():
    ring = circle()  # perimeter 6.28 m
    half = ring[ring[:, 1] >= 0.0]  # readings on the upper half only: a 3.1 m gap
    verdict = verify(ring, loop_m=circle(1.1), boundary_points_m=half, gap_limit_m=2.4, cover_m=0.2)
    assert failed(verdict) == {"coverage"}
    detail = next(c.detail for c in verdict.checks if c.name == "coverage")
    assert "limit 2.4 m" in detail


def test_a_small_ring_the_loop_flew_round_but_not_along_fails_follows_loop():
    # a blob inside the loop, its own readings all round it: wound round, covered,
    # no longer than the path flown; but the loop's readings are a metre away from it
    blob = circle(0.3, centre=(0.5, 0.0))
    loop = circle(1.0)[:-1]
    verdict = verify(blob, loop_m=loop, boundary_points_m=blob[::4], gap_limit_m=1.0, cover_m=0.2)
    assert failed(verdict) == {"follows_loop"}
    detail = next(c.detail for c in verdict.checks if c.name == "follows_loop")
    assert detail.startswith("0 % of the loop's readings within 0.2 m")
    # the same loop's own boundary, the readings along it, follows it
    assert verify(
        circle(0.95), loop_m=loop, boundary_points_m=loop, gap_limit_m=1.0, cover_m=0.2
    ).passed


def test_a_band_that_folds_over_itself_in_a_bay_is_written_simple_and_nested():
    # a ring with a deep, narrow bay: offset outward by 0.3 m, the offset crosses
    # itself across the bay; cleaned, the band's rings are simple and nested
    t = np.linspace(0.0, 2 * math.pi, 801)
    radius = 1.0 - 0.6 * np.exp(-(((t - math.pi) / 0.15) ** 2))
    ring = np.c_[radius * np.cos(t), radius * np.sin(t)]
    estimate = BoundaryEstimate(ring).widened(0.3)  # no band: returned as is
    assert estimate.inner_m is None
    tangent = np.gradient(ring, axis=0)
    normal = np.c_[tangent[:, 1], -tangent[:, 0]]
    normal /= np.hypot(*normal.T)[:, None]
    inner, outer = ring - 0.3 * normal, ring + 0.3 * normal
    raw = {c.name: c.passed for c in polygon_checks(ring, inner, outer)}
    assert not raw["band_nested"]
    clean_inner, clean_outer = clean_band(ring, inner, outer)
    assert clean_inner is not None
    cleaned = {c.name: c for c in polygon_checks(ring, clean_inner, clean_outer)}
    assert cleaned["band_nested"].passed, cleaned["band_nested"].detail
    assert cleaned["area_in_band"].passed


class _Fixed:
    """A tracker whose loop checks are given: judge_estimate's polygon half alone."""

    def loop_checks(self, ring_m):
        return []

    def partial_boundary(self):
        return None

    def boundary_points(self):
        return figure_eight()[::10]


def test_a_self_intersecting_estimate_is_never_handed_on_as_the_boundary():
    ring = figure_eight()
    estimate = BoundaryEstimate(ring, 0.9 * ring, 1.1 * ring)
    _, verdict = judge_estimate(_Fixed(), estimate)  # type: ignore[arg-type]
    assert not verdict.passed and "simple" in failed(verdict)
    found, quality, partial = judged_estimate(_Fixed(), estimate)  # type: ignore[arg-type]
    assert found is None
    assert quality is not None and quality["verdict"] == "fail"
    assert quality["checks"]["simple"] == "fail"
    assert partial is not None and len(partial.line_m) == len(_Fixed().boundary_points())


def scene1_seed2() -> tuple[ContourTracker, np.ndarray]:
    mission = load_mission("missions/paper-scene1.yaml").with_overrides(method="contour", seed=2)
    tracker = make_tracker(mission)
    assert isinstance(tracker, ContourTracker)
    tracker.start()
    return tracker, np.loadtxt("tests/core/data/scene1_seed2_mavlink.csv", delimiter=",")


def test_a_closure_across_the_saddle_is_caught_and_the_loop_flies_on():
    # paper scene 1, field seed 2, through MAVLink with the link 0.05 s late: the
    # vehicle weaved across the saddle between the two lobes and came back past its
    # first readings, going their way, after 9 m of a 18 m boundary. The loop it
    # flew does not wind round the figure-eight its readings fit
    tracker, rows = scene1_seed2()
    for t, x, y, value in rows:
        status = tracker.step(Measurement(float(t), (float(x), float(y)), float(value)))
    (false,) = tracker.false_closures
    assert false["reading"] == len(rows) - 1
    assert "winds_once" in false["failed"] and "simple" in false["failed"]
    assert status.state is TrackerState.TRACKING and status.target is not None
    assert tracker.loop_end is None and tracker.estimate(EstimatorConfig()) is None
    assert tracker.partial_boundary() is not None  # what it measured is kept


def test_with_no_retries_the_first_false_closure_ends_the_loop_suspect():
    mission = load_mission("missions/paper-scene1.yaml").with_overrides(method="contour", seed=2)
    contour = mission.mission.tracker.contour.model_copy(update={"closure_retries": 0})
    tracker = ContourTracker(contour, start_m=mission.mission.start_m)
    tracker.start()
    _, rows = scene1_seed2()
    for t, x, y, value in rows:
        status = tracker.step(Measurement(float(t), (float(x), float(y)), float(value)))
    assert status.state is TrackerState.SUSPECT and status.target is None
    assert "failed its checks" in status.message and "winds_once" in status.message
    assert tracker.estimate(EstimatorConfig()) is None
    assert tracker.partial_boundary() is not None


@pytest.mark.parametrize("scene", ["paper-scene2.yaml", "scene-notch.yaml"])
def test_a_correct_offline_loop_passes_its_checks(scene):
    from companion.simulation import simulate

    mission = load_mission(f"missions/{scene}").with_overrides(method="contour")
    result = simulate(mission)
    assert result.status.state is TrackerState.CLOSED
    assert result.quality is not None and result.quality["verdict"] == "pass", result.quality
    assert result.summary()["outcome"] == "done"
