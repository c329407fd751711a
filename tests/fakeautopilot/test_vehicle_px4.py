"""PX4 rules of the pure vehicle, driven with time as data."""

from __future__ import annotations

import itertools
import math

import pytest
from fakekit import Gcs, flying, make_vehicle, position_target_local, wire
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from fakeautopilot.modes import Flavour, FlightMode, decode_custom_mode
from fakeautopilot.vehicle import LandedState, LinkKind

PX4 = Flavour.PX4
ACCEPTED = mavlink.MAV_RESULT_ACCEPTED
OFFBOARD_MAIN = 6


def test_heartbeat_is_a_px4_quadrotor_at_1hz() -> None:
    gcs = Gcs(make_vehicle(PX4))
    gcs.run(10.0)
    beats = gcs.messages("HEARTBEAT")
    assert len(beats) == 10
    assert [b.get_type() for b in beats] == ["HEARTBEAT"] * 10
    hb = beats[-1]
    assert hb.autopilot == mavlink.MAV_AUTOPILOT_PX4 and hb.type == mavlink.MAV_TYPE_QUADROTOR
    assert hb.base_mode & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert hb.custom_mode == (4 << 16) | (3 << 24)  # AUTO.LOITER, PX4's boot mode without RC


def test_not_armable_until_the_estimator_has_warmed_up() -> None:
    gcs = Gcs(make_vehicle(PX4, estimator_warmup_s=3.0))
    gcs.run(1.0)
    health = gcs.last("SYS_STATUS").onboard_control_sensors_health
    assert not health & mavlink.MAV_SYS_STATUS_PREARM_CHECK
    assert not health & mavlink.MAV_SYS_STATUS_SENSOR_GPS
    assert gcs.arm() == mavlink.MAV_RESULT_TEMPORARILY_REJECTED
    assert any("Arming denied" in t for t in gcs.texts())
    gcs.run(2.5)
    health = gcs.last("SYS_STATUS").onboard_control_sensors_health
    assert (
        health & mavlink.MAV_SYS_STATUS_PREARM_CHECK and health & mavlink.MAV_SYS_STATUS_SENSOR_GPS
    )
    assert gcs.arm() == ACCEPTED
    assert gcs.vehicle.armed


def test_takeoff_with_nan_params_climbs_to_mis_takeoff_alt_then_holds() -> None:
    gcs = Gcs(make_vehicle(PX4))
    gcs.run(1.2)
    gcs.send(
        mavlink.MAVLink_param_set_message(
            1, 1, b"MIS_TAKEOFF_ALT", 3.5, mavlink.MAV_PARAM_TYPE_REAL32
        )
    )
    assert gcs.arm() == ACCEPTED
    nan = math.nan
    assert gcs.command(mavlink.MAV_CMD_NAV_TAKEOFF, nan, nan, nan, nan, nan, nan, nan) == ACCEPTED
    assert gcs.vehicle.mode is FlightMode.TAKEOFF
    gcs.run(1.0)
    assert gcs.last("EXTENDED_SYS_STATE").landed_state == LandedState.TAKEOFF
    gcs.run(10.0)
    assert gcs.vehicle.mode is FlightMode.HOLD
    assert abs(gcs.vehicle.kinematics.height_m - 3.5) < 0.05
    assert gcs.last("EXTENDED_SYS_STATE").landed_state == LandedState.IN_AIR
    rel = gcs.last("GLOBAL_POSITION_INT").relative_alt
    assert abs(rel - 3500) < 60  # [mm]


def test_offboard_needs_a_recent_setpoint_as_px4_does() -> None:
    """No setpoint: refused. One setpoint, then at once OFFBOARD: accepted (PX4 v1.17 SIH)."""
    gcs = flying(PX4)
    setpoint = position_target_local(1.0, 2.0, -2.5)
    assert gcs.set_mode_px4(OFFBOARD_MAIN) == mavlink.MAV_RESULT_TEMPORARILY_REJECTED
    assert "Switching to Offboard is currently not available" in gcs.texts()
    gcs.send(setpoint)
    gcs.run(1.2)  # older than COM_OF_LOSS_T (1 s): stale
    assert gcs.set_mode_px4(OFFBOARD_MAIN) == mavlink.MAV_RESULT_TEMPORARILY_REJECTED
    gcs.send(setpoint)
    assert gcs.set_mode_px4(OFFBOARD_MAIN) == ACCEPTED
    gcs.run_streaming(1.0, setpoint)  # the next heartbeat shows the mode
    assert decode_custom_mode(PX4, gcs.last("HEARTBEAT").custom_mode) is FlightMode.OFFBOARD
    gcs.run_streaming(5.0, setpoint)
    n, e, d = gcs.vehicle.kinematics.position_ned_m
    assert math.dist((n, e, d), (1.0, 2.0, -2.5)) < 0.05


