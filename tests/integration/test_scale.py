"""No tuning across scale (issue 20, item 1): one mission at 0.1 to 300 times its size.

The paper's scene 2 (the demo) with every length times s, flown offline at a
speed and sensor rate a crew might use at that size (readings per metre of
boundary within a factor of 3 of the exact scaling), every default derived
from the mission: the same Hausdorff per equivalent radius and path per
perimeter within 25 % of the paper's size. ``benchmarks/scale_sweep.py``
prints the same table.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from companion.config import MissionFile, load_mission, read_yaml
from companion.config.scale import PAPER_READING_SPACING_M, scaled_mission
from companion.simulation import simulate

DEMO = Path(__file__).resolve().parents[2] / "missions" / "demo.yaml"
PLAN = {0.1: (0.1, 5.0), 10.0: (3.0, 1.5), 100.0: (8.0, 1.0), 300.0: (10.0, 0.4)}


def _figures(s: float, speed_m_s: float, rate_hz: float) -> tuple[float, float, MissionFile]:
    raw = read_yaml(DEMO)
    mission = MissionFile.model_validate(
        scaled_mission(raw, s, cruise_speed_m_s=speed_m_s, rate_hz=rate_hz)
    )
    result = simulate(mission)
    assert result.status.state.value == "closed", result.status.message
    assert result.extra.get("estimate_from") != "ground model"  # the line seen: no survey
    radius_m = math.sqrt(result.metrics["true_area_m2"] / math.pi)
    return result.metrics["hausdorff_m"] / radius_m, result.metrics["perimeter_ratio"], mission


@pytest.fixture(scope="module")
def paper() -> tuple[float, float, MissionFile]:
    return _figures(1.0, 1.0, 5.0)


@pytest.mark.parametrize("s", sorted(PLAN))
def test_the_same_mission_at_another_scale_flies_the_same_way(s, paper):
    speed_m_s, rate_hz = PLAN[s]
    assert 1 / 3 <= s * PAPER_READING_SPACING_M / (speed_m_s / rate_hz) <= 3
    h, p, mission = _figures(s, speed_m_s, rate_hz)
    h1, p1, _ = paper
    assert h == pytest.approx(h1, rel=0.25), (h, h1)
    assert p == pytest.approx(p1, rel=0.25), (p, p1)
    # the follower's lengths followed: s times the paper's
    assert mission.mission.tracker.contour.lookahead_m == pytest.approx(s * 1.0)


def test_a_mission_at_the_paper_scale_keeps_the_paper_defaults(paper):
    _, _, mission = paper
    assert mission.derived == ()
    assert mission.mission.scale_m == 1.0
    assert mission.mission.tracker.contour.closure_radius_m == 0.5


HOTSPOT = DEMO.parent / "field-hotspot.yaml"


def _at_rate(rate_hz: float) -> tuple[float, float]:
    """The field hotspot's follower: H / R_eq of the line seen and path / perimeter, offline,
    its detector read at ``rate_hz`` (every other key as the file has it). The loop alone:
    no ground survey (at a reading every 3 s the ground model's line is 2x as far off as at
    1 Hz, its band wider: docs/results/ground_model.md)."""
    raw = read_yaml(HOTSPOT)
    raw["sensor"]["rate_hz"] = rate_hz
    raw["mission"]["tracker"]["contour"]["ground_survey"] = False
    result = simulate(load_mission(HOTSPOT, raw))
    assert result.status.state.value == "closed", result.status.message
    assert result.extra.get("estimate_from") != "ground model"  # the line seen: no survey
    radius_m = math.sqrt(result.metrics["true_area_m2"] / math.pi)
    return result.metrics["hausdorff_m"] / radius_m, result.metrics["perimeter_ratio"]


@pytest.fixture(scope="module")
def one_hz() -> tuple[float, float]:
    return _at_rate(1.0)


@pytest.mark.parametrize("rate_hz", [1 / 3, 4.0])
def test_the_same_mission_read_at_another_rate_flies_the_same_way(rate_hz, one_hz):
    # a reading every 3 s (a crew's slowest) or four a second: a reading in cps is as
    # noisy as the counts of its period (at 1/3 Hz it was taken for a third of them,
    # and the boundary was drawn 1.3x as far off), and the follower's windows are a
    # time and a length, not a count of readings (docs/results/field_scale.md,
    # "Session 21": at 9 Hz, 10 counts a reading, 3 starts of 10 end suspect)
    h, p = _at_rate(rate_hz)
    h1, p1 = one_hz
    assert h == pytest.approx(h1, rel=0.25), (h, h1)
    assert p == pytest.approx(p1, rel=0.25), (p, p1)


def test_a_key_in_the_file_wins_over_the_derived_one():
    raw = scaled_mission(read_yaml(DEMO), 100.0, cruise_speed_m_s=8.0, rate_hz=1.0)
    raw["mission"]["tracker"]["contour"] = {"lookahead_m": 42.0}
    mission = MissionFile.model_validate(raw)
    contour = mission.mission.tracker.contour
    assert contour.lookahead_m == 42.0
    assert contour.closure_radius_m == pytest.approx(50.0)
    assert "mission.tracker.contour.lookahead_m" not in {d.key for d in mission.derived}


def test_without_scale_m_the_scale_follows_the_reading_spacing():
    raw = {
        "sensor": {"rate_hz": 1.0},
        "mission": {"start_m": [0, 0], "cruise_speed_m_s": 5.0},
    }
    mission = MissionFile.model_validate(raw)
    assert mission.mission.scale_m == pytest.approx(25.0)
    assert mission.mission.tracker.contour.fit_window_s == pytest.approx(4.0)
    assert "5 m between readings" in mission.scale_why
