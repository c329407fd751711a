"""Each failsafe, driven by the fake autopilot's fault injection, in memory on the fake clock.

The paper scene 2 mission is flown with one fault each (faults at t = 80 s
and later: the middle of the loop, see ``harness.FAST``).
Assertions are on the outcome, the flight record and what crossed the wire.
"""

from __future__ import annotations

import asyncio
import csv
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from harness import (
    FAST,
    Flight,
    assert_aborted,
    assert_done,
    faults,
    fly_in_memory,
    heartbeat_modes,
    merge,
    setpoints_m,
    write_mission,
)
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.mission.flight_outputs import write_flight_outputs
from companion.mission.phases import MissionPhase
from companion.mission.record import read_records
from fakeautopilot.modes import Flavour, FlightMode

DEG_E7_M = 0.012  # a degE7 on the wire, in metres (latitude)
CONTROL = {Flavour.PX4: FlightMode.OFFBOARD, Flavour.ARDUPILOT: FlightMode.GUIDED}


def first_mode_change_after(flight: Flight, flavour: Flavour, t0: float) -> float:
    """When the companion was first sent a heartbeat out of its mode, after ``t0`` [s]."""
    return next(t for t, mode in heartbeat_modes(flight) if t > t0 and mode is not CONTROL[flavour])


def assert_nothing_commanded_after(flight: Flight, t0: float) -> None:
    """No setpoint and no command went up to the vehicle after ``t0`` [s]."""
    after = [m.get_type() for t, m in flight.wire.up if t > t0]
    assert not [kind for kind in after if kind.startswith("SET_POSITION_TARGET")]
    assert not [kind for kind in after if kind in ("COMMAND_LONG", "COMMAND_INT", "SET_MODE")]


async def fly(tmp_path: Path, flavour: Flavour, overrides: dict[str, Any], **kwargs: Any) -> Flight:
    return await fly_in_memory(write_mission(tmp_path, overrides), flavour, out=tmp_path, **kwargs)


async def fly_px4_through_a_blackout(tmp_path: Path, duration_s: float) -> Flight:
    """The FAST mission on PX4, the link silent both ways from t = 80 s for ``duration_s``."""
    blackout = faults(link={"blackouts": [{"start_s": 80, "duration_s": duration_s}]})
    return await fly(tmp_path, Flavour.PX4, merge(FAST, blackout))


@pytest.mark.parametrize("flavour", list(Flavour))
async def test_pilot_takeover_mid_loop_stops_every_setpoint_and_command(
    tmp_path: Path, flavour: Flavour
) -> None:
    takeover = faults(pilot_takeovers=[{"at_s": 80, "mode": "position"}])
    flight = await fly(tmp_path, flavour, merge(FAST, takeover), watch_downlink=True)
    assert_aborted(flight, "pilot_takeover")
    # on the wire: the first heartbeat the companion got that shows the pilot's mode ...
    seen = first_mode_change_after(flight, flavour, 79.5)
    assert seen < 81.5
    # ... and nothing that commands the vehicle after it: no setpoint, no command
    assert_nothing_commanded_after(flight, seen)
    assert flight.fake.vehicle.mode is FlightMode.POSITION  # still the pilot's
    assert flight.outcome.estimate is None or len(flight.outcome.path) > 0


@pytest.mark.parametrize("flavour", list(Flavour))
async def test_the_autopilots_own_failsafe_is_reported_as_its_not_the_pilots(
    tmp_path: Path, flavour: Flavour
) -> None:
    """GPS lost mid-loop: the autopilot lands by itself and says so (STATUSTEXT CRITICAL)."""
    lost = faults(gps_loss=[{"start_s": 80, "duration_s": 60}])
    flight = await fly(tmp_path, flavour, merge(FAST, lost), watch_downlink=True)
    assert_aborted(flight, "autopilot_failsafe")
    assert "GPS lost" in str(flight.outcome.failsafe)
    assert not any("pilot took over" in e for e in flight.outcome.events)
    assert_nothing_commanded_after(flight, first_mode_change_after(flight, flavour, 79.5))
    assert flight.fake.vehicle.mode is FlightMode.LAND  # still the autopilot's
    assert len(flight.outcome.path) > 20  # every reading kept


