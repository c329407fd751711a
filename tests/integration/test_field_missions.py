"""A mission at survey scale, flown whole through MAVLink (issue 20, item 6).

The Cs-137 hotspot of ``missions/field-hotspot.yaml``: 0.23 uSv/h on the
ground outlined from 30 m at 5 m/s with a reading a second, a plain GNSS
(1 m, drifting), against the fake PX4 in memory, from take-off to landing.
Its score is against the map's own isoline on the ground, the detector's
footprint included; the isoline the detector can see from 30 m is scored
apart. The bounds are what the follower and the footprint allow today
(docs/results/field_scale.md), not issue 20's 3 % target.
"""

from __future__ import annotations

import asyncio
import math
from pathlib import Path

from harness import MISSIONS, assert_done, fly_in_memory

from companion.config import load_mission
from companion.estimation import signed_area
from companion.evaluation import hausdorff_m, path_length_m
from companion.simulation import mission_field, truth_rings
from fakeautopilot.modes import Flavour


def test_the_hotspot_is_mapped_done_through_mavlink_against_the_ground_isoline(tmp_path: Path):
    path = MISSIONS / "field-hotspot.yaml"
    mission = load_mission(path)
    flight = asyncio.run(fly_in_memory(path, Flavour.PX4, out=tmp_path, max_sim_s=1200.0))
    assert_done(flight)
    outcome = flight.outcome
    assert outcome.estimate is not None and outcome.beta is not None
    # the threshold the crew gave became counts at 30 m: 0.23 uSv/h, height-corrected
    assert outcome.beta == mission.beta()
    rings = truth_rings(
        mission_field(mission), outcome.beta, mission.mission.start_m, mission.mission.threshold
    )
    assert rings is not None
    ground, visible = rings
    radius_m = math.sqrt(abs(signed_area(ground)) / math.pi)
    assert 100.0 < radius_m < 200.0  # a region a few hundred metres across
    ring = outcome.estimate.ring_m
    assert hausdorff_m(ring, visible) <= 0.15 * radius_m
    assert hausdorff_m(ring, ground) <= 0.25 * radius_m
    tracked_m = outcome.summary()["tracked_path_length_m"]
    assert tracked_m <= 1.4 * path_length_m(ground)
    # no position of before the fix, and the GNSS a survey drone has
    assert outcome.summary()["position_accuracy_m"] == 1.0
