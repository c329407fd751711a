"""The follower plans inside the geofence (issue 33, item 6): its look-ahead targets never
leave the fence, and a search along the gradient ends at the fence or over the field's top
with a clear no_region, not minutes later at the battery."""

from __future__ import annotations

import math

import numpy as np
import pytest

from companion.config import CircleFence, ContourConfig, PolygonFence
from companion.tracking import ContourTracker, Measurement, TrackerState
from companion.tracking.fence_plan import planned_target

SIGMA_M = 2.0


def _field(xy: tuple[float, float], peak_m: tuple[float, float] = (0.0, 0.0)) -> float:
    r2 = (xy[0] - peak_m[0]) ** 2 + (xy[1] - peak_m[1]) ** 2
    return 1000.0 * math.exp(-r2 / (2.0 * SIGMA_M**2))


def _fly(
    tracker: ContourTracker, start: tuple[float, float], peak_m=(0.0, 0.0), steps: int = 3000
) -> tuple[list[tuple[float, float]], TrackerState, str]:
    """The tracker flown by a point that moves at 1 m/s towards its target, read 5 times a
    second without noise; its targets, and how it ended."""
    status = tracker.start()
    xy = np.asarray(start, dtype=float)
    targets = []
    for k in range(steps):
        target = np.asarray(status.target.xy_m if status.target else xy)
        step = target - xy
        d = float(np.hypot(*step))
        xy = xy + (step if d <= 0.2 else 0.2 * step / d)
        status = tracker.step(
            Measurement(0.2 * k, (float(xy[0]), float(xy[1])), _field(xy, peak_m))
        )
        if status.target is not None:
            targets.append(status.target.xy_m)
        if status.state.terminal:
            break
    return targets, status.state, status.message


@pytest.mark.parametrize(
    "fence",
    [
        CircleFence(kind="circle", center_m=(0.0, 0.0), radius_m=10.0),
        PolygonFence(
            kind="polygon",
            vertices_m=[(-8.0, -8.0), (8.0, -8.0), (8.0, 0.0), (0.0, 8.0), (-8.0, 8.0)],
        ),
    ],
)
def test_a_planned_target_is_always_inside_the_fence(fence):
    rng = np.random.default_rng(3)
    moved = 0
    for _ in range(2000):
        here = tuple(rng.uniform(-7.9, 7.9, 2))
        if not fence.contains(here):
            continue
        heading = float(rng.uniform(-math.pi, math.pi))
        for steer in (True, False):
            xy, was_moved = planned_target(fence, here, heading, 3.0, steer=steer)
            assert fence.contains(xy), (here, heading, steer)
            moved += was_moved
    assert moved > 100  # the fence was met often


def test_the_followers_targets_stay_inside_a_fence_the_boundary_runs_out_of():
    # the 500 count line is a circle of 2.35 m round the peak; the fence cuts its west side
    fence = CircleFence(kind="circle", center_m=(1.2, 0.0), radius_m=2.6)
    start = (SIGMA_M * math.sqrt(2 * math.log(2.0)), 0.0)
    fenced = ContourTracker(ContourConfig(), start_m=start, beta=500.0, fence=fence)
    targets, _, _ = _fly(fenced, start)
    assert len(targets) > 50
    assert all(fence.contains(t) for t in targets)
    assert fenced.fence_planned > 0
    free = ContourTracker(ContourConfig(), start_m=start, beta=500.0)
    loose, _, _ = _fly(free, start)
    assert sum(not fence.contains(t) for t in loose) > 10  # without it, they leave it


def test_a_threshold_over_the_peak_ends_the_search_over_the_top():
    cfg = ContourConfig()
    start = (3.0, 0.0)
    tracker = ContourTracker(cfg, start_m=start, beta=2000.0)
    _, state, message = _fly(tracker, start)
    assert state is TrackerState.NO_REGION and "the search turned back" in message
    assert tracker.path_m < 0.7 * cfg.search_max_m  # not its whole length


def test_a_search_that_climbs_out_of_the_fence_ends_at_the_fence_and_plans_nothing_beyond():
    fence = CircleFence(kind="circle", center_m=(0.0, 0.0), radius_m=4.0)
    start = (0.0, 0.0)
    tracker = ContourTracker(ContourConfig(), start_m=start, beta=900.0, fence=fence)
    targets, state, message = _fly(tracker, start, peak_m=(6.0, 0.0))  # the peak outside
    assert state is TrackerState.NO_REGION and "the search reached the fence" in message
    assert all(fence.contains(t) for t in targets)