def _without_statustext(chunk: bytes) -> list[bytes]:
    """The radio loses every STATUSTEXT (MAVLink 2, message id 253) and nothing else."""
    if len(chunk) >= 10 and chunk[0] == 0xFD and int.from_bytes(chunk[7:10], "little") == 253:
        return []
    return [chunk]


@pytest.mark.parametrize("flavour", list(Flavour))
async def test_gps_lost_with_its_alert_lost_too_is_the_autopilots_failsafe_not_the_pilot(
    tmp_path: Path, flavour: Flavour
) -> None:
    """On a lossy radio the "GPS lost" STATUSTEXT may never come (the soak: 4 of 60 missions
    called it a pilot takeover). GPS_RAW_INT's fix type says what happened all the same."""
    lost = faults(gps_loss=[{"start_s": 80, "duration_s": 60}])
    flight = await fly(
        tmp_path, flavour, merge(FAST, lost), watch_downlink=True, mangle=_without_statustext
    )
    assert_aborted(flight, "autopilot_failsafe")
    assert "GPS fix lost" in str(flight.outcome.failsafe)
    assert not any("pilot took over" in e for e in flight.outcome.events)
    assert_nothing_commanded_after(flight, first_mode_change_after(flight, flavour, 79.5))
    assert flight.fake.vehicle.mode is FlightMode.LAND


@pytest.mark.parametrize("flavour", list(Flavour))
async def test_battery_low_returns_and_ends_aborted_with_the_outputs(
    tmp_path: Path, flavour: Flavour
) -> None:
    flight = await fly(
        tmp_path,
        flavour,
        merge(FAST, faults(battery_drops=[{"at_s": 90, "remaining_fraction": 0.2}])),
    )
    assert_aborted(flight, "battery_reserve")
    rtl = flight.wire.commands(mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH)
    assert rtl and 90 < rtl[0][0] < 93
    assert not flight.fake.vehicle.armed
    assert math.dist(flight.fake.vehicle.mission_xy_m(), (0.0, 0.0)) < 0.5  # home
    summary, written = write_flight_outputs(tmp_path / "out", flight.mission, flight.outcome)
    assert summary["outcome"] == "aborted" and summary["samples"] > 20
    # the loop did not close: what it followed of the boundary is kept, as a line
    assert flight.outcome.estimate is None and flight.outcome.partial is not None
    assert {p.name for p in written} >= {
        "path_local.csv", "summary.json", "boundary_partial_local.csv", "boundary_partial.geojson"
    }  # fmt: skip
    assert "boundary.geojson" not in {p.name for p in written}
    assert summary["partial_boundary_length_m"] > 2.0
    assert any("no closed boundary: keeping the" in e for e in flight.outcome.events)
    ends = [line for line in flight.record_path.read_text().splitlines() if '"end"' in line]
    assert len(ends) == 1 and "battery_reserve" in ends[0]


async def test_link_blackout_longer_than_px4s_offboard_loss_ends_the_mission(
    tmp_path: Path,
) -> None:
    """PX4 leaves OFFBOARD when the stream stops; once the link is back the companion sees it."""
    flight = await fly_px4_through_a_blackout(tmp_path, 6.0)
    assert_aborted(flight, "link_lost")
    assert "left OFFBOARD" in str(flight.outcome.failsafe)
    assert [t for t, _ in flight.wire.setpoints() if t > 84] == []  # never fights the failsafe
    assert len(flight.outcome.path) > 20  # every reading kept


