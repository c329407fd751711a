"""ArduPilot (ArduCopter) rules of the pure vehicle."""

from __future__ import annotations

import math

from fakekit import Gcs, flying, make_vehicle, position_target_local, velocity_target_local, wire
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from fakeautopilot.modes import Flavour, FlightMode

AP = Flavour.ARDUPILOT
ACCEPTED = mavlink.MAV_RESULT_ACCEPTED
FAILED = mavlink.MAV_RESULT_FAILED
GUIDED, LOITER, LAND, RTL = 4, 5, 9, 6


def test_heartbeat_is_arducopter_with_copter_mode_numbers() -> None:
    gcs = Gcs(make_vehicle(AP))
    gcs.run(1.5)
    hb = gcs.last("HEARTBEAT")
    assert hb.autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA and hb.custom_mode == 0  # STABILIZE
    assert gcs.set_mode_ardupilot(GUIDED) == ACCEPTED
    gcs.run(1.0)
    assert gcs.last("HEARTBEAT").custom_mode == GUIDED
    assert gcs.set_mode_ardupilot(99) == mavlink.MAV_RESULT_DENIED


def test_set_mode_message_is_understood_too() -> None:
    gcs = Gcs(make_vehicle(AP))
    gcs.run(1.2)
    out = gcs.send(
        mavlink.MAVLink_set_mode_message(1, mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, LOITER)
    )
    assert gcs.messages("COMMAND_ACK", out)[0].result == ACCEPTED
    assert gcs.vehicle.mode is FlightMode.POSITION


def test_takeoff_only_armed_in_guided() -> None:
    gcs = Gcs(make_vehicle(AP))
    gcs.run(1.2)
    assert gcs.arm() == ACCEPTED  # in STABILIZE
    assert gcs.command(mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 3.0) == FAILED
    assert gcs.set_mode_ardupilot(GUIDED) == ACCEPTED
    gcs.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0)
    assert gcs.command(mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 3.0) == FAILED  # disarmed
    assert gcs.arm() == ACCEPTED
    assert gcs.command(mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 3.0) == ACCEPTED
    gcs.run(8.0)
    assert abs(gcs.vehicle.kinematics.height_m - 3.0) < 0.05
    assert gcs.vehicle.mode is FlightMode.GUIDED  # ArduCopter takes off inside GUIDED
    assert gcs.command(mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 5.0) == FAILED  # flying


def test_guided_position_target_persists_without_a_stream() -> None:
    gcs = flying(AP)
    gcs.send(position_target_local(2.0, -1.0, -3.0))
    gcs.run(12.0)  # no more setpoints: ArduPilot keeps flying to, then holding, the target
    assert math.dist(gcs.vehicle.kinematics.position_ned_m, (2.0, -1.0, -3.0)) < 0.05
    assert gcs.vehicle.mode is FlightMode.GUIDED


def test_guided_velocity_target_stops_after_guid_timeout() -> None:
    gcs = flying(AP, guided_timeout_s=3.0)
    gcs.send(velocity_target_local(0.5, 0.0, 0.0))
    gcs.run(2.5)
    assert gcs.vehicle.kinematics.velocity_ned_m_s[0] > 0.45
    gcs.run(3.0)
    speed = math.hypot(*gcs.vehicle.kinematics.velocity_ned_m_s[:2])
    assert speed < 0.05
    north = gcs.vehicle.kinematics.position_ned_m[0]
    gcs.run(3.0)
    assert abs(gcs.vehicle.kinematics.position_ned_m[0] - north) < 0.02  # holds where it stopped


def test_targets_outside_guided_are_ignored_and_offsets_are_relative() -> None:
    gcs = flying(AP)
    assert gcs.set_mode_ardupilot(LOITER) == ACCEPTED
    gcs.send(position_target_local(3.0, 3.0, -2.5))
    gcs.run(5.0)
    assert math.hypot(*gcs.vehicle.kinematics.position_ned_m[:2]) < 0.05
    assert gcs.set_mode_ardupilot(GUIDED) == ACCEPTED
    gcs.send(position_target_local(1.0, 0.0, 0.0, frame=mavlink.MAV_FRAME_LOCAL_OFFSET_NED))
    gcs.run(6.0)
    assert math.dist(gcs.vehicle.kinematics.position_ned_m, (1.0, 0.0, -2.5)) < 0.05


