"""A whole paper-scene flight in memory (PX4): the wire, the sensor's echo, the outputs, replay.

One flight (module fixture, a few seconds of CPU on the fake clock) is
looked at from several sides.
"""

from __future__ import annotations

import asyncio
import csv
import json
import math
import random
import re
from pathlib import Path

import numpy as np
import pytest
from harness import FAST, Flight, assert_done, fly_in_memory, merge, write_mission
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.cli import main
from companion.flight import outcome_exit_code
from companion.mavlink.setpoint import POSITION_ONLY_TYPE_MASK
from companion.mission.flight_outputs import write_flight_outputs
from companion.mission.phases import MissionPhase
from fakeautopilot.modes import Flavour


@pytest.fixture(scope="module")
def flight(tmp_path_factory: pytest.TempPathFactory) -> Flight:
    directory = tmp_path_factory.mktemp("px4")
    path = write_mission(directory)
    return asyncio.run(fly_in_memory(path, Flavour.PX4, out=directory, watch_downlink=True))


def test_the_paper_scene_is_flown_from_takeoff_to_landing(flight: Flight) -> None:
    outcome = flight.outcome
    assert outcome.phase is MissionPhase.DONE, outcome.events
    assert outcome.failsafe is None
    assert outcome.status is not None and outcome.status.state.value == "closed"
    assert outcome_exit_code(outcome) == 0
    assert not flight.fake.vehicle.armed  # landed and disarmed at home
    assert math.dist(flight.fake.vehicle.mission_xy_m(), (0.0, 0.0)) < 0.5
    phases = [json.loads(line) for line in flight.record_path.read_text().splitlines()]
    flown = [r["phase"] for r in phases if r["kind"] == "phase"]
    assert flown == [
        "preflight", "arm", "takeoff", "transit", "acquire", "track", "estimate", "return", "done"
    ]  # fmt: skip


def test_the_summary_tells_the_tracked_path_from_the_whole_flights(
    flight: Flight, tmp_path: Path
) -> None:
    """The path over the true perimeter is the tracking's, as offline and in the
    benchmarks, not the whole flight's with its transit and return."""
    from fakeautopilot.field import RadiationField

    assert flight.outcome.beta is not None
    truth = RadiationField.from_config(flight.mission.sim.field).truth_boundary(
        flight.outcome.beta, near_m=flight.mission.mission.start_m
    )
    summary, _ = write_flight_outputs(tmp_path, flight.mission, flight.outcome, truth_m=truth)
    tracked, whole = summary["tracked_path_length_m"], summary["path_length_m"]
    start = flight.mission.mission.start_m
    assert tracked + 2 * math.hypot(*start) < whole + 1.0  # transit there and back at least
    assert summary["perimeter_ratio"] == pytest.approx(tracked / summary["true_perimeter_m"])
    assert 1.0 < summary["perimeter_ratio"] < 3.0


def test_setpoints_on_the_wire_are_position_only_at_the_mission_altitude(flight: Flight) -> None:
    setpoints = flight.wire.setpoints()
    assert len(setpoints) == flight.summary["setpoints_sent"] > 500
    for _, msg in setpoints:
        assert msg.type_mask == POSITION_ONLY_TYPE_MASK
        assert msg.coordinate_frame == mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
        assert msg.alt == pytest.approx(flight.mission.mission.altitude_m)
        assert (msg.target_system, msg.target_component) == (1, 1)


def test_the_stream_keeps_px4_offboard_alive(flight: Flight) -> None:
    """No gap in the stream longer than COM_OF_LOSS_T (1 s) while the vehicle is ours."""
    times = [t for t, _ in flight.wire.setpoints()]
    landing = next(t for t, m in flight.wire.commands(mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH))
    gaps = np.diff([t for t in times if t < landing])
    assert gaps.max() < 0.5
    assert flight.summary["reading_to_setpoint_median_s"] < 0.2


