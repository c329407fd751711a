"""The ground survey's rings round the line seen, and flying them (pure: no flight, no clock)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from companion.estimation import signed_area
from companion.tracking.ground import DetectorKernel
from companion.tracking.ground_survey import SurveyFlight, SurveyPlan

# the field hotspot's NaI(Tl) at 30 m (missions/field-hotspot.yaml, docs/fields.md)
KERNEL = DetectorKernel(1400.0, 20.0, 0.0094325, 30.0)


def _circle(radius_m: float, n: int = 200) -> np.ndarray:
    t = np.linspace(0.0, 2.0 * math.pi, n)
    return np.c_[250.0 + radius_m * np.cos(t), 250.0 + radius_m * np.sin(t)]


def test_the_rings_read_both_sides_of_the_line_and_its_inside_down_to_the_footprints_reach():
    plan = SurveyPlan.round(_circle(300.0), KERNEL)
    a = plan.spacing_m
    assert a == pytest.approx(0.75 * KERNEL.radius_m(0.5))  # 40 m at 30 m up
    # one out, one in, then every 2a in while within 90 % of the kernel's weight (160 m)
    assert plan.offsets_m == pytest.approx((a, -a, -3 * a))
    for offset, ring in zip(plan.offsets_m, plan.rings_m, strict=True):
        assert signed_area(ring) > 0  # counter-clockwise, as the follower flies
        radius = np.hypot(*(ring - 250.0).T)
        assert radius == pytest.approx(300.0 + offset, abs=1.5)
    assert plan.path_m == pytest.approx(2 * math.pi * (3 * 300.0 - 3 * a), rel=0.01)


def test_a_region_too_small_for_an_inner_ring_gets_only_those_that_fit():
    plan = SurveyPlan.round(_circle(60.0), KERNEL)
    assert plan.offsets_m == pytest.approx((plan.spacing_m, -plan.spacing_m))
    assert len(SurveyPlan.round(_circle(20.0), KERNEL).rings_m) == 1  # only the outer ring


def test_the_flight_goes_once_round_each_ring_from_where_it_joins_it():
    plan = SurveyPlan.round(_circle(200.0), KERNEL)
    flight = SurveyFlight(plan)
    here = np.array([450.0, 250.0])  # on the line seen, its east side
    visited = []
    for _ in range(5000):
        target = flight.target((float(here[0]), float(here[1])))
        if target is None:
            break
        step = np.asarray(target) - here
        here = here + step * min(1.0, 5.0 / max(float(np.hypot(*step)), 1e-9))  # 5 m a step
        visited.append(here)
    assert flight.done and flight.progress == 1.0
    pts = np.asarray(visited)
    flown = float(np.sum(np.hypot(*np.diff(pts, axis=0).T)))
    assert plan.path_m <= flown <= 1.15 * plan.path_m  # each ring once round, and the ways in
    angle = np.unwrap(np.arctan2(pts[:, 1] - 250.0, pts[:, 0] - 250.0))
    assert angle[-1] - angle[0] > 2 * math.pi * len(plan.rings_m) * 0.95  # counter-clockwise
    for offset in plan.offsets_m:  # every ring was flown on
        on = np.abs(np.hypot(*(pts - 250.0).T) - (200.0 + offset)) < 3.0
        assert on.sum() * 5.0 > 0.9 * 2 * math.pi * (200.0 + offset)
