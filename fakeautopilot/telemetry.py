"""Telemetry: one snapshot of the vehicle per tick, the messages built from it, and streams.

``Snapshot`` holds the vehicle's state in SI units; ``build(name, snap)``
turns it into a MAVLink message, converting to degE7, mm, cm/s and cdeg here
and nowhere else. ``StreamTable`` keeps one link's message intervals and says
which are due (PX4's per-instance streams, ArduPilot's per-port SRn groups).

>>> table = StreamTable({"ATTITUDE": 10.0})
>>> table.due(0.0), table.due(0.05), table.due(0.1)
(['ATTITUDE'], [], ['ATTITUDE'])
>>> table.set_interval("ATTITUDE", 0.5); table.interval_s("ATTITUDE")
0.5
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from fakeautopilot.modes import Flavour

__all__ = [
    "ARDUPILOT_STREAM_GROUPS",
    "MESSAGE_IDS",
    "PX4_GCS_RATES_HZ",
    "PX4_ONBOARD_RATES_HZ",
    "Snapshot",
    "StreamTable",
    "build",
    "default_rates_hz",
]

UINT16_MAX = 65535
INT16_MAX = 32767

# Messages the fake can build, by name, with their ids (for REQUEST_MESSAGE / SET_MESSAGE_INTERVAL).
MESSAGE_IDS: dict[str, int] = {
    "HEARTBEAT": mavlink.MAVLINK_MSG_ID_HEARTBEAT,
    "SYS_STATUS": mavlink.MAVLINK_MSG_ID_SYS_STATUS,
    "SYSTEM_TIME": mavlink.MAVLINK_MSG_ID_SYSTEM_TIME,
    "GPS_RAW_INT": mavlink.MAVLINK_MSG_ID_GPS_RAW_INT,
    "ATTITUDE": mavlink.MAVLINK_MSG_ID_ATTITUDE,
    "LOCAL_POSITION_NED": mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED,
    "GLOBAL_POSITION_INT": mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,
    "VFR_HUD": mavlink.MAVLINK_MSG_ID_VFR_HUD,
    "EXTENDED_SYS_STATE": mavlink.MAVLINK_MSG_ID_EXTENDED_SYS_STATE,
    "BATTERY_STATUS": mavlink.MAVLINK_MSG_ID_BATTERY_STATUS,
    "HOME_POSITION": mavlink.MAVLINK_MSG_ID_HOME_POSITION,
    "GPS_GLOBAL_ORIGIN": mavlink.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN,
    "AUTOPILOT_VERSION": mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION,
    "EKF_STATUS_REPORT": mavlink.MAVLINK_MSG_ID_EKF_STATUS_REPORT,
    "NAMED_VALUE_FLOAT": mavlink.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT,
}
MESSAGE_NAMES: dict[int, str] = {v: k for k, v in MESSAGE_IDS.items()}

# PX4 rates per link mode [Hz] (mavlink_main.cpp "normal" and "onboard", trimmed).
PX4_GCS_RATES_HZ: dict[str, float] = {
    "SYS_STATUS": 1.0,
    "EXTENDED_SYS_STATE": 1.0,
    "GLOBAL_POSITION_INT": 5.0,
    "LOCAL_POSITION_NED": 5.0,
    "ATTITUDE": 10.0,
    "GPS_RAW_INT": 1.0,
    "VFR_HUD": 4.0,
    "BATTERY_STATUS": 0.5,
    "HOME_POSITION": 0.5,
    "SYSTEM_TIME": 1.0,
    "NAMED_VALUE_FLOAT": 1.0,
}
PX4_ONBOARD_RATES_HZ: dict[str, float] = {
    "SYS_STATUS": 5.0,
    "EXTENDED_SYS_STATE": 5.0,
    "GLOBAL_POSITION_INT": 20.0,
    "LOCAL_POSITION_NED": 20.0,
    "ATTITUDE": 20.0,
    "GPS_RAW_INT": 2.0,
    "VFR_HUD": 5.0,
    "BATTERY_STATUS": 1.0,
    "HOME_POSITION": 0.5,
    "SYSTEM_TIME": 1.0,
    "NAMED_VALUE_FLOAT": 10.0,
}

# ArduPilot stream groups (GCS_Common.cpp) as REQUEST_DATA_STREAM addresses them.
ARDUPILOT_STREAM_GROUPS: dict[int, tuple[str, ...]] = {
    mavlink.MAV_DATA_STREAM_EXTENDED_STATUS: ("SYS_STATUS", "GPS_RAW_INT", "EXTENDED_SYS_STATE"),
    mavlink.MAV_DATA_STREAM_POSITION: ("GLOBAL_POSITION_INT", "LOCAL_POSITION_NED"),
    mavlink.MAV_DATA_STREAM_EXTRA1: ("ATTITUDE",),
    mavlink.MAV_DATA_STREAM_EXTRA2: ("VFR_HUD",),
    mavlink.MAV_DATA_STREAM_EXTRA3: ("BATTERY_STATUS", "EKF_STATUS_REPORT", "SYSTEM_TIME"),
}


def default_rates_hz(flavour: Flavour, onboard: bool) -> dict[str, float]:
    """A new link's stream rates [Hz] (HEARTBEAT is separate, always 1 Hz).

    ArduPilot streams nothing but its heartbeat on a port until that port
    asks (REQUEST_DATA_STREAM or MAV_CMD_SET_MESSAGE_INTERVAL), as ArduCopter
    SITL does.
    """
    if flavour is Flavour.PX4:
        return dict(PX4_ONBOARD_RATES_HZ if onboard else PX4_GCS_RATES_HZ)
    return {}


class StreamTable:
    """Intervals [s] and next due times of one link's periodic messages."""

    def __init__(self, rates_hz: dict[str, float]) -> None:
        self._defaults = {name: 1.0 / hz for name, hz in rates_hz.items() if hz > 0}
        self._interval: dict[str, float] = dict(self._defaults)
        self._next: dict[str, float] = {}

    def interval_s(self, name: str) -> float | None:
        """Current interval [s] of ``name``, ``None`` when not streamed."""
        return self._interval.get(name)

    def set_interval(self, name: str, interval_s: float | None) -> None:
        """Stream ``name`` every ``interval_s``; ``None`` stops it."""
        if interval_s is None:
            self._interval.pop(name, None)
            self._next.pop(name, None)
        else:
            self._interval[name] = interval_s
            self._next.pop(name, None)

    def reset_default(self, name: str) -> None:
        self.set_interval(name, self._defaults.get(name))

    def due(self, t: float) -> list[str]:
        """Names due at ``t``; a stream that fell behind skips, never bursts."""
        out = []
        for name, interval in self._interval.items():
            next_t = self._next.get(name)
            if next_t is None or t >= next_t - 1e-9:
                out.append(name)
                next_t = t if next_t is None else next_t
                next_t += interval
                if next_t <= t:
                    next_t = t + interval
                self._next[name] = next_t
        return out


