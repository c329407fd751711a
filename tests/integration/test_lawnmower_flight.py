"""The lawnmower survey flown as a mission (in memory, PX4), with beta from its first reading."""

from __future__ import annotations

import asyncio
from pathlib import Path

from harness import FAST, assert_done, fly_in_memory, merge, write_mission

from companion.evaluation import hausdorff_m
from fakeautopilot.field import RadiationField


def test_a_lawnmower_survey_with_threshold_start_flies_and_finds_the_region(
    tmp_path: Path,
) -> None:
    # a coarse survey of paper scene 2's region; beta = the first reading, at x0
    overrides = merge(
        FAST,
        {
            "mission": {
                "tracker": {
                    "method": "lawnmower",
                    "lawnmower": {"box_m": [[-1.0, 0.0], [4.0, 4.0]], "line_spacing_m": 0.5},
                }
            }
        },
    )
    path = write_mission(tmp_path, overrides)
    flight = asyncio.run(fly_in_memory(path, "px4", out=tmp_path))
    assert_done(flight)
    outcome = flight.outcome
    assert outcome.beta is not None and outcome.estimate is not None
    assert any("threshold beta = from the first reading" in e for e in outcome.events)
    the_field = RadiationField.from_config(flight.mission.sim.field)
    truth = the_field.truth_boundary(outcome.beta, near_m=flight.mission.mission.start_m)
    assert hausdorff_m(outcome.estimate.ring_m, truth) < 0.5
