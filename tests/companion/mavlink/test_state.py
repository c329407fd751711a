"""Vehicle state from crafted messages: units, modes, armed, landed, health, sources."""

from __future__ import annotations

import math
from typing import Any

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.mavlink.autopilot import Autopilot, AutopilotInfo
from companion.mavlink.state import (
    Battery,
    GlobalPosition,
    Health,
    HomePosition,
    LandedState,
    LocalPosition,
    VehicleStateTracker,
    VelocityNed,
)

PX4 = AutopilotInfo(1, 1, Autopilot.PX4, mavlink.MAV_TYPE_QUADROTOR)
ARDUPILOT = AutopilotInfo(1, 1, Autopilot.ARDUPILOT, mavlink.MAV_TYPE_QUADROTOR)
SENSORS = (
    mavlink.MAV_SYS_STATUS_SENSOR_3D_GYRO
    | mavlink.MAV_SYS_STATUS_SENSOR_3D_ACCEL
    | mavlink.MAV_SYS_STATUS_SENSOR_3D_MAG
    | mavlink.MAV_SYS_STATUS_SENSOR_GPS
    | mavlink.MAV_SYS_STATUS_PREARM_CHECK
)
EKF_GOOD = (
    mavlink.EKF_ATTITUDE
    | mavlink.EKF_VELOCITY_HORIZ
    | mavlink.EKF_VELOCITY_VERT
    | mavlink.EKF_POS_HORIZ_REL
    | mavlink.EKF_POS_HORIZ_ABS
    | mavlink.EKF_POS_VERT_ABS
)


def sys_status(src: Any, health: int = SENSORS, present: int = SENSORS, **kw: int) -> Any:
    fields = {"voltage_mv": 16_200, "current_ca": 1_250, "remaining_pct": 87} | kw
    return src(
        src.mav.sys_status_encode(
            present,
            present,
            health,
            500,
            fields["voltage_mv"],
            fields["current_ca"],
            fields["remaining_pct"],
            0,
            0,
            0,
            0,
            0,
            0,
        )
    )


def gps(src: Any, fix: int = mavlink.GPS_FIX_TYPE_3D_FIX) -> Any:
    return src(src.mav.gps_raw_int_encode(0, fix, 0, 0, 0, 100, 100, 0, 0, 12))


def test_gps_raw_int_h_acc_is_the_positions_accuracy_and_0_is_unknown(
    autopilot_source: Any,
) -> None:
    tracker = VehicleStateTracker(PX4)
    s = tracker.apply(gps(autopilot_source), t=0.0)
    assert s.gps_accuracy_m is None  # h_acc left 0: not reported
    rtk = autopilot_source.mav.gps_raw_int_encode(
        0, mavlink.GPS_FIX_TYPE_RTK_FIXED, 0, 0, 0, 100, 100, 0, 0, 12, 0, 15
    )
    s = tracker.apply(autopilot_source(rtk), t=0.5)
    assert s.gps_accuracy_m == 0.015 and s.gps_fix_type == mavlink.GPS_FIX_TYPE_RTK_FIXED


def test_global_position_units_are_converted_once(autopilot_source: Any) -> None:
    tracker = VehicleStateTracker(PX4)
    msg = autopilot_source.mav.global_position_int_encode(
        4321, -338688000, 1512093000, 58_500, 12_345, 150, -250, 50, 27_000
    )
    s = tracker.apply(autopilot_source(msg), t=1.0)
    assert s.global_position == GlobalPosition(
        4321, pytest.approx(-33.8688), pytest.approx(151.2093), 58.5, pytest.approx(12.345)
    )
    assert s.velocity == VelocityNed(1.5, -2.5, 0.5)
    assert s.time_boot_ms == 4321 and s.t == 1.0
    assert tracker.global_position_at(4321) == s.global_position


def test_local_position_and_its_history(autopilot_source: Any) -> None:
    tracker = VehicleStateTracker(PX4)
    for t_ms, north in ((1000, 0.0), (1100, 2.0)):
        msg = autopilot_source.mav.local_position_ned_encode(t_ms, north, 1.0, -20.0, 20.0, 0, 0)
        s = tracker.apply(autopilot_source(msg), t=t_ms / 1000)
    assert s.local_position == LocalPosition(1100, 2.0, 1.0, -20.0)
    assert s.velocity == VelocityNed(20.0, 0.0, 0.0)
    p = tracker.position_at(1025)
    assert p is not None and p.north_m == pytest.approx(0.5)
    assert tracker.position_at(2000) is None