def test_px4_echo_of_the_sensor_is_ignored_not_counted_twice(flight: Flight) -> None:
    wire, summary = flight.wire, flight.summary
    from_sensor = wire.down_counts[("NAMED_VALUE_FLOAT", 158)]
    echoes = wire.down_counts[("NAMED_VALUE_FLOAT", 1)]
    assert echoes > 50 and from_sensor > 5 * echoes / 2  # PX4 re-emits at 1 Hz on a GCS link
    rejected = sum(summary["readings_rejected"].values())
    assert summary["readings_accepted"] + rejected <= from_sensor
    assert summary["readings_accepted"] >= 0.95 * from_sensor
    assert summary["readings_rejected"].get("duplicate", 0) == 0
    assert 0.95 * echoes <= summary["messages_ignored"]["echo"] <= echoes


def test_every_reading_fed_is_placed_where_the_vehicle_was(flight: Flight) -> None:
    """Step mode: each measurement is taken settled at its target."""
    records = [json.loads(line) for line in flight.record_path.read_text().splitlines()]
    target = None
    errors = []
    for r in records:
        if r["kind"] == "status":
            target = r["target_m"]
        elif r["kind"] == "measurement":
            assert target is not None
            errors.append(math.dist(target, r["xy_m"]))
    assert len(errors) == flight.summary["samples"]
    # settled at rest, judged on positions after the target was set: well inside
    # the 0.1 m tolerance (measuring on arrival gave p90 7 cm)
    assert max(errors) <= 0.5 * flight.mission.mission.settle_tolerance_m
    assert float(np.percentile(errors, 90)) < 0.03


def test_outputs_and_replay_reproduce_the_estimate(flight: Flight, tmp_path: Path) -> None:
    summary, written = write_flight_outputs(tmp_path / "flight", flight.mission, flight.outcome)
    names = {p.name for p in written}
    assert {"boundary_local.csv", "boundary.geojson", "path_local.csv", "summary.json"} <= names
    out = tmp_path / "replayed"
    assert main(["replay", str(flight.record_path), "--out", str(out)]) == 0
    replayed = json.loads((out / "summary.json").read_text())
    assert replayed["samples"] == summary["samples"]
    assert replayed["status"] == "closed"
    assert replayed["beta"] == pytest.approx(flight.outcome.beta)
    with (out / "boundary_local.csv").open() as fh:
        ring = np.array([row for row in csv.reader(fh)][1:], dtype=float)
    assert flight.outcome.estimate is not None
    np.testing.assert_allclose(ring, flight.outcome.estimate.ring_m, atol=1e-6)  # CSV digits
    flown = (tmp_path / "flight" / "boundary_local.csv").read_text()
    assert (out / "boundary_local.csv").read_text() == flown


def test_check_prints_the_resolved_mission_and_a_fair_flight_time(
    flight: Flight, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["check", str(flight.mission_path)]) == 0
    short = capsys.readouterr().out
    assert "# resolved mission" not in short and len(short.splitlines()) < 12
    assert main(["check", str(flight.mission_path), "--resolved"]) == 0
    text = capsys.readouterr().out
    assert text.startswith("# resolved mission (every default filled in)")
    assert "settle_tolerance_m: 0.1" in text and "method: adaptive_ekf" in text  # defaults
    assert "geofence: none" in text
    found = re.search(r"estimated flight: (\d+) s, fits in", text)
    assert found is not None
    estimated_s = float(found.group(1))
    assert 0.8 < estimated_s / flight.outcome.flight_time_s < 1.25


async def test_a_whole_flight_through_a_radio_that_splits_frames_and_adds_noise(
    tmp_path: Path,
) -> None:
    """The codec fed badly end to end: every autopilot frame arrives in pieces of 1 to 9
    bytes with random bytes in between, and the mission still flies as it does whole."""
    rng = random.Random(11)

    def radio(frame: bytes) -> list[bytes]:
        noisy = bytes(rng.randrange(256) for _ in range(rng.randrange(4))) + frame
        pieces, i = [], 0
        while i < len(noisy):
            n = rng.randrange(1, 10)
            pieces.append(noisy[i : i + n])
            i += n
        return pieces

    path = write_mission(tmp_path, FAST)
    flight = await fly_in_memory(path, Flavour.ARDUPILOT, out=tmp_path, mangle=radio)
    assert_done(flight)
    assert flight.summary["readings_accepted"] > 400
    stats = flight.codec_stats
    assert stats.skipped_bytes > 10_000 and stats.messages > 5_000 and stats.bad_frames > 0