def test_offboard_can_ask_for_a_longer_stream_first() -> None:
    gcs = flying(PX4, offboard_stream_min_s=1.0)
    setpoint = position_target_local(1.0, 2.0, -2.5)
    gcs.run_streaming(0.5, setpoint)
    assert gcs.set_mode_px4(OFFBOARD_MAIN) == mavlink.MAV_RESULT_TEMPORARILY_REJECTED
    gcs.run_streaming(0.6, setpoint)
    assert gcs.set_mode_px4(OFFBOARD_MAIN) == ACCEPTED


def _in_offboard(setpoint: mavlink.MAVLink_message, seconds: float) -> Gcs:
    """A flying PX4 switched to OFFBOARD on ``setpoint``, then streamed it for ``seconds``."""
    gcs = flying(PX4)
    gcs.run_streaming(1.2, setpoint)
    assert gcs.set_mode_px4(OFFBOARD_MAIN) == ACCEPTED
    gcs.run_streaming(seconds, setpoint)
    return gcs


def test_a_position_and_velocity_setpoint_flies_through_the_point() -> None:
    gcs = _in_offboard(position_target_local(0.0, 0.0, -2.5), 2.0)
    # one fixed point with an eastward feed-forward: PX4 adds it to its correction,
    # so the vehicle settles where the two balance, k_p e = v_ff, past the point
    gcs.run_streaming(4.0, position_target_local(0.0, 0.0, -2.5, velocity=(0.0, 0.3, 0.0)))
    north, east, _ = gcs.vehicle.kinematics.position_ned_m
    assert east == pytest.approx(0.3 / 1.5, abs=0.02) and abs(north) < 0.02


def test_setpoint_loss_beyond_com_of_loss_t_holds_then_lands() -> None:
    gcs = _in_offboard(position_target_local(1.0, 0.0, -2.5), 3.0)
    gcs.run(0.9)  # a gap shorter than COM_OF_LOSS_T (1 s) is tolerated
    assert gcs.vehicle.mode is FlightMode.OFFBOARD
    gcs.run(0.3)
    assert gcs.vehicle.mode is FlightMode.HOLD
    assert any("offboard control lost" in t for t in gcs.texts())
    gcs.run(4.5)  # COM_FAIL_ACT_T = 5 s of hold first
    assert gcs.vehicle.mode is FlightMode.HOLD
    gcs.run(1.0)
    assert gcs.vehicle.mode is FlightMode.LAND  # COM_OBL_RC_ACT = 4
    gcs.run(15.0)
    assert not gcs.vehicle.armed and gcs.vehicle.kinematics.on_ground


def test_com_obl_rc_act_return_flies_home() -> None:
    gcs = flying(PX4, offboard_loss_action="return", failsafe_hold_s=1.0)
    setpoint = position_target_local(2.0, 1.0, -2.5)
    gcs.run_streaming(1.2, setpoint)
    assert gcs.set_mode_px4(OFFBOARD_MAIN) == ACCEPTED
    gcs.run_streaming(4.0, setpoint)
    gcs.run(2.5)
    assert gcs.vehicle.mode is FlightMode.RETURN
    gcs.run(30.0)
    n, e, _ = gcs.vehicle.kinematics.position_ned_m
    assert math.hypot(n, e) < 0.1 and not gcs.vehicle.armed


