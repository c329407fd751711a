"""``companion check``: the flight time it prices against a flight of the same mission.

A crew sizes batteries by it, so it is held to the flight itself: the demo
mission (the contour follower) flown whole in memory against the fake PX4.
"""

from __future__ import annotations

import asyncio
import re
from pathlib import Path

import numpy as np
import pytest
import shapely
import yaml
from harness import MISSIONS, assert_done, fly_in_memory, write_mission

from companion.cli import main
from companion.config import load_mission
from companion.flight import check, narrow_mouths
from companion.simulation import simulate
from fakeautopilot.modes import Flavour

# The field-scale missions (issue 20) fly minutes of sim time each; check prices
# their loop at the paper scale's MAVLink rate, which is 40 % long there (the safe
# side). tests/integration/test_field_missions.py flies them.
PAPER_SCALE = sorted(p.name for p in MISSIONS.glob("*.yaml") if not p.name.startswith("field-"))


@pytest.mark.parametrize("name", PAPER_SCALE)
def test_checks_estimate_is_within_15_percent_of_every_bundled_missions_flight(
    name: str, tmp_path: Path
) -> None:
    """Each mission in ``missions/`` flown whole: transit, loop (second looks and all), return.

    The estimate prices the second looks that check a loop; a loop measured
    evenly all round flies none, and ``check`` says what it costs then.
    """
    text = check(load_mission(MISSIONS / name))
    found = re.search(r"estimated flight: (\d+) s, fits in", text)
    assert found is not None, text
    without = re.search(r"a loop measured evenly all round flies none: (\d+) s", text)
    flight = asyncio.run(fly_in_memory(MISSIONS / name, Flavour.PX4, out=tmp_path))
    assert_done(flight)
    flown_s = flight.outcome.flight_time_s  # from the end of the climb to disarmed
    if without is not None and "looks" not in flight.summary["second_look"]:
        found = without
    assert float(found.group(1)) == pytest.approx(flown_s, rel=0.15), text
    # the parts it adds up, each said
    for part in ("take-off: about", "transit to the start: about", "return and landing (rtl)"):
        assert part in text


def test_a_mouth_narrower_than_the_look_ahead_is_found_once_with_its_bay() -> None:
    """A dumbbell's neck is one mouth (a look), a circle has none."""
    turn = np.linspace(0.0, 2.0 * np.pi, 400, endpoint=False)
    circle = np.column_stack([np.cos(turn), np.sin(turn)])
    assert narrow_mouths(np.vstack([circle, circle[:1]]), 1.0, 2) == []
    # two unit circles 2.6 m apart, joined by a neck 0.4 m wide and 0.6 m long
    left = circle[np.abs(circle[:, 1]) > 0.2 * 1.0] - [1.3, 0.0]
    ring = (
        shapely.Polygon(left)
        .union(shapely.Polygon(left * [-1, 1]))
        .union(shapely.box(-0.4, -0.2, 0.4, 0.2))
    )
    outline = np.asarray(ring.exterior.coords)
    (mouth,) = narrow_mouths(outline, 1.0, 2)
    width_m, bay_m = mouth
    assert width_m == pytest.approx(0.4, abs=0.05)
    assert bay_m == pytest.approx(ring.length / 2.0, rel=0.15)  # one lobe: half the outline
    assert narrow_mouths(outline, 0.3, 2) == []  # wider than a shorter look-ahead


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