def test_a_clock_that_goes_back_is_a_reboot_a_reordered_frame_is_not(
    autopilot_source: Any,
) -> None:
    tracker = VehicleStateTracker(PX4)

    def local(t_ms: int, t: float) -> Any:
        msg = autopilot_source.mav.local_position_ned_encode(t_ms, 0.0, 0.0, -2.0, 0, 0, 0)
        return tracker.apply(autopilot_source(msg), t=t)

    local(30_000, 30.0)
    assert local(29_900, 30.1).reboot_t is None  # 100 ms late: reordered on the link
    assert local(30_100, 30.2).reboot_t is None
    assert local(150, 32.3).reboot_t == 32.3  # its clock started again
    assert local(250, 32.4).reboot_t == 32.3


def test_heartbeat_mode_armed_and_time(autopilot_source: Any) -> None:
    tracker = VehicleStateTracker(PX4)
    s = tracker.apply(autopilot_source.heartbeat(custom_mode=(4 << 16) | (3 << 24)), t=7.0)
    assert (s.mode, s.armed, s.last_heartbeat_t) == ("AUTO.LOITER", False, 7.0)
    s = tracker.apply(autopilot_source.heartbeat(custom_mode=6 << 16, armed=True), t=8.0)
    assert (s.mode, s.armed, s.last_heartbeat_t) == ("OFFBOARD", True, 8.0)
    assert s.system_status == mavlink.MAV_STATE_STANDBY


def test_ardupilot_mode_numbers(make_source: Any) -> None:
    tracker = VehicleStateTracker(ARDUPILOT)
    src = make_source(1, 1)
    s = tracker.apply(src.heartbeat(mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, 4, armed=True), t=0.0)
    assert (s.mode, s.armed) == ("GUIDED", True)
    s = tracker.apply(src.heartbeat(mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, 9), t=1.0)
    assert (s.mode, s.armed) == ("LAND", False)


@pytest.mark.parametrize(
    ("wire", "state", "in_air"),
    [
        (mavlink.MAV_LANDED_STATE_ON_GROUND, LandedState.ON_GROUND, False),
        (mavlink.MAV_LANDED_STATE_TAKEOFF, LandedState.TAKEOFF, True),
        (mavlink.MAV_LANDED_STATE_IN_AIR, LandedState.IN_AIR, True),
        (mavlink.MAV_LANDED_STATE_LANDING, LandedState.LANDING, True),
        (mavlink.MAV_LANDED_STATE_UNDEFINED, LandedState.UNDEFINED, False),
        (42, LandedState.UNDEFINED, False),
    ],
)
def test_landed_state(autopilot_source: Any, wire: int, state: LandedState, in_air: bool) -> None:
    tracker = VehicleStateTracker(PX4)
    s = tracker.apply(autopilot_source(autopilot_source.mav.extended_sys_state_encode(0, wire)), 0)
    assert s.landed_state is state and s.in_air is in_air


def test_home_position(autopilot_source: Any) -> None:
    msg = autopilot_source.mav.home_position_encode(
        473977420, 85455940, 488_123, 0.5, -0.25, 0.1, [1, 0, 0, 0], 0, 0, 0
    )
    s = VehicleStateTracker(PX4).apply(autopilot_source(msg), t=0.0)
    assert s.home == HomePosition(
        pytest.approx(47.397742),
        pytest.approx(8.545594),
        pytest.approx(488.123),
        0.5,
        -0.25,
        pytest.approx(0.1),
    )


def test_battery_from_sys_status_and_battery_status(autopilot_source: Any) -> None:
    tracker = VehicleStateTracker(PX4)
    s = tracker.apply(sys_status(autopilot_source), t=0.0)
    assert s.battery == Battery(pytest.approx(16.2), pytest.approx(12.5), pytest.approx(0.87))
    s = tracker.apply(
        sys_status(autopilot_source, voltage_mv=65535, current_ca=-1, remaining_pct=-1), t=1.0
    )
    assert s.battery == Battery(None, None, None)
    cells = [4100, 4050, 4000, 4150] + [65535] * 6
    msg = autopilot_source.mav.battery_status_encode(0, 0, 0, 2500, cells, 900, -1, -1, 55)
    s = tracker.apply(autopilot_source(msg), t=2.0)
    assert s.battery == Battery(pytest.approx(16.3), pytest.approx(9.0), pytest.approx(0.55))
    other = autopilot_source.mav.battery_status_encode(1, 0, 0, 2500, cells, 900, -1, -1, 5)
    assert tracker.apply(autopilot_source(other), t=3.0) is s  # second battery: not the main one


