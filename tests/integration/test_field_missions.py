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
from companion.simulation import mission_field, simulate, truth_rings
from companion.tracking.records import TrackerState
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


def test_the_plume_flies_no_look_where_its_band_is_wide_only_because_the_field_is_flat():
    # the plume's two ends are where the band is widest (2.8x the median), 0.9-1.3 km
    # from where the loop closes: the loop read them, and the field is flat there, so a
    # look, priced before it is flown, would narrow their band by a third, not half;
    # flown, the two looks doubled the path (2.15x the perimeter) for 0.03 R_eq
    mission = load_mission(MISSIONS / "field-plume.yaml")
    result = simulate(mission)
    assert result.status.state is TrackerState.CLOSED
    look = result.extra["second_look"]
    assert "flown_path_m" not in look and "the field is flat there" in look["skipped"]
    rings = truth_rings(
        mission_field(mission), mission.beta(), mission.mission.start_m, mission.mission.threshold
    )
    assert rings is not None and result.estimate_m is not None
    ground, visible = rings
    radius_m = math.sqrt(abs(signed_area(ground)) / math.pi)
    assert result.path_length_m <= 1.3 * path_length_m(ground)
    assert hausdorff_m(result.estimate_m, visible) <= 0.15 * radius_m
    assert hausdorff_m(result.estimate_m, ground) <= 0.25 * radius_m


def test_check_refuses_a_mission_that_could_fly_off_its_map(tmp_path: Path, capsys):
    """Outside its cells a map is its edge value: no map at all. check names the key."""
    from companion.cli import main

    text = (MISSIONS / "field-hotspot.yaml").read_text()
    maps = (MISSIONS / "maps").resolve()
    moved = text.replace("path: maps/", f"path: {maps}/").replace(
        "offset_m: [-4000, -3700]", "offset_m: [-4500, -3700]"
    )
    path = tmp_path / "off-map.yaml"
    path.write_text(moved)
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err
    assert f"{path}: sim.field.raster: the map" in err
    assert "does not cover where the mission can fly inside its geofence" in err
    path.write_text(text.replace("path: maps/", f"path: {maps}/"))
    assert main(["check", str(path)]) == 0


def test_check_says_how_well_a_reading_places_the_boundary_and_warns_when_it_cannot():
    """The hotspot: +/- 9 m a reading, fine for a region 270 m across. The atlas's own
    110 nSv/h plateau, from 30 m: hundreds of metres, and the crew is told before flying."""
    from companion.flight import check

    hotspot = check(load_mission(MISSIONS / "field-hotspot.yaml"))
    line = next(x for x in hotspot.splitlines() if x.startswith("readings: each places"))
    sigma_m = float(line.split("+/- ")[1].split(" m")[0])
    assert 5.0 < sigma_m < 15.0
    assert "cannot hold this boundary" not in hotspot
    eanr = check(load_mission(MISSIONS / "field-eanr.yaml"))
    assert "warning: the readings cannot hold this boundary" in eanr


def test_a_field_too_fine_to_compute_is_a_clear_error_naming_the_key(tmp_path: Path, capsys):
    """Never a traceback or the kernel's kill: the grid's size is checked before it is made."""
    from companion.cli import main

    maps = (MISSIONS / "maps").resolve()
    text = (MISSIONS / "field-hotspot.yaml").read_text().replace("path: maps/", f"path: {maps}/")
    path = tmp_path / "too-fine.yaml"
    path.write_text(text.replace("    seed: 1\n", "    seed: 1\n    truth_spacing_m: 0.01\n", 1))
    assert main(["simulate", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert f"error: {path}: sim.field: the ground truth needs a" in err
    assert "Traceback" not in err