async def test_a_short_blackout_that_ends_px4s_offboard_is_not_called_a_pilot_takeover(
    tmp_path: Path,
) -> None:
    """2 s: past PX4's offboard timeout (1 s), short of the link failsafe's (3 s).

    The autopilot's own alert went in the blackout too; the heartbeat after it
    shows Hold. The record must say the autopilot left, not that a pilot did.
    """
    flight = await fly_px4_through_a_blackout(tmp_path, 2.0)
    assert_aborted(flight, "autopilot_failsafe")
    assert "without a link" in str(flight.outcome.failsafe)
    assert not any("pilot took over" in e for e in flight.outcome.events)
    assert [t for t, _ in flight.wire.setpoints() if t > 83] == []  # never fights the failsafe
    assert len(flight.outcome.path) > 20  # every reading kept


@pytest.mark.parametrize("flavour", list(Flavour))
async def test_a_sensor_never_heard_aborts_on_time_from_the_start_of_acquire(
    tmp_path: Path, flavour: Flavour
) -> None:
    """Switched off from the start: silent from acquire on, not waited for until the battery."""
    off = faults(sensor={"dropouts": [{"start_s": 0, "duration_s": 100000}]})
    flight = await fly(tmp_path, flavour, merge(FAST, off))
    assert_aborted(flight, "sensor_silent")
    f = flight.mission.mission.failsafes
    waited_s = f.sensor_timeout_s + f.sensor_hold_s
    assert str(flight.outcome.failsafe).endswith(
        f"sensor: no reading in {waited_s:g} s (check the sensor's link and component id 158)"
    )
    acquire_t = next(
        r["t"] for r in read_records(flight.record_path) if r.get("phase") == "acquire"
    )
    rtl = flight.wire.commands(mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH)
    assert rtl and rtl[0][0] == pytest.approx(acquire_t + waited_s, abs=1.0)
    assert flight.outcome.counters.get("readings_accepted", 0) == 0
    assert not flight.fake.vehicle.armed


async def test_a_long_sensor_dropout_aborts_and_returns(tmp_path: Path) -> None:
    flight = await fly(
        tmp_path,
        Flavour.ARDUPILOT,
        merge(FAST, faults(sensor={"dropouts": [{"start_s": 80, "duration_s": 60}]})),
    )
    assert_aborted(flight, "sensor_silent")
    f = flight.mission.mission.failsafes
    rtl = flight.wire.commands(mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH)
    assert rtl and rtl[0][0] == pytest.approx(80 + f.sensor_timeout_s + f.sensor_hold_s, abs=1.0)
    assert not flight.fake.vehicle.armed


async def test_no_target_is_ever_sent_outside_a_polygon_fence(tmp_path: Path) -> None:
    top_y_m = 3.0  # the boundary reaches y = 3.29 m: the fence cuts its top off
    fence = {"kind": "polygon", "vertices_m": [[-5, -5], [6, -5], [6, top_y_m], [-5, top_y_m]]}
    flight = await fly(tmp_path, Flavour.PX4, merge(FAST, {"mission": {"geofence": fence}}))
    assert flight.outcome.phase is MissionPhase.DONE, flight.outcome.events
    assert flight.summary["geofence_clamps"] > 5
    points = setpoints_m(flight)
    assert len(points) > 500
    assert max(y for _, _, y in points) <= top_y_m + DEG_E7_M
    assert max(y for _, _, y in points) > top_y_m - 0.2  # it did fly along the fence
    assert any("geofence" in e for e in flight.outcome.events)


async def test_no_target_is_ever_sent_outside_a_circle_fence_not_even_a_hold(
    tmp_path: Path,
) -> None:
    """Home lies outside this fence: the hold point after take-off must be fenced too."""
    center, radius = (1.45, 2.0), 2.3  # holds the whole boundary, not home (2.47 m away)
    fence = {"kind": "circle", "center_m": list(center), "radius_m": radius}
    flight = await fly(tmp_path, Flavour.PX4, merge(FAST, {"mission": {"geofence": fence}}))
    assert flight.outcome.phase is MissionPhase.DONE, flight.outcome.events
    points = setpoints_m(flight)
    assert len(points) > 500
    worst = max(math.dist((x, y), center) for _, x, y in points)
    assert worst <= radius + DEG_E7_M


# -- faults a mission rides out: two flights, several independent faults each --