def test_the_compute_time_is_counted_apart_from_the_flight(flight: Flight) -> None:
    # the benchmarks take the tracker's compute out of a sped-up flight's time
    summary = flight.summary
    assert 0.0 <= summary["step_compute_s"] <= summary["compute_s"]
    assert summary["compute_s"] < flight.outcome.flight_time_s


def test_a_flight_with_second_looks_flies_them_slower_says_so_and_keeps_a_simple_boundary(
    tmp_path: Path,
) -> None:
    # the lobes mission's own start: the loop cuts across the middle, and second
    # looks fly back, at half the cruise speed, to the lobes it missed; the
    # estimate is the field model's level set of every reading
    from companion.estimation import ring_crossings

    path = write_mission(tmp_path, {"mission": {"altitude_m": 2.0}}, base="scene-lobes.yaml")
    flight = asyncio.run(fly_in_memory(path, Flavour.PX4, out=tmp_path))
    assert_done(flight)
    assert flight.summary["estimate_from"] == "level set"
    assert any(event.startswith("second look 1: to the stretch") for event in flight.outcome.events)
    assert any("second look" in event and "level set" in event for event in flight.outcome.events)
    # the runner holds the carrot to the tracker's speed: half of cruise on the looks
    cruise = flight.mission.mission.cruise_speed_m_s
    speeds = np.array([math.hypot(m.vx, m.vy) for _, m in flight.wire.setpoints()])
    assert speeds.max() <= cruise + 1e-6
    assert np.sum(np.abs(speeds - 0.5 * cruise) < 0.01) > 50
    assert flight.outcome.estimate is not None
    assert ring_crossings(flight.outcome.estimate.ring_m) == 0
    write_flight_outputs(tmp_path / "out", flight.mission, flight.outcome)
    saved = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert "second look" in saved["estimate_note"]
    assert saved["second_look"]["looks"] >= 1
    geo = json.loads((tmp_path / "out" / "boundary.geojson").read_text())
    assert geo["features"][0]["properties"]["estimate_from"] == "level set"


async def test_a_plain_gnss_moves_the_map_by_its_error_and_the_band_says_by_how_much(
    tmp_path: Path,
) -> None:
    """The demo flown on a 0.3 m GNSS (GPS_RAW_INT h_acc 300 mm): every reading is placed
    where the autopilot thinks it was, so the estimate is off by the vehicle's own error,
    far beyond the field's band; the band written, widened by 2 x h_acc, holds the truth,
    and a replay of the record writes the same."""
    from companion.simulation import band_coverage
    from fakeautopilot.field import RadiationField

    gnss = {"sim": {"vehicle": {"gps_accuracy_m": 0.3, "gps_error_seed": 2}}}
    flight = await fly_in_memory(
        write_mission(tmp_path, gnss, base="demo.yaml"), Flavour.PX4, out=tmp_path
    )
    assert_done(flight)
    assert flight.outcome.beta is not None
    truth = RadiationField.from_config(flight.mission.sim.field).truth_boundary(
        flight.outcome.beta, near_m=flight.mission.mission.start_m
    )
    summary, _ = write_flight_outputs(
        tmp_path / "out", flight.mission, flight.outcome, truth_m=truth
    )
    assert summary["position_accuracy_m"] == 0.3
    field_m, band_m = summary["band_field_half_width_mean_m"], summary["band_half_width_mean_m"]
    # (the field's band is wider than on a true GNSS, 0.05 m: the second look's readings,
    # taken later, were placed by an error that had drifted since the loop's)
    assert field_m < 0.25 < summary["hausdorff_m"]
    assert band_m == pytest.approx(math.hypot(field_m, 0.6), rel=0.05)
    # the receiver's error drifts during the loop and bends the map: the area is
    # off by more than the field's band, and the band written spans the true one
    assert summary["boundary_area_inner_m2"] < summary["true_area_m2"]
    assert summary["true_area_m2"] < summary["boundary_area_outer_m2"]
    with (tmp_path / "out" / "boundary_band_local.csv").open() as fh:
        rows = list(csv.reader(fh))[1:]
    inner = np.array([(x, y) for ring, x, y in rows if ring == "inner"], dtype=float)
    outer = np.array([(x, y) for ring, x, y in rows if ring == "outer"], dtype=float)
    assert band_coverage(truth, inner, outer) > 0.9
    assert flight.outcome.estimate is not None and flight.outcome.estimate.inner_m is not None
    assert (
        band_coverage(truth, flight.outcome.estimate.inner_m, flight.outcome.estimate.outer_m) < 0.5
    )
    out = tmp_path / "replayed"
    assert main(["replay", str(flight.record_path), "--out", str(out)]) == 0
    replayed = json.loads((out / "summary.json").read_text())
    assert replayed["band_half_width_mean_m"] == pytest.approx(band_m, rel=1e-9)


