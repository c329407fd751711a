"""``companion replay`` of a contour flight: the same boundary, band and second looks as flown.

A crew re-runs the estimation from ``flight.jsonl`` when the onboard outputs
are lost or doubted; what it hands over must be what the flight wrote. The
demo mission (the contour follower) is flown whole in memory against the fake
PX4, then replayed.
"""

from __future__ import annotations

import asyncio
import csv
import json
from pathlib import Path

import pytest
from harness import Flight, assert_done, fly_in_memory, write_mission

from companion.cli import main
from companion.mission.flight_outputs import write_flight_outputs
from fakeautopilot.modes import Flavour


@pytest.fixture(scope="module")
def flight(tmp_path_factory: pytest.TempPathFactory) -> Flight:
    directory = tmp_path_factory.mktemp("contour")
    path = write_mission(directory, base="demo.yaml")
    return asyncio.run(fly_in_memory(path, Flavour.PX4, out=directory))


def _rows(path: Path) -> list[list[str]]:
    with path.open() as fh:
        return list(csv.reader(fh))


def test_replay_writes_the_flights_boundary_and_band(flight: Flight, tmp_path: Path) -> None:
    assert_done(flight)
    flown, written = write_flight_outputs(tmp_path / "flight", flight.mission, flight.outcome)
    assert "boundary_band_local.csv" in {p.name for p in written}
    out = tmp_path / "replayed"
    assert main(["replay", str(flight.record_path), "--out", str(out)]) == 0
    for name in ("boundary_local.csv", "boundary_band_local.csv"):
        assert (out / name).read_text() == (tmp_path / "flight" / name).read_text(), name
    assert len(_rows(out / "boundary_band_local.csv")) > 100  # inner and outer rings
    geojson = json.loads((out / "boundary.geojson").read_text())
    roles = {f["properties"].get("role") for f in geojson["features"]}
    assert {"band_inner", "band_outer"} <= roles
    replayed = json.loads((out / "summary.json").read_text())
    assert replayed["status"] == "closed"
    assert replayed["band_half_width_mean_m"] == pytest.approx(flown["band_half_width_mean_m"])
    for key in ("estimate_from", "second_look"):
        assert replayed[key] == flown[key], key