@pytest.fixture(scope="module")
def px4_rides_out(tmp_path_factory: pytest.TempPathFactory) -> Flight:
    """PX4: the first arm denied, 10 % garbage readings, the sensor silent at 80-86 s."""
    directory = tmp_path_factory.mktemp("px4_rides_out")
    denial = [{"command": "COMPONENT_ARM_DISARM", "count": 1, "result": "TEMPORARILY_REJECTED"}]
    sensor = {"garbage_probability": 0.1, "dropouts": [{"start_s": 80, "duration_s": 6}]}
    overrides = merge(FAST, faults(deny_commands=denial, sensor=sensor))
    overrides["sensor"] = {"valid_range": [0.0, 5000.0]}  # a spike is 50x the reading + 50
    path = write_mission(directory, overrides)
    return asyncio.run(fly_in_memory(path, Flavour.PX4, out=directory))


@pytest.fixture(scope="module")
def ardupilot_rides_out(tmp_path_factory: pytest.TempPathFactory) -> Flight:
    """ArduPilot: 20 % of packets lost each way, and a 6 s blackout at 80 s."""
    directory = tmp_path_factory.mktemp("ardupilot_rides_out")
    link = {
        "loss_up_probability": 0.2,
        "loss_down_probability": 0.2,
        "blackouts": [{"start_s": 80, "duration_s": 6}],
    }
    path = write_mission(directory, merge(FAST, faults(link=link)))
    return asyncio.run(fly_in_memory(path, Flavour.ARDUPILOT, out=directory))


def test_a_denied_arm_is_retried_and_the_mission_flies(px4_rides_out: Flight) -> None:
    flight = px4_rides_out
    assert_done(flight)
    arm = mavlink.MAV_CMD_COMPONENT_ARM_DISARM
    arms = [m for _, m in flight.wire.commands(arm) if m.param1 == 1]
    assert len(arms) == 2
    assert any("arm attempt 1 refused" in e for e in flight.outcome.events)


def test_garbage_readings_are_rejected_and_counted_and_the_mission_completes(
    px4_rides_out: Flight,
) -> None:
    flight = px4_rides_out
    assert_done(flight)
    rejected = flight.summary["readings_rejected"]
    kinds = ("nan", "negative", "out_of_range")
    assert all(rejected[kind] > 10 for kind in kinds), rejected
    # A spike that lands inside valid_range looks like a real reading: only the
    # garbage the range can tell (NaN, negative, spikes above it) must be rejected.
    high = 5000.0
    rejectable = 0
    for record in flight.fake.fault_log:
        if record.kind == "sensor_garbage":
            kind, change = record.detail.split(": ")
            value = float(change.split(" -> ")[1])
            rejectable += kind != "spike" or value > high
    assert 0.9 * rejectable <= sum(rejected[kind] for kind in kinds) <= rejectable
    assert all(0 <= v < 5000 for _, _, v in flight.outcome.path)


def test_a_short_sensor_dropout_holds_then_resumes(px4_rides_out: Flight) -> None:
    flight = px4_rides_out
    assert_done(flight)
    events = flight.outcome.events
    assert any(e.startswith("sensor silent") for e in events)
    assert any(e.startswith("sensor back") for e in events)
    # silent from 80 to 86 s; a reading right at 86 s may move the target at once
    held = [(x, y) for t, x, y in setpoints_m(flight) if 83.5 < t < 85.9]
    assert held and max(math.dist(held[0], p) for p in held) < 1e-6  # holding one point


def test_link_blackout_stops_streaming_and_recovers(ardupilot_rides_out: Flight) -> None:
    """ArduPilot holds its last guided target through a blackout; the mission resumes."""
    flight = ardupilot_rides_out
    assert_done(flight)
    events = flight.outcome.events
    lost = [e for e in events if e.startswith("link lost")]
    assert len(lost) == 1  # the blackout, and only it
    assert any(e.startswith("link back") for e in events)
    timeout = flight.mission.mission.failsafes.link_timeout_s
    quiet = [t for t, _ in flight.wire.setpoints() if 80 + timeout + 0.2 < t < 86]
    assert quiet == []  # stopped streaming while nothing came
    assert [t for t, _ in flight.wire.setpoints() if t > 86.5]  # and resumed


