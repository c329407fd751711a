"""Only the expected senders steer: a spoofed sensor and another vehicle, in memory, unsigned.

The companion binds to the autopilot it discovered (its system and
component) and to the configured sensor (component 158 of that system).
During a flight a second sensor on component 159 sends 1000 RAD_CPS readings
at 10x the real sensor's last value, and another vehicle (system 2) sends
its heartbeat saying LAND, positions 100 m away and its own sensor's
readings: the boundary must be the clean flight's (Hausdorff to the truth
within noise of it), and every message counted as ignored.
"""

from __future__ import annotations

import asyncio
from pathlib import Path

import pytest
from attack import Attacker
from harness import FAST, Flight, assert_done, flight_hausdorff_m, fly_in_memory, write_mission

from fakeautopilot.modes import Flavour

NOISE_M = 0.02  # [m]: the flights' Hausdorff distances agree to this when nothing differs


def _fly(directory: Path, attacker: Attacker | None = None) -> Flight:
    path = write_mission(directory, FAST)
    during = None if attacker is None else attacker.tick
    return asyncio.run(
        fly_in_memory(path, Flavour.PX4, out=directory, mangle=attacker, during=during)
    )


@pytest.fixture(scope="module")
def clean(tmp_path_factory: pytest.TempPathFactory) -> Flight:
    return _fly(tmp_path_factory.mktemp("clean"))


def test_a_second_sensor_at_ten_times_the_field_changes_nothing(
    clean: Flight, tmp_path: Path
) -> None:
    attacker = Attacker(("spoofed",), flavour=Flavour.PX4, count=1000, start_s=15.0)
    flight = _fly(tmp_path, attacker)
    assert attacker.done() and attacker.last_reading > 0
    assert_done(flight)
    flown, reference = (flight_hausdorff_m(f.mission, f.outcome) for f in (flight, clean))
    assert abs(flown - reference) <= NOISE_M, (flown, reference)
    assert flight.summary["messages_ignored"]["other_sender"] == 1000
    assert flight.summary["link"]["other_senders"] == {"1/159": 1000}
    assert max(v for _, _, v in flight.outcome.path) < 5 * max(v for _, _, v in clean.outcome.path)


def test_another_vehicle_on_the_link_never_steers(clean: Flight, tmp_path: Path) -> None:
    attacker = Attacker(("other_vehicle",), flavour=Flavour.PX4, count=1500, start_s=15.0)
    flight = _fly(tmp_path, attacker)
    assert attacker.done()
    assert_done(flight)
    assert flight.outcome.estimate is not None and clean.outcome.estimate is not None
    assert flight.outcome.path == clean.outcome.path  # every reading taken, the same
    flown, reference = (flight_hausdorff_m(f.mission, f.outcome) for f in (flight, clean))
    assert abs(flown - reference) <= NOISE_M
    assert flight.summary["link"]["other_senders"] == {"2/1": 1000, "2/158": 500}
    assert flight.summary["messages_ignored"]["other_sender"] == 500