@dataclass(frozen=True)
class Snapshot:
    """Everything a message needs, in SI units, at one instant.

    Positions are as the estimator reports them (frozen during GPS loss).
    ``position_ned_m`` is relative to the EKF origin; heights are above home.
    """

    flavour: Flavour
    system_id: int
    time_boot_ms: int
    time_unix_usec: int
    base_mode: int
    custom_mode: int
    system_status: int
    lat_deg: float
    lon_deg: float
    alt_amsl_m: float
    height_above_home_m: float
    position_ned_m: tuple[float, float, float]
    velocity_ned_m_s: tuple[float, float, float]
    roll_rad: float
    pitch_rad: float
    yaw_rad: float
    yaw_rate_rad_s: float
    gps_ok: bool
    estimator_ready: bool
    prearm_ok: bool
    landed_state: int
    throttle_percent: int
    battery_remaining_fraction: float
    battery_voltage_v: float
    battery_current_a: float
    battery_consumed_mah: float
    home_lat_deg: float
    home_lon_deg: float
    home_alt_m: float
    home_ned_m: tuple[float, float, float]
    origin_lat_deg: float
    origin_lon_deg: float
    origin_alt_m: float
    gps_accuracy_m: float = 0.0  # the position estimate's horizontal error, 1 sigma [m]


_SENSORS = (
    mavlink.MAV_SYS_STATUS_SENSOR_3D_GYRO
    | mavlink.MAV_SYS_STATUS_SENSOR_3D_ACCEL
    | mavlink.MAV_SYS_STATUS_SENSOR_3D_MAG
    | mavlink.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
    | mavlink.MAV_SYS_STATUS_SENSOR_GPS
    | mavlink.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
    | mavlink.MAV_SYS_STATUS_AHRS
    | mavlink.MAV_SYS_STATUS_SENSOR_BATTERY
    | mavlink.MAV_SYS_STATUS_PREARM_CHECK
)
_ALWAYS_HEALTHY = (
    mavlink.MAV_SYS_STATUS_SENSOR_3D_GYRO
    | mavlink.MAV_SYS_STATUS_SENSOR_3D_ACCEL
    | mavlink.MAV_SYS_STATUS_SENSOR_3D_MAG
    | mavlink.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
    | mavlink.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
)
_EKF_HEALTHY = (
    mavlink.EKF_ATTITUDE
    | mavlink.EKF_VELOCITY_HORIZ
    | mavlink.EKF_VELOCITY_VERT
    | mavlink.EKF_POS_HORIZ_REL
    | mavlink.EKF_POS_HORIZ_ABS
    | mavlink.EKF_POS_VERT_ABS
    | mavlink.EKF_PRED_POS_HORIZ_REL
    | mavlink.EKF_PRED_POS_HORIZ_ABS
)
_EKF_NO_GPS = (
    mavlink.EKF_ATTITUDE
    | mavlink.EKF_VELOCITY_VERT
    | mavlink.EKF_POS_VERT_ABS
    | mavlink.EKF_CONST_POS_MODE
)