def test_health_bits_decide_is_armable_on_px4(autopilot_source: Any) -> None:
    tracker = VehicleStateTracker(PX4)
    assert not tracker.state.is_armable  # nothing known yet
    s = tracker.apply(sys_status(autopilot_source), t=0.0)
    assert s.health == Health(True, True, True, True, True)
    assert not s.is_armable  # no GPS fix known
    s = tracker.apply(gps(autopilot_source, mavlink.GPS_FIX_TYPE_2D_FIX), t=0.1)
    assert not s.is_armable
    s = tracker.apply(gps(autopilot_source), t=0.2)
    assert s.gps_fix_type == 3 and s.satellites == 12
    assert s.is_armable  # PX4 sends no EKF_STATUS_REPORT; the pre-arm bit covers it
    failing = SENSORS & ~mavlink.MAV_SYS_STATUS_PREARM_CHECK
    s = tracker.apply(sys_status(autopilot_source, health=failing), t=0.3)
    assert s.health is not None and s.health.prearm is False
    assert not s.is_armable
    no_gyro = SENSORS & ~mavlink.MAV_SYS_STATUS_SENSOR_3D_GYRO
    s = tracker.apply(sys_status(autopilot_source, health=no_gyro), t=0.4)
    assert not s.is_armable
    no_mag = SENSORS & ~mavlink.MAV_SYS_STATUS_SENSOR_3D_MAG  # not fitted: not a failure
    s = tracker.apply(sys_status(autopilot_source, present=no_mag, health=no_mag), t=0.5)
    assert s.health is not None and s.health.mag is None
    assert s.is_armable


def test_ardupilot_needs_its_ekf_ready(make_source: Any) -> None:
    src = make_source(1, 1)
    tracker = VehicleStateTracker(ARDUPILOT)
    tracker.apply(sys_status(src), t=0.0)
    s = tracker.apply(gps(src), t=0.1)
    assert s.ekf_ready is None and not s.is_armable
    ekf = src.mav.ekf_status_report_encode
    s = tracker.apply(src(ekf(EKF_GOOD | mavlink.EKF_CONST_POS_MODE, 0, 0, 0, 0, 0)), t=0.2)
    assert s.ekf_ready is False and not s.is_armable
    s = tracker.apply(src(ekf(EKF_GOOD & ~mavlink.EKF_POS_HORIZ_ABS, 0, 0, 0, 0, 0)), t=0.3)
    assert not s.is_armable
    s = tracker.apply(src(ekf(EKF_GOOD, 0.1, 0.1, 0.1, 0.1, 0)), t=0.4)
    assert s.ekf_ready is True and s.is_armable


def test_messages_from_other_sources_do_not_count(make_source: Any) -> None:
    tracker = VehicleStateTracker(PX4)
    before = tracker.state
    gcs = make_source(255, 190)
    camera = make_source(1, 100)
    assert tracker.apply(gcs.heartbeat(mavlink.MAV_AUTOPILOT_INVALID, armed=True), 0.0) is before
    pos = camera.mav.global_position_int_encode(0, 1, 1, 1, 1, 0, 0, 0, 0)
    assert tracker.apply(camera(pos), 0.0) is before
    assert tracker.ignored == 2 and tracker.applied == 0


def test_unused_message_types_leave_the_snapshot_alone(autopilot_source: Any) -> None:
    tracker = VehicleStateTracker(PX4)
    before = tracker.state
    assert (
        tracker.apply(autopilot_source(autopilot_source.mav.ping_encode(0, 0, 0, 0)), 1) is before
    )


def test_attitude_in_radians(autopilot_source: Any) -> None:
    msg = autopilot_source.mav.attitude_encode(500, 0.1, -0.2, math.pi / 2, 0, 0, 0)
    s = VehicleStateTracker(PX4).apply(autopilot_source(msg), t=0.0)
    assert s.attitude is not None
    assert s.attitude.yaw_rad == pytest.approx(math.pi / 2)
    assert s.attitude.roll_rad == pytest.approx(0.1)
    assert s.time_boot_ms == 500


def test_snapshots_are_immutable(autopilot_source: Any) -> None:
    s = VehicleStateTracker(PX4).apply(autopilot_source.heartbeat(), t=0.0)
    with pytest.raises(AttributeError):
        s.armed = True  # type: ignore[misc]


def test_the_autopilots_critical_statustext_is_kept_as_an_alert(autopilot_source: Any) -> None:
    tracker = VehicleStateTracker(PX4)
    text = autopilot_source.mav.statustext_encode
    info = tracker.apply(autopilot_source(text(mavlink.MAV_SEVERITY_INFO, b"Takeoff detected")), 1)
    assert info.alert is None  # information is not an alert
    alert = tracker.apply(
        autopilot_source(text(mavlink.MAV_SEVERITY_CRITICAL, b"Failsafe: offboard control lost")),
        t=2.5,
    ).alert
    assert alert is not None
    assert (alert.t, alert.severity, alert.text) == (
        2.5,
        mavlink.MAV_SEVERITY_CRITICAL,
        "Failsafe: offboard control lost",
    )