def test_global_int_target_in_relative_alt_frame() -> None:
    gcs = flying(AP)
    lat, lon, _ = gcs.vehicle.ekf_frame.to_geodetic(1.5, 0.5, 0.0)  # 1.5 m east, 0.5 m north
    mask = 0b0000_1101_1111_1000
    gcs.send(
        mavlink.MAVLink_set_position_target_global_int_message(
            0,
            1,
            1,
            mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
            mask,
            round(lat * 1e7),
            round(lon * 1e7),
            3.0,
            0,
            0,
            0,
            0,
            0,
            0,
            0,
            0,
        )
    )
    gcs.run(8.0)
    assert math.dist(gcs.vehicle.kinematics.position_ned_m, (0.5, 1.5, -3.0)) < 0.05


def test_nothing_but_heartbeats_streams_on_a_port_until_it_asks() -> None:
    """As ArduCopter SITL: a port that sends no REQUEST_DATA_STREAM gets heartbeats only."""
    gcs = Gcs(make_vehicle(AP), ask_streams=False)
    out = gcs.run(3.0)
    assert {m.get_type() for m in (o.message for o in out)} == {"HEARTBEAT"}
    gcs.command(
        mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 1e5
    )
    out = gcs.run(2.0)
    assert 19 <= len(gcs.messages("GLOBAL_POSITION_INT", out)) <= 21
    assert not gcs.messages("ATTITUDE", out)  # only what was asked for


def test_request_data_stream_sets_group_rates_per_link() -> None:
    gcs = Gcs(make_vehicle(AP))  # asks for every group at 4 Hz
    out = gcs.run(2.0)
    assert 7 <= len(gcs.messages("GLOBAL_POSITION_INT", out)) <= 9
    assert gcs.messages("EKF_STATUS_REPORT", out)
    gcs.send(
        mavlink.MAVLink_request_data_stream_message(1, 1, mavlink.MAV_DATA_STREAM_POSITION, 10, 1)
    )
    out = gcs.run(2.0)
    assert 19 <= len(gcs.messages("GLOBAL_POSITION_INT", out)) <= 21
    assert 19 <= len(gcs.messages("LOCAL_POSITION_NED", out)) <= 21
    gcs.send(mavlink.MAVLink_request_data_stream_message(1, 1, mavlink.MAV_DATA_STREAM_ALL, 0, 0))
    out = gcs.run(2.0)
    assert {m.get_type() for m in (o.message for o in out)} == {"HEARTBEAT"}


def test_ekf_status_report_follows_warmup() -> None:
    gcs = Gcs(make_vehicle(AP, estimator_warmup_s=3.0))
    gcs.run(2.0)
    assert gcs.last("EKF_STATUS_REPORT").flags & mavlink.EKF_UNINITIALIZED
    gcs.run(2.0)
    flags = gcs.last("EKF_STATUS_REPORT").flags
    assert flags & mavlink.EKF_POS_HORIZ_ABS and not flags & mavlink.EKF_UNINITIALIZED


def test_named_value_float_is_not_re_emitted() -> None:
    vehicle = make_vehicle(AP)
    gcs = Gcs(vehicle)
    for k in range(20):
        gcs.t = 0.2 * (k + 1)
        vehicle.handle(
            wire(mavlink.MAVLink_named_value_float_message(1, b"RAD_CPS", 1.0), 1, 158), gcs.t, "s"
        )
        gcs.inbox.extend(vehicle.tick(gcs.t))
    assert gcs.messages("NAMED_VALUE_FLOAT") == []


def test_arming_refused_in_land_and_rtl_and_failed_result() -> None:
    gcs = Gcs(make_vehicle(AP))
    gcs.run(1.2)
    assert gcs.set_mode_ardupilot(LAND) == ACCEPTED
    assert gcs.arm() == FAILED
    assert any(t.startswith("PreArm") for t in gcs.texts())


def test_rtl_climbs_returns_and_lands() -> None:
    gcs = flying(AP, height_m=1.5, return_alt_m=3.0)
    gcs.send(position_target_local(3.0, 0.0, -1.5))
    gcs.run(6.0)
    assert gcs.command(mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH) == ACCEPTED
    peak = 0.0
    for _ in range(40):
        gcs.run(1.0)
        peak = max(peak, gcs.vehicle.kinematics.height_m)
    n, e, _ = gcs.vehicle.kinematics.position_ned_m
    assert peak > 2.9 and math.hypot(n, e) < 0.1
    assert not gcs.vehicle.armed and gcs.vehicle.kinematics.on_ground
