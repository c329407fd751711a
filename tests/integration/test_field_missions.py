"""A mission at survey scale, flown whole through MAVLink (issue 20, item 6).

The Cs-137 hotspot of ``missions/field-hotspot.yaml``: 0.23 uSv/h on the
ground outlined from 30 m at 5 m/s with a reading a second, a plain GNSS
(1 m, drifting), against the fake PX4 in memory, from take-off to landing.
Its score is against the map's own isoline on the ground, the detector's
footprint included: once the loop round the isoline the detector sees
closes, the ground survey flies rings round it and the boundary handed over
is the ground model's line (issue 33; docs/results/ground_model.md). The
bounds: its band holds the ground's line, and the line beats the footprint
(the exact isoline seen, against the ground's) by the issue's 0.6x.
"""

from __future__ import annotations

import asyncio
import json
import math
from pathlib import Path

import pytest
from harness import MISSIONS, assert_done, fly_in_memory

from companion.config import load_mission
from companion.estimation import signed_area
from companion.evaluation import hausdorff_m, path_length_m
from companion.mission.flight_outputs import write_flight_outputs
from companion.simulation import band_coverage, mission_field, simulate, truth_rings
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
    estimate = outcome.estimate
    assert outcome.summary()["estimate_from"] == "ground model"
    assert estimate.inner_m is not None and estimate.outer_m is not None
    # one start: the median >= 0.9 and 0.6x are over ten (benchmarks/field_scale.py),
    # every start's band holding at least 0.8 of the ground's line (this one: 0.83, 0.74x)
    assert band_coverage(ground, estimate.inner_m, estimate.outer_m) >= 0.8
    assert hausdorff_m(estimate.ring_m, ground) <= 0.8 * hausdorff_m(visible, ground)
    # the loop, then the survey's two rings, 40 m outside and inside the line seen
    tracked_m = outcome.summary()["tracked_path_length_m"]
    assert tracked_m <= 3.8 * path_length_m(ground)
    # no position of before the fix, and the GNSS a survey drone has
    assert outcome.summary()["position_accuracy_m"] == 1.0
    # the crew's files: the ground's line, and beside it the line seen from 30 m
    summary, written = write_flight_outputs(tmp_path / "out", mission, outcome)
    names = {p.name for p in written}
    assert {"boundary.geojson", "boundary_visible.geojson", "boundary_visible.kml"} <= names
    seen = json.loads((tmp_path / "out" / "boundary_visible.geojson").read_text())
    (feature,) = seen["features"]
    assert feature["properties"]["role"] == "visible"
    assert feature["properties"]["description"].startswith("as seen from 30 m")
    assert summary["ground_survey"]["offsets_m"][:2] == pytest.approx([40.1, -40.1], abs=0.5)


def test_the_plume_flies_no_look_where_the_field_is_flat_and_hands_over_the_ground_line():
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
    assert result.extra["estimate_from"] == "ground model"
    # the loop, then rings 47 m outside, 47 m and 142 m inside the line seen
    assert result.path_length_m <= 4.2 * path_length_m(ground)
    # this start 0.77x the footprint's; over ten starts the median is 0.67x, 0.42-1.28x
    assert hausdorff_m(result.estimate_m, ground) <= hausdorff_m(visible, ground)
    assert 0.3 * radius_m > hausdorff_m(visible, ground) > 0.1 * radius_m  # the footprint's
    assert result.metrics["band_coverage"] >= 0.9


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