def _e7(deg: float) -> int:
    return round(deg * 1e7)


def _cdeg_heading(yaw_rad: float) -> int:
    return round(math.degrees(yaw_rad) % 360.0 * 100.0) % 36000


def _version(major: int, minor: int, patch: int) -> int:
    return (major << 24) | (minor << 16) | (patch << 8) | mavlink.FIRMWARE_VERSION_TYPE_OFFICIAL


def sensors_health(snap: Snapshot) -> int:
    """SYS_STATUS.onboard_control_sensors_health bits."""
    health = _ALWAYS_HEALTHY
    if snap.gps_ok and snap.estimator_ready:
        health |= mavlink.MAV_SYS_STATUS_SENSOR_GPS | mavlink.MAV_SYS_STATUS_AHRS
    if snap.battery_remaining_fraction > 0.0:
        health |= mavlink.MAV_SYS_STATUS_SENSOR_BATTERY
    if snap.prearm_ok:
        health |= mavlink.MAV_SYS_STATUS_PREARM_CHECK
    return int(health)


def build(name: str, snap: Snapshot) -> mavlink.MAVLink_message | None:
    """The message ``name`` at ``snap``, or ``None`` if this flavour does not send it."""
    builder = _BUILDERS.get(name)
    return None if builder is None else builder(snap)


def _heartbeat(s: Snapshot) -> mavlink.MAVLink_message:
    return mavlink.MAVLink_heartbeat_message(
        mavlink.MAV_TYPE_QUADROTOR,
        s.flavour.mav_autopilot,
        s.base_mode,
        s.custom_mode,
        s.system_status,
        3,
    )


def _sys_status(s: Snapshot) -> mavlink.MAVLink_message:
    return mavlink.MAVLink_sys_status_message(
        _SENSORS,
        _SENSORS,
        sensors_health(s),
        250,  # load [0.1 %]
        round(s.battery_voltage_v * 1000.0),  # [mV]
        round(s.battery_current_a * 100.0),  # [cA]
        round(s.battery_remaining_fraction * 100.0),  # [%]
        0,
        0,
        0,
        0,
        0,
        0,
    )


def _system_time(s: Snapshot) -> mavlink.MAVLink_message:
    return mavlink.MAVLink_system_time_message(s.time_unix_usec, s.time_boot_ms)


RTK_FIXED_ACCURACY_M = 0.05  # a receiver this accurate reports an RTK fixed solution


def _gps_raw_int(s: Snapshot) -> mavlink.MAVLink_message:
    if not (s.gps_ok and s.estimator_ready):
        fix = mavlink.GPS_FIX_TYPE_NO_FIX
    elif s.gps_accuracy_m <= RTK_FIXED_ACCURACY_M:
        fix = mavlink.GPS_FIX_TYPE_RTK_FIXED
    else:
        fix = mavlink.GPS_FIX_TYPE_3D_FIX
    vn, ve, _ = s.velocity_ned_m_s
    ground_speed = math.hypot(vn, ve)
    cog = _cdeg_heading(math.atan2(ve, vn)) if ground_speed > 0.05 else UINT16_MAX
    return mavlink.MAVLink_gps_raw_int_message(
        s.time_boot_ms * 1000,
        fix,
        _e7(s.lat_deg),
        _e7(s.lon_deg),
        round(s.alt_amsl_m * 1000.0),
        80 if s.gps_ok else UINT16_MAX,  # HDOP * 100
        120 if s.gps_ok else UINT16_MAX,
        round(ground_speed * 100.0),
        cog,
        12 if s.gps_ok else 0,
        round(s.alt_amsl_m * 1000.0),  # alt_ellipsoid: the fake's geoid is the ellipsoid
        max(1, round(s.gps_accuracy_m * 1000.0)) if s.gps_ok else 0,  # h_acc [mm]; 0: unknown
    )


def _attitude(s: Snapshot) -> mavlink.MAVLink_message:
    return mavlink.MAVLink_attitude_message(
        s.time_boot_ms, s.roll_rad, s.pitch_rad, s.yaw_rad, 0.0, 0.0, s.yaw_rate_rad_s
    )


def _local_position_ned(s: Snapshot) -> mavlink.MAVLink_message:
    (x, y, z), (vx, vy, vz) = s.position_ned_m, s.velocity_ned_m_s
    return mavlink.MAVLink_local_position_ned_message(s.time_boot_ms, x, y, z, vx, vy, vz)


