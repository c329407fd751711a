"""``companion check``: the flight time it prices against a flight of the same mission.

A crew sizes batteries by it, so it is held to the flight itself: the demo
mission (the contour follower) flown whole in memory against the fake PX4.
"""

from __future__ import annotations

import asyncio
import re
from pathlib import Path

import pytest
import yaml
from harness import Flight, assert_done, fly_in_memory, write_mission

from companion.cli import main
from companion.config import load_mission
from companion.simulation import simulate
from fakeautopilot.modes import Flavour


@pytest.fixture(scope="module")
def flight(tmp_path_factory: pytest.TempPathFactory) -> Flight:
    directory = tmp_path_factory.mktemp("contour")
    path = write_mission(directory, base="demo.yaml")
    return asyncio.run(fly_in_memory(path, Flavour.PX4, out=directory))


def test_check_prices_a_contour_flight_within_a_fifth(
    flight: Flight, capsys: pytest.CaptureFixture[str]
) -> None:
    assert_done(flight)
    assert main(["check", str(flight.mission_path)]) == 0
    text = capsys.readouterr().out
    found = re.search(r"estimated flight: (\d+) s, fits in", text)
    assert found is not None, text
    flown_s = flight.outcome.flight_time_s  # from the end of the climb to disarmed
    assert 0.8 < float(found.group(1)) / flown_s < 1.2, (found.group(1), flown_s)
    # the parts it adds up, each said
    for part in ("take-off: about", "transit to the start: about", "return and landing (rtl)"):
        assert part in text


def test_check_does_not_price_a_loop_on_a_field_the_file_does_not_give(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A real survey's file has no ``sim.field``: the loop is not the default field's."""
    path = tmp_path / "survey.yaml"
    path.write_text(
        "origin: {lat_deg: 36.444, lon_deg: 136.593, alt_m: 0.0}\n"
        "mission: {start_m: [10.0, 5.0], threshold: 150}\n"
    )
    assert main(["check", str(path)]) == 0
    text = capsys.readouterr().out
    assert "simulated boundary" not in text and "estimated flight" not in text
    assert "unknown until flown" in text and "2.0 s per metre of boundary at 1 m/s" in text
    assert "descending at 0.7 m/s (PX4's default)" in text


def test_check_prices_a_lawnmower_survey_from_its_box_with_or_without_a_field(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The survey's length is the box's and the spacing's: a real site's file gets a price too."""
    box = {"box_m": [[-1.0, 0.2], [4.2, 3.8]], "line_spacing_m": 0.7}
    tracker = {"method": "lawnmower", "lawnmower": box}
    with_field = write_mission(tmp_path / "a", {"mission": {"tracker": tracker}}, base="demo.yaml")
    flown_s = simulate(load_mission(with_field), score=False).flight_time_s
    bare = tmp_path / "b" / "survey.yaml"
    bare.parent.mkdir()
    data = yaml.safe_load(with_field.read_text())
    del data["sim"]
    bare.write_text(yaml.safe_dump(data))
    for path in (with_field, bare):
        assert main(["check", str(path)]) == 0
        text = capsys.readouterr().out
        found = re.search(r"survey: 6 lines 0.7 m apart, \d+ m from the start, about (\d+) s", text)
        assert found is not None, text
        assert abs(float(found.group(1)) - flown_s) < 0.1 * flown_s, (found.group(1), flown_s)
        assert "estimated flight:" in text and "loop:" not in text
