"""check prices the loop at the follower's measured rate (issue 33, item 6): a field
mission's loop is about 1.25x its perimeter over cruise, the paper's scenes' 1.7x, where a
fixed 1.8x made field-hotspot's loop 335 s for 230 s flown."""

from __future__ import annotations

from pathlib import Path

import pytest

from companion.config import load_mission
from companion.evaluation import path_length_m
from companion.flight import check
from companion.flight.pricing import (
    LOOP_RATE_TABLE,
    flown_speed_m_s,
    loop_estimate,
    loop_ratio,
    simulated_boundary,
)
from companion.simulation import SensorTiming, simulate

ROOT = Path(__file__).resolve().parents[2]


def test_the_ratio_is_the_tables_between_and_held_outside():
    (lo, r_lo), (hi, r_hi) = LOOP_RATE_TABLE
    assert loop_ratio(lo / 2) == r_lo and loop_ratio(2 * hi) == r_hi
    assert min(r_lo, r_hi) < loop_ratio(0.5 * (lo + hi)) < max(r_lo, r_hi)


def test_check_prices_a_field_loop_at_its_rate_not_the_papers():
    field = check(load_mission(ROOT / "missions" / "field-hotspot.yaml"))
    assert "20 readings a scale length" in field
    # and the ground survey after it: its two rings, 1,857 m, are priced on top (3.4x in all)
    assert "then the ground survey, 2 rings at +40, -40 m from the line seen" in field
    paper = load_mission(ROOT / "missions" / "scene-background.yaml")
    priced = loop_estimate(paper)
    assert priced is not None
    perimeter, loop_s, _, _ = priced
    assert loop_s >= 1.7 * perimeter / flown_speed_m_s(paper)  # and a second look on top


def test_the_tables_field_rate_is_what_field_hotspot_flies_offline():
    mission = load_mission(ROOT / "missions" / "field-hotspot.yaml")
    contour = mission.mission.tracker.contour.model_copy(update={"ground_survey": False})
    tracker = mission.mission.tracker.model_copy(update={"contour": contour})
    m = mission.mission.model_copy(update={"tracker": tracker})
    mission = mission.model_copy(update={"mission": m})  # the loop alone: no ground survey
    found = simulated_boundary(mission)
    assert found is not None
    perimeter = path_length_m(found[1])
    flown = simulate(mission, score=False, timing=SensorTiming(command_delay_s=0.1))
    times = [t for t, _ in flown.delta_theta]
    speed = flown_speed_m_s(mission)
    ratio = (times[-1] - times[0]) * speed / perimeter  # no second look flies here
    readings = mission.mission.scale_m / (speed / mission.sensor.rate_hz)  # type: ignore[operator]
    assert ratio == pytest.approx(loop_ratio(readings), rel=0.1)
