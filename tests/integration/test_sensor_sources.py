"""``companion demo`` flown from each sensor source ends as the MAVLink source does (issue 34).

The fake autopilot's simulated detector is played to the companion as the
real device would be (``companion.sensors.rehearsal``): one line a reading on
a pseudo-terminal pair that the source opens with pyserial, or on a TCP
socket on 127.0.0.1; RealTimeData records in the RadiaCode's protocol that
the ``radiacode`` library reads out and decodes. In lockstep each reading
reaches the intake at the same autopilot time on every host, so each of
these flights is one flight, whatever the host's speed: the figures below
are fixed numbers, not samples.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from harness import write_mission

import companion.flight.rehearsal
from companion.config import load_mission
from companion.flight import demo
from companion.sensors.rehearsal import Rehearsal, rehearsal_for

pytestmark = pytest.mark.xdist_group("made_demo")  # against make demo's MAVLink flight

SOURCES = {
    "lines-pty": {"kind": "lines", "port": "/dev/ttyUSB0", "baud_rate": 115200,
                  "regex": r"(?P<value>[-+0-9.eE]+|nan)"},
    "lines-tcp": {"kind": "lines", "tcp": "127.0.0.1:4001", "json_field": "rad.counts"},
    "radiacode": {"kind": "radiacode"},
}  # fmt: skip
UNPLUG_AT_MS = 25_000  # mid-loop: tracking runs from about 14 s to 40 s of the demo


def _demo_with(tmp_path: Path, source: dict[str, Any], speedup: float = 200.0) -> dict[str, Any]:
    path = write_mission(tmp_path / "mission", {"sensor": {"source": source}}, base="demo.yaml")
    _, summary = demo(path, load_mission(path), tmp_path / "out", flavour="px4", speedup=speedup)
    return summary


def _records(tmp_path: Path, kind: str) -> list[dict[str, Any]]:
    """The flight record's lines of one kind."""
    lines = (tmp_path / "out" / "flight.jsonl").read_text().splitlines()
    return [r for r in map(json.loads, lines) if r["kind"] == kind]


@pytest.mark.parametrize("name", list(SOURCES))
def test_a_demo_from_each_source_ends_done_as_the_mavlink_source_does(
    tmp_path: Path, name: str, made_demo: Any
) -> None:
    mavlink = made_demo.summary
    summary = _demo_with(tmp_path, SOURCES[name])
    assert summary["outcome"] == "done", summary["failsafe"]
    assert summary["hausdorff_m"] <= 1.2 * mavlink["hausdorff_m"]
    # the same loop: as many readings, the same region
    assert summary["samples"] == pytest.approx(mavlink["samples"], rel=0.05)
    assert summary["boundary_area_m2"] == pytest.approx(mavlink["boundary_area_m2"], rel=0.05)
    # every reading came in through the source and was recorded: none from MAVLink
    readings = _records(tmp_path, "reading")
    assert len(readings) >= summary["readings_accepted"] > 200
    assert set(summary["readings_rejected"]) <= {"unplaced", "no_position_yet"}


@pytest.mark.xdist_group("sensor_sources")  # make demo's flight not needed: another worker
def test_the_radiacode_demo_is_one_flight_at_any_speed(tmp_path: Path) -> None:
    """Its device is read on wall time, and the flight waits for each record in lockstep."""
    slow = _demo_with(tmp_path / "5x", SOURCES["radiacode"], speedup=5.0)
    fast = _demo_with(tmp_path / "200x", SOURCES["radiacode"], speedup=200.0)
    for key in ("outcome", "samples", "readings_accepted", "flight_time_s", "hausdorff_m"):
        assert slow[key] == fast[key], key


@pytest.mark.xdist_group("sensor_sources")
@pytest.mark.parametrize("name", ["lines-pty", "radiacode"])
def test_a_device_unplugged_mid_loop_goes_silent_and_the_failsafe_brings_it_home(
    tmp_path: Path, name: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    stand_ins: list[Rehearsal] = []

    def unplugged_mid_loop(sensor: Any) -> Rehearsal | None:
        stand_in = rehearsal_for(sensor)
        assert stand_in is not None
        feed = stand_in._feed

        def feed_until_unplugged(time_boot_ms: int, value: float) -> bool:
            if time_boot_ms >= UNPLUG_AT_MS and not stand_in.unplugged:
                stand_in.unplug()  # the cable pulled: the source's next read fails
            return not stand_in.unplugged and feed(time_boot_ms, value)

        stand_in._feed = feed_until_unplugged  # type: ignore[method-assign]
        stand_ins.append(stand_in)
        return stand_in

    monkeypatch.setattr(companion.flight.rehearsal, "rehearsal_for", unplugged_mid_loop)
    summary = _demo_with(tmp_path, SOURCES[name])
    assert stand_ins[0].unplugged
    assert summary["outcome"] == "aborted"
    assert summary["failsafe"].startswith("sensor_silent: "), summary["failsafe"]
    events = "\n".join(e["text"] for e in _records(tmp_path, "event"))
    assert "opening it again" in events and "sensor silent: holding position" in events
    # what was measured before is kept: the readings, and the loop so far as a line
    assert summary["samples"] > 40
    assert (tmp_path / "out" / "boundary_partial.geojson").exists()
    assert not (tmp_path / "out" / "boundary.geojson").exists()