def test_twenty_percent_packet_loss_both_ways_still_completes_on_ardupilot(
    ardupilot_rides_out: Flight,
) -> None:
    flight = ardupilot_rides_out
    assert_done(flight)
    counts = flight.fake.fault_counts
    assert counts["loss_up"] > 100 and counts["loss_down"] > 100


async def test_twenty_percent_packet_loss_both_ways_still_completes_on_px4(
    tmp_path: Path,
) -> None:
    loss = {"loss_up_probability": 0.2, "loss_down_probability": 0.2}
    flight = await fly(tmp_path, Flavour.PX4, merge(FAST, faults(link=loss)))
    assert_done(flight)
    assert flight.fake.fault_counts["loss_up"] > 100 and flight.fake.fault_counts["loss_down"] > 100
    # three heartbeats in a row go missing now and then: that is not a lost link
    assert not [e for e in flight.outcome.events if e.startswith("link lost")]


async def test_the_time_budget_ends_tracking_estimates_and_returns(tmp_path: Path) -> None:
    flight = await fly(tmp_path, Flavour.PX4, merge(FAST, {"mission": {"time_budget_s": 50.0}}))
    assert_aborted(flight, "time_budget")
    assert flight.outcome.failsafe is not None and flight.outcome.failsafe.returns
    rtl = flight.wire.commands(mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH)
    transit = next(t for t, _ in flight.wire.setpoints())  # the budget runs from the transit
    assert rtl and transit + 50.0 < rtl[0][0] < transit + 50.0 + 3.0
    assert not flight.fake.vehicle.armed
    assert len(flight.outcome.path) > 10  # what was measured is kept


async def test_a_contour_loop_cut_short_by_the_battery_keeps_the_boundary_it_followed(
    tmp_path: Path,
) -> None:
    """Through MAVLink the battery ends the demo's loop half-way round: the stretch
    flown is kept as a line on the true boundary, with its band."""
    from companion.evaluation import resample_polyline
    from fakeautopilot.field import RadiationField

    drop = faults(battery_drops=[{"at_s": 22, "remaining_fraction": 0.2}])
    flight = await fly_in_memory(
        write_mission(tmp_path, drop, base="demo.yaml"), Flavour.PX4, out=tmp_path
    )
    assert_aborted(flight, "battery_reserve")
    outcome = flight.outcome
    assert outcome.estimate is None and outcome.partial is not None
    partial = outcome.partial
    assert outcome.beta is not None and partial.half_width_m is not None
    truth = RadiationField.from_config(flight.mission.sim.field).truth_boundary(
        outcome.beta, near_m=flight.mission.mission.start_m
    )
    dense = resample_polyline(truth, 0.01)
    off_m = np.array([np.min(np.hypot(*(dense - q).T)) for q in partial.line_m])
    assert partial.length_m > 3.0 and off_m.max() < 0.15
    # the band written (the field's, widened by the 1 cm GNSS's 2 sigma) holds most of
    # the truth: 70 %, less than a closed loop's, whose model sees the region all round
    write_flight_outputs(tmp_path / "out", flight.mission, outcome)
    with (tmp_path / "out" / "boundary_partial_local.csv").open() as fh:
        written = np.array(list(csv.reader(fh))[1:], dtype=float)
    np.testing.assert_allclose(written[:, :2], partial.line_m, atol=1e-6)
    assert np.all(written[:, 2] > partial.half_width_m)
    assert np.mean(off_m <= written[:, 2]) > 0.65
    # replayed from its record, the same line comes out
    from companion.flight import replay

    summary = replay(flight.record_path, tmp_path / "replay")
    assert summary["partial_boundary_length_m"] == pytest.approx(partial.length_m, rel=1e-9)
    assert (tmp_path / "replay" / "boundary_partial.geojson").exists()