def _global_position_int(s: Snapshot) -> mavlink.MAVLink_message:
    vn, ve, vd = s.velocity_ned_m_s
    if s.flavour is Flavour.ARDUPILOT and not s.estimator_ready:
        # ArduPilot: lat = lon = 0 (and alt 0) until its EKF has a position
        return mavlink.MAVLink_global_position_int_message(
            s.time_boot_ms, 0, 0, 0, round(s.height_above_home_m * 1000.0), 0, 0, 0, UINT16_MAX
        )
    return mavlink.MAVLink_global_position_int_message(
        s.time_boot_ms,
        _e7(s.lat_deg),
        _e7(s.lon_deg),
        round(s.alt_amsl_m * 1000.0),  # [mm]
        round(s.height_above_home_m * 1000.0),  # [mm]
        round(vn * 100.0),  # [cm/s]
        round(ve * 100.0),
        round(vd * 100.0),
        _cdeg_heading(s.yaw_rad),
    )


def _vfr_hud(s: Snapshot) -> mavlink.MAVLink_message:
    vn, ve, vd = s.velocity_ned_m_s
    speed = math.hypot(vn, ve)
    heading = round(math.degrees(s.yaw_rad)) % 360
    return mavlink.MAVLink_vfr_hud_message(
        speed, speed, heading, s.throttle_percent, s.alt_amsl_m, -vd
    )


def _extended_sys_state(s: Snapshot) -> mavlink.MAVLink_message:
    return mavlink.MAVLink_extended_sys_state_message(
        mavlink.MAV_VTOL_STATE_UNDEFINED, s.landed_state
    )


def _battery_status(s: Snapshot) -> mavlink.MAVLink_message:
    voltages = [round(s.battery_voltage_v * 1000.0)] + [UINT16_MAX] * 9
    return mavlink.MAVLink_battery_status_message(
        0,
        mavlink.MAV_BATTERY_FUNCTION_ALL,
        mavlink.MAV_BATTERY_TYPE_LIPO,
        INT16_MAX,
        voltages,
        round(s.battery_current_a * 100.0),
        round(s.battery_consumed_mah),
        -1,
        round(s.battery_remaining_fraction * 100.0),
    )


def _home_position(s: Snapshot) -> mavlink.MAVLink_message:
    x, y, z = s.home_ned_m
    return mavlink.MAVLink_home_position_message(
        _e7(s.home_lat_deg),
        _e7(s.home_lon_deg),
        round(s.home_alt_m * 1000.0),
        x,
        y,
        z,
        [1.0, 0.0, 0.0, 0.0],
        0.0,
        0.0,
        0.0,
        s.time_unix_usec,
    )


def _gps_global_origin(s: Snapshot) -> mavlink.MAVLink_message:
    return mavlink.MAVLink_gps_global_origin_message(
        _e7(s.origin_lat_deg),
        _e7(s.origin_lon_deg),
        round(s.origin_alt_m * 1000.0),
        s.time_unix_usec,
    )


def _autopilot_version(s: Snapshot) -> mavlink.MAVLink_message:
    capabilities = (
        mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
        | mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
        | mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
        | mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2
        | mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
    )
    if s.flavour is Flavour.PX4:
        capabilities |= mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
        version = _version(1, 15, 4)
    else:
        capabilities |= mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST
        version = _version(4, 5, 7)
    return mavlink.MAVLink_autopilot_version_message(
        capabilities, version, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, 0x150A17E + s.system_id
    )


def _ekf_status_report(s: Snapshot) -> mavlink.MAVLink_message | None:
    if s.flavour is not Flavour.ARDUPILOT:
        return None
    if not s.estimator_ready:
        flags = mavlink.EKF_ATTITUDE | mavlink.EKF_UNINITIALIZED
    else:
        flags = _EKF_HEALTHY if s.gps_ok else _EKF_NO_GPS
    variance = 0.05 if s.gps_ok else 0.9
    return mavlink.MAVLink_ekf_status_report_message(
        int(flags), variance, variance, 0.05, 0.05, 0.0
    )


_BUILDERS = {
    "HEARTBEAT": _heartbeat,
    "SYS_STATUS": _sys_status,
    "SYSTEM_TIME": _system_time,
    "GPS_RAW_INT": _gps_raw_int,
    "ATTITUDE": _attitude,
    "LOCAL_POSITION_NED": _local_position_ned,
    "GLOBAL_POSITION_INT": _global_position_int,
    "VFR_HUD": _vfr_hud,
    "EXTENDED_SYS_STATE": _extended_sys_state,
    "BATTERY_STATUS": _battery_status,
    "HOME_POSITION": _home_position,
    "GPS_GLOBAL_ORIGIN": _gps_global_origin,
    "AUTOPILOT_VERSION": _autopilot_version,
    "EKF_STATUS_REPORT": _ekf_status_report,
}
