"""A wrong loop is never reported done (issue 19): paper scene 1, field seed 2.

Through MAVLink with the link 0.05 s late, the contour follower weaves across
the saddle between scene 1's two lobes and comes back past its first readings
after 9 m of an 18 m boundary. Before the closure was checked it said
``closed``: a figure-eight of 0.005 m^2, Hausdorff 3.0 m, ``outcome: done``,
exit 0. Flown here in memory against the fake PX4 (deterministic).
"""

from __future__ import annotations

import asyncio
import json
from pathlib import Path

import numpy as np
import pytest
from harness import Flight, assert_done, flight_hausdorff_m, fly_in_memory, write_mission

from companion.cli import main
from companion.config import load_mission
from companion.flight import outcome_exit_code
from companion.mission.flight_outputs import write_flight_outputs
from fakeautopilot.modes import Flavour

SEED2 = {
    "mission": {"tracker": {"method": "contour"}},
    "sim": {"field": {"seed": 2}, "faults": {"seed": 1, "link": {"latency_s": 0.05}}},
}
NO_RETRIES = {"mission": {"tracker": {"contour": {"closure_retries": 0}}}}


def _fly(directory: Path, overrides: dict) -> Flight:
    path = write_mission(directory, overrides, base="paper-scene1.yaml")
    return asyncio.run(fly_in_memory(path, Flavour.PX4, out=directory))


@pytest.fixture(scope="module")
def flown_on(tmp_path_factory: pytest.TempPathFactory) -> Flight:
    return _fly(tmp_path_factory.mktemp("seed2"), SEED2)


@pytest.fixture(scope="module")
def given_up(tmp_path_factory: pytest.TempPathFactory) -> Flight:
    from harness import merge

    return _fly(tmp_path_factory.mktemp("seed2-no-retries"), merge(SEED2, NO_RETRIES))


def test_the_saddle_closure_is_not_believed_and_the_loop_flown_on_closes_right(
    flown_on: Flight,
) -> None:
    assert_done(flown_on)
    quality = flown_on.summary["quality"]
    assert quality["verdict"] == "pass"
    (false,) = quality["false_closures"]
    assert "winds_once" in false["failed"]
    assert any("not believed" in line for line in flown_on.lines)
    assert flight_hausdorff_m(flown_on.mission, flown_on.outcome) < 0.35


def test_a_loop_that_fails_its_checks_ends_suspect_exit_3_with_what_was_measured(
    given_up: Flight, tmp_path: Path
) -> None:
    outcome = given_up.outcome
    assert outcome.label == "suspect" and outcome_exit_code(outcome) == 3
    assert outcome.estimate is None and outcome.partial is not None
    assert not given_up.fake.vehicle.armed  # flown home all the same
    _, written = write_flight_outputs(tmp_path, given_up.mission, outcome)
    names = {p.name for p in written}
    assert {"boundary_partial.geojson", "boundary_partial_local.csv", "summary.json"} <= names
    assert not {"boundary.geojson", "boundary_local.csv", "boundary.kml", "boundary.plan"} & names
    on_disk = json.loads((tmp_path / "summary.json").read_text())
    assert on_disk["outcome"] == "suspect" and on_disk["status"] == "suspect"
    assert on_disk["quality"]["verdict"] == "fail"
    assert on_disk["quality"]["checks"]["winds_once"] == "fail"
    assert "winds_once" in on_disk["quality"]["details"]


def test_replay_judges_the_flight_the_same_way(given_up: Flight, tmp_path: Path) -> None:
    assert main(["replay", str(given_up.record_path), "--out", str(tmp_path)]) == 3
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["outcome"] == "suspect"
    assert summary["quality"]["checks"]["winds_once"] == "fail"
    assert (tmp_path / "boundary_partial.geojson").exists()
    assert not (tmp_path / "boundary.geojson").exists()


def test_replay_of_a_record_made_before_closures_were_checked_says_suspect(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # what a flight.jsonl of the old companion holds: the mission, then the readings
    # fed until the tracker closed its figure-eight (and the return, unrecorded)
    mission = load_mission("missions/paper-scene1.yaml").with_overrides(method="contour", seed=2)
    rows = np.loadtxt("tests/core/data/scene1_seed2_mavlink.csv", delimiter=",")
    record = tmp_path / "flight.jsonl"
    lines = [{"kind": "mission", "t": 0.0, "mission": mission.model_dump(mode="json")}]
    lines += [
        {"kind": "measurement", "t": t, "xy_m": [x, y], "value": value} for t, x, y, value in rows
    ]
    record.write_text("".join(json.dumps(line) + "\n" for line in lines))
    out = tmp_path / "out"
    assert main(["replay", str(record), "--out", str(out)]) == 3
    printed = capsys.readouterr().out
    assert "suspect" in printed and "not believed" in printed
    summary = json.loads((out / "summary.json").read_text())
    assert summary["outcome"] == "suspect"
    assert "winds_once" in summary["quality"]["false_closures"][0]["failed"]
    assert (out / "boundary_partial.geojson").exists()
    assert not (out / "boundary.geojson").exists()


# A loop of the lobes that cuts across the middle, where the field stays near
# beta, and so leaves the right lobe out: simple, closed, wound round, every
# check passed (issue 19's sweep: field seed 3, start 5 of 10, Hausdorff 1.9 m).
# Its widest stretch's band is 2.3x the median: under the 2.5x that sends a look to
# mend a cut, over the 1.2x that sends one to check a loop that passes its checks.
CUT_LOBE = {
    "mission": {
        "start_m": [0.4103262324623442, 0.5602950129384089],
        "altitude_m": 2.0,
        "tracker": {"method": "contour"},
    },
    "sim": {"field": {"seed": 3}, "faults": {"seed": 1, "link": {"latency_s": 0.05}}},
}


def _look_ratio(ratio: float) -> dict:
    return {"mission": {"tracker": {"contour": {"second_look_check_ratio": ratio}}}}


def test_a_loop_that_cut_a_lobe_off_looks_again_and_closes_round_all_three(
    tmp_path: Path,
) -> None:
    from harness import merge

    def fly(ratio: float) -> Flight:
        directory = tmp_path / f"ratio-{ratio:g}"
        path = write_mission(directory, merge(CUT_LOBE, _look_ratio(ratio)), "scene-lobes.yaml")
        return asyncio.run(fly_in_memory(path, Flavour.PX4, out=directory))

    looked = fly(1.2)  # the default
    assert_done(looked)
    assert looked.summary["second_look"]["looks"] >= 1
    assert flight_hausdorff_m(looked.mission, looked.outcome) < 0.3  # 3x the scene's 0.1 m
    # the same flight without looks to check a loop (the earlier default: 2.5x for
    # every look) flies none, and is handed to the crew done, a lobe short
    unlooked = fly(2.5)
    assert unlooked.outcome.label == "done"
    assert "looks" not in unlooked.summary["second_look"]
    assert flight_hausdorff_m(unlooked.mission, unlooked.outcome) > 1.0