def test_named_value_float_is_re_emitted_under_1_1_on_every_link_at_stream_rate() -> None:
    vehicle = make_vehicle(PX4)
    gcs = Gcs(vehicle, link="gcs")
    vehicle.add_link("sensor-link")
    vehicle.add_link("onboard", LinkKind.ONBOARD)
    for k in range(20):  # 5 Hz for 4 s
        gcs.t = round(0.2 * (k + 1), 9)
        msg = wire(mavlink.MAVLink_named_value_float_message(123, b"RAD_CPS", 42.0 + k), 1, 158)
        vehicle.handle(msg, gcs.t, "sensor-link")
        gcs.inbox.extend(vehicle.tick(gcs.t))
    emitted = [o for o in gcs.inbox if o.message.get_type() == "NAMED_VALUE_FLOAT"]
    by_link = {
        link: [o for o in emitted if o.link == link] for link in ("gcs", "sensor-link", "onboard")
    }
    # ~1 Hz on ground-station links (the source link included), every reading on the onboard link
    assert 3 <= len(by_link["gcs"]) <= 5 and 3 <= len(by_link["sensor-link"]) <= 5
    assert len(by_link["onboard"]) >= 18
    assert all(o.component_id == 1 for o in emitted)
    last = by_link["onboard"][-1].message
    assert last.name == "RAD_CPS" and last.value == 61.0
    assert last.time_boot_ms != 123  # PX4 stamps it on reception, on its own clock


def test_retransmitted_command_is_acked_every_time_and_acted_on_once() -> None:
    gcs = flying(PX4, height_m=2.0)
    nan = math.nan
    takeoff = (mavlink.MAV_CMD_NAV_TAKEOFF, nan, nan, nan, nan, nan, nan, 15.0)
    assert gcs.command(*takeoff) == ACCEPTED  # 5 m above home (alt 10 m AMSL)
    gcs.run(1.0)
    vehicle = gcs.vehicle
    target_before = vehicle._state.takeoff_ned_m
    assert gcs.command(*takeoff) == ACCEPTED  # the client missed the ack and resent
    assert vehicle._state.takeoff_ned_m == target_before
    statustexts = len(gcs.texts())
    assert gcs.arm() == ACCEPTED and gcs.arm() == ACCEPTED
    assert len(gcs.texts()) == statustexts  # no second "Armed" event


def test_unknown_command_is_unsupported_not_silence() -> None:
    gcs = Gcs(make_vehicle(PX4))
    assert gcs.command(mavlink.MAV_CMD_DO_PARACHUTE, 1) == mavlink.MAV_RESULT_UNSUPPORTED
    assert gcs.command(31999) == mavlink.MAV_RESULT_UNSUPPORTED


def test_disarm_in_air_needs_force() -> None:
    gcs = flying(PX4)
    assert (
        gcs.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0)
        == mavlink.MAV_RESULT_TEMPORARILY_REJECTED
    )
    assert gcs.vehicle.armed
    assert gcs.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 21196) == ACCEPTED
    assert not gcs.vehicle.armed
    gcs.run(3.0)
    assert gcs.vehicle.kinematics.on_ground  # it fell


def test_auto_disarm_when_armed_but_never_flown() -> None:
    gcs = Gcs(make_vehicle(PX4, disarm_unflown_s=10.0))
    gcs.run(1.2)
    assert gcs.arm() == ACCEPTED
    gcs.run(9.5)
    assert gcs.vehicle.armed
    gcs.run(1.0)
    assert not gcs.vehicle.armed
    assert "Disarmed: not flown after arming" in gcs.texts()
    gcs.run(1.0)
    assert not gcs.last("HEARTBEAT").base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED


def test_land_then_disarm_on_the_ground() -> None:
    gcs = flying(PX4)
    assert gcs.command(mavlink.MAV_CMD_NAV_LAND) == ACCEPTED
    gcs.run(1.0)
    assert gcs.last("EXTENDED_SYS_STATE").landed_state == LandedState.LANDING
    gcs.run(10.0)
    assert not gcs.vehicle.armed
    assert gcs.last("EXTENDED_SYS_STATE").landed_state == LandedState.ON_GROUND
    assert "Landing detected" in gcs.texts()