async def test_a_map_that_does_not_follow_the_loop_flown_is_suspect_not_done(
    tmp_path: Path,
) -> None:
    """The demo on a 0.5 m GNSS whose error drifts over the loop: the same ground is read
    at places half a metre apart, and the field model's level set closes round a blob of
    0.3 m^2 that the loop flew past (the region is 7.6 m^2). Every point of it has a
    reading near it (``coverage`` passes), but 7-9 % of the loop's readings lie near it:
    ``follows_loop`` fails, the flight flies on round and then ends ``suspect``, exit 3,
    the failed check named and the partial line written, never a boundary called done."""
    gnss = {"sim": {"vehicle": {"gps_accuracy_m": 0.5, "gps_error_seed": 2}}}
    flight = await fly_in_memory(
        write_mission(tmp_path, gnss, base="demo.yaml"), Flavour.PX4, out=tmp_path
    )
    assert flight.outcome.label == "suspect"
    assert outcome_exit_code(flight.outcome) == 3
    summary, written = write_flight_outputs(tmp_path / "out", flight.mission, flight.outcome)
    quality = summary["quality"]
    assert quality["checks"]["follows_loop"] == "fail"
    assert quality["checks"]["coverage"] == "pass"  # the converse check alone does not see it
    assert all("follows_loop" in c["failed"] for c in quality["false_closures"])
    names = {p.name for p in written}
    assert "boundary_partial.geojson" in names and "boundary.geojson" not in names


async def test_no_output_holds_a_position_from_before_the_fix(tmp_path: Path) -> None:
    """ArduPilot sends GLOBAL_POSITION_INT at lat = lon = 0 until its EKF has a position.

    The companion is there from the autopilot's boot (a 6 s warm-up): those
    messages are counted and dropped, and no track, path or file holds them.
    """
    path = write_mission(tmp_path, merge(FAST, {"sim": {"vehicle": {"estimator_warmup_s": 6.0}}}))
    flight = await fly_in_memory(path, Flavour.ARDUPILOT, out=tmp_path)
    assert_done(flight)
    assert flight.summary["positions_before_fix"] > 5  # they came, and were not taken
    # the readings taken on the ground meanwhile are said to be that, not lost in flight
    assert flight.summary["readings_rejected"].get("no_position_yet", 0) > 0
    assert "unplaced" not in flight.summary["readings_rejected"]
    track = np.array(flight.outcome.track_m)
    assert np.abs(track).max() < 50.0  # the origin's metres, not 0 N 0 E's thousands of km
    assert flight.summary["path_length_m"] < 100.0
    write_flight_outputs(tmp_path / "out", flight.mission, flight.outcome)
    with (tmp_path / "out" / "path_local.csv").open() as fh:
        rows = list(csv.DictReader(line for line in fh if not line.startswith("#")))
    origin = flight.mission.origin
    assert rows and all(abs(float(r["lat_deg"]) - origin.lat_deg) < 0.01 for r in rows)
    assert all(abs(float(r["lon_deg"]) - origin.lon_deg) < 0.01 for r in rows)