def test_request_message_interval_and_home() -> None:
    gcs = Gcs(make_vehicle(PX4))
    gcs.run(1.0)
    out = gcs.send(
        mavlink.MAVLink_command_long_message(
            1, 1, mavlink.MAV_CMD_REQUEST_MESSAGE, 0, 148, 0, 0, 0, 0, 0, 0
        )
    )
    version = [o.message for o in out if o.message.get_type() == "AUTOPILOT_VERSION"]
    assert (
        version and version[0].capabilities & mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
    )
    out = gcs.send(
        mavlink.MAVLink_command_long_message(
            1, 1, mavlink.MAV_CMD_GET_HOME_POSITION, 0, 0, 0, 0, 0, 0, 0, 0
        )
    )
    home = next(o.message for o in out if o.message.get_type() == "HOME_POSITION")
    assert home.latitude == round(36.4440e7) and home.altitude == 10_000
    # ATTITUDE at 50 Hz instead of 10 Hz
    assert gcs.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 30, 20_000) == ACCEPTED
    out = gcs.run(1.0)
    assert 48 <= len(gcs.messages("ATTITUDE", out)) <= 51
    assert gcs.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 30, -1) == ACCEPTED
    assert gcs.messages("ATTITUDE", gcs.run(1.0)) == []
    assert gcs.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 30, 0) == ACCEPTED  # default again
    assert 9 <= len(gcs.messages("ATTITUDE", gcs.run(1.0))) <= 11
    assert gcs.command(mavlink.MAV_CMD_REQUEST_MESSAGE, 9999) == mavlink.MAV_RESULT_UNSUPPORTED


def test_streams_are_per_link() -> None:
    vehicle = make_vehicle(PX4)
    a, b = Gcs(vehicle, link="a"), Gcs(vehicle, link="b")
    assert a.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 30, -1) == ACCEPTED
    out = a.run(2.0)
    assert not [o for o in out if o.link == "a" and o.message.get_type() == "ATTITUDE"]
    assert len([o for o in out if o.link == "b" and o.message.get_type() == "ATTITUDE"]) >= 19
    del b


def test_time_boot_ms_and_rates_follow_sim_time() -> None:
    gcs = Gcs(make_vehicle(PX4))
    out = gcs.run(2.0)
    positions = gcs.messages("GLOBAL_POSITION_INT", out)
    assert 10 <= len(positions) <= 11  # 5 Hz
    stamps = [p.time_boot_ms for p in positions]
    assert all(b - a == 200 for a, b in itertools.pairwise(stamps))
    assert stamps[0] == 20  # the first tick, 0.02 s after boot


def test_the_same_command_after_another_is_not_a_retransmission() -> None:
    gcs = Gcs(make_vehicle(PX4))
    gcs.run(1.2)
    assert gcs.arm() == ACCEPTED
    assert gcs.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0) == ACCEPTED
    assert gcs.arm() == ACCEPTED
    assert gcs.vehicle.armed
    assert gcs.texts().count("Armed by external command") == 2


def test_command_int_takeoff_and_set_mode_message() -> None:
    gcs = Gcs(make_vehicle(PX4))
    gcs.run(1.2)
    assert gcs.arm() == ACCEPTED
    msg = mavlink.MAVLink_command_int_message(
        1,
        1,
        mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        mavlink.MAV_CMD_NAV_TAKEOFF,
        0,
        0,
        math.nan,
        0,
        0,
        math.nan,
        0x7FFFFFFF,
        0x7FFFFFFF,
        1.5,
    )
    acks = gcs.messages("COMMAND_ACK", gcs.send(msg))
    assert acks[0].result == ACCEPTED
    gcs.run(6.0)
    assert abs(gcs.vehicle.kinematics.height_m - 1.5) < 0.05
    out = gcs.send(mavlink.MAVLink_set_mode_message(1, 1, (4 << 16) | (6 << 24)))  # AUTO.LAND
    assert gcs.messages("COMMAND_ACK", out)[0].result == ACCEPTED
    assert gcs.vehicle.mode is FlightMode.LAND


def test_mission_mode_without_a_mission_is_denied() -> None:
    gcs = Gcs(make_vehicle(PX4))
    gcs.run(1.2)
    assert gcs.set_mode_px4(4, 4) == mavlink.MAV_RESULT_DENIED
    assert gcs.vehicle.mode is FlightMode.HOLD
