"""The vehicle's state as an immutable snapshot, updated by a pure tracker.

`VehicleStateTracker.apply` takes one MAVLink message and the time it arrived
and returns the new `VehicleState`; it does no I/O, reads no clock and
never awaits, so tests and replays drive it directly. Only messages from
the autopilot's own ``(system_id, component_id)`` count: a ground station's
heartbeat or another component's echo never changes the vehicle's state.

MAVLink's integer units are converted here, once; everything in the
snapshot is SI, radians and degrees of latitude/longitude:

=====================  ================================  ===================
message                field [wire unit]                 snapshot [unit]
=====================  ================================  ===================
GLOBAL_POSITION_INT    lat, lon [degE7]                  lat_deg, lon_deg [deg]
                       alt, relative_alt [mm]            alt_m, relative_alt_m [m]
                       vx, vy, vz [cm/s]                 north/east/down_m_s [m/s]
                       hdg [cdeg]                        heading_deg [deg]
LOCAL_POSITION_NED     x, y, z [m]; vx, vy, vz [m/s]     north/east/down_m [m]
HOME_POSITION          latitude, longitude [degE7],      HomePosition [deg, m]
                       altitude [mm]; x, y, z [m]
SYS_STATUS             voltage_battery [mV],             Battery.voltage_v [V],
                       current_battery [cA],             current_a [A],
                       battery_remaining [%]             remaining [0..1]
BATTERY_STATUS (id 0)  voltages [mV], same as above      Battery
=====================  ================================  ===================

Examples
--------
>>> from companion.mavlink.autopilot import Autopilot, AutopilotInfo
>>> from companion.mavlink.codec import Codec
>>> px4 = Codec(system_id=1, component_id=1)
>>> def received(msg):
...     return Codec().receive_data(px4.encode(msg))[0]
>>> tracker = VehicleStateTracker(AutopilotInfo(1, 1, Autopilot.PX4, 2))
>>> s = tracker.apply(received(px4.mav.heartbeat_encode(2, 12, 129, 6 << 16, 4)), t=5.0)
>>> s.mode, s.armed, s.last_heartbeat_t
('OFFBOARD', True, 5.0)
>>> msg = px4.mav.global_position_int_encode(1000, 473977420, 85455940, 488000, 12000, 0, 0, 0, 0)
>>> tracker.apply(received(msg), t=5.1).global_position  # doctest: +NORMALIZE_WHITESPACE
GlobalPosition(time_boot_ms=1000, lat_deg=47.397742, lon_deg=8.545594,
               alt_m=488.0, relative_alt_m=12.0)
"""

from __future__ import annotations

import dataclasses
import enum
from dataclasses import dataclass
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.mavlink.autopilot import Autopilot, AutopilotInfo, decode_mode
from companion.mavlink.codec import Message
from companion.mavlink.history import History

__all__ = [
    "Alert",
    "Attitude",
    "Battery",
    "GlobalPosition",
    "Health",
    "HomePosition",
    "LandedState",
    "LocalPosition",
    "VehicleState",
    "VehicleStateTracker",
    "VelocityNed",
]

_DEG_E7 = 1e-7  # [deg] per degE7
_MM = 1e-3  # [m] per mm
_CM_S = 1e-2  # [m/s] per cm/s
_CDEG = 1e-2  # [deg] per cdeg
_MV = 1e-3  # [V] per mV
_CA = 1e-2  # [A] per cA
_UINT16_MAX = 0xFFFF

_EKF_NEEDED = mavlink.EKF_ATTITUDE | mavlink.EKF_VELOCITY_HORIZ
_EKF_ABS_POSITION = mavlink.EKF_POS_HORIZ_ABS | mavlink.EKF_PRED_POS_HORIZ_ABS
_EKF_BAD = mavlink.EKF_CONST_POS_MODE | mavlink.EKF_UNINITIALIZED


class LandedState(enum.Enum):
    """MAV_LANDED_STATE from EXTENDED_SYS_STATE."""

    UNDEFINED = mavlink.MAV_LANDED_STATE_UNDEFINED
    ON_GROUND = mavlink.MAV_LANDED_STATE_ON_GROUND
    IN_AIR = mavlink.MAV_LANDED_STATE_IN_AIR
    TAKEOFF = mavlink.MAV_LANDED_STATE_TAKEOFF
    LANDING = mavlink.MAV_LANDED_STATE_LANDING


@dataclass(frozen=True)
class GlobalPosition:
    """Position on the globe (GLOBAL_POSITION_INT).

    Attributes
    ----------
    time_boot_ms
        Autopilot time of the sample [ms].
    lat_deg, lon_deg
        WGS84 latitude, longitude [deg].
    alt_m
        Altitude above mean sea level [m].
    relative_alt_m
        Altitude above home [m].
    """

    time_boot_ms: int
    lat_deg: float
    lon_deg: float
    alt_m: float
    relative_alt_m: float


@dataclass(frozen=True)
class LocalPosition:
    """Position in the autopilot's local NED frame (LOCAL_POSITION_NED).

    Attributes
    ----------
    time_boot_ms
        Autopilot time of the sample [ms].
    north_m, east_m, down_m
        Position from the local origin [m].
    """

    time_boot_ms: int
    north_m: float
    east_m: float
    down_m: float


@dataclass(frozen=True)
class VelocityNed:
    """Velocity in NED [m/s]."""

    north_m_s: float
    east_m_s: float
    down_m_s: float


@dataclass(frozen=True)
class Attitude:
    """Euler angles (ATTITUDE) [rad]; yaw from north, clockwise."""

    roll_rad: float
    pitch_rad: float
    yaw_rad: float


@dataclass(frozen=True)
class HomePosition:
    """Home (HOME_POSITION): global [deg, m AMSL] and in the local NED frame [m]."""

    lat_deg: float
    lon_deg: float
    alt_m: float
    north_m: float
    east_m: float
    down_m: float


@dataclass(frozen=True)
class Alert:
    """A STATUSTEXT from the autopilot of severity CRITICAL or worse.

    Attributes
    ----------
    t
        When it arrived [s, clock].
    severity
        MAV_SEVERITY: 0 emergency, 1 alert, 2 critical.
    text
        What it said ("Failsafe: ...", "GPS lost: ...", "Battery low: ...").
    """

    t: float
    severity: int
    text: str


@dataclass(frozen=True)
class Battery:
    """Main battery.

    Attributes
    ----------
    voltage_v
        Voltage [V], or None if not reported.
    current_a
        Current [A], or None if not reported.
    remaining
        Charge left, 0..1, or None if not reported.
    """

    voltage_v: float | None
    current_a: float | None
    remaining: float | None


@dataclass(frozen=True)
class Health:
    """Sensor health from SYS_STATUS: True healthy, False failing, None not present/used.

    Attributes
    ----------
    gyro, accel, mag, gps
        The 3D gyro, 3D accelerometer, magnetometer and GPS.
    prearm
        The autopilot's own pre-arm checks (MAV_SYS_STATUS_PREARM_CHECK).
    """

    gyro: bool | None
    accel: bool | None
    mag: bool | None
    gps: bool | None
    prearm: bool | None

    @classmethod
    def from_sys_status(cls, present: int, enabled: int, health: int) -> Health:
        """Decode SYS_STATUS's three sensor bitmasks."""

        def bit(flag: int) -> bool | None:
            if not (present & flag and enabled & flag):
                return None
            return bool(health & flag)

        return cls(
            gyro=bit(mavlink.MAV_SYS_STATUS_SENSOR_3D_GYRO),
            accel=bit(mavlink.MAV_SYS_STATUS_SENSOR_3D_ACCEL),
            mag=bit(mavlink.MAV_SYS_STATUS_SENSOR_3D_MAG),
            gps=bit(mavlink.MAV_SYS_STATUS_SENSOR_GPS),
            prearm=bit(mavlink.MAV_SYS_STATUS_PREARM_CHECK),
        )


@dataclass(frozen=True)
class VehicleState:
    """Everything the companion knows about the vehicle, at one moment.

    Attributes
    ----------
    autopilot
        The `Autopilot` family.
    t
        When the last message was applied [s, clock], or None.
    mode
        Flight mode name (see `companion.mavlink.autopilot`), or None.
    armed
        MAV_MODE_FLAG_SAFETY_ARMED in the last HEARTBEAT.
    system_status
        MAV_STATE from the last HEARTBEAT, or None.
    landed_state
        From EXTENDED_SYS_STATE.
    global_position, local_position, velocity, attitude, home, battery, health
        The latest of each, or None before it was received.
    ekf_ready
        ArduPilot's EKF_STATUS_REPORT says attitude, horizontal velocity and
        absolute horizontal position are good; None if never received (PX4
        does not send it).
    gps_fix_type
        GPS_FIX_TYPE from GPS_RAW_INT (3 is a 3D fix), or None.
    gps_accuracy_m
        The position's horizontal uncertainty from GPS_RAW_INT ``h_acc`` [m],
        or None where the autopilot leaves it 0 (unknown).
    satellites
        Satellites visible, or None.
    last_heartbeat_t
        When the last autopilot HEARTBEAT arrived [s, clock], or None.
    alert
        The latest `Alert` (a STATUSTEXT of severity CRITICAL or worse), or None.
    time_boot_ms
        The latest autopilot time seen [ms], or None.
    reboot_t
        When the autopilot's time last went back by more than a second: it
        rebooted [s, clock]; None if it has not since the state began.
    """

    autopilot: Autopilot
    t: float | None = None
    mode: str | None = None
    armed: bool = False
    system_status: int | None = None
    landed_state: LandedState = LandedState.UNDEFINED
    global_position: GlobalPosition | None = None
    local_position: LocalPosition | None = None
    velocity: VelocityNed | None = None
    attitude: Attitude | None = None
    home: HomePosition | None = None
    battery: Battery | None = None
    health: Health | None = None
    ekf_ready: bool | None = None
    gps_fix_type: int | None = None
    gps_accuracy_m: float | None = None
    satellites: int | None = None
    last_heartbeat_t: float | None = None
    alert: Alert | None = None
    time_boot_ms: int | None = None
    reboot_t: float | None = None

    @property
    def is_armable(self) -> bool:
        """Whether the vehicle reports itself ready to arm.

        Gyro and accelerometer healthy; magnetometer, GPS and the autopilot's
        pre-arm check not failing; a 3D GPS fix or better; and on ArduPilot
        the EKF ready (EKF_STATUS_REPORT). Home is a separate question
        (`home`).
        """
        h = self.health
        if h is None or h.gyro is not True or h.accel is not True:
            return False
        if False in (h.mag, h.gps, h.prearm):
            return False
        if self.gps_fix_type is None or self.gps_fix_type < mavlink.GPS_FIX_TYPE_3D_FIX:
            return False
        if self.autopilot is Autopilot.ARDUPILOT:
            return self.ekf_ready is True
        return self.ekf_ready is not False

    @property
    def in_air(self) -> bool:
        """Landed state is IN_AIR, TAKEOFF or LANDING."""
        return self.landed_state in (LandedState.IN_AIR, LandedState.TAKEOFF, LandedState.LANDING)


def ekf_ready(flags: int) -> bool:
    """Whether ArduPilot's EKF_STATUS_REPORT ``flags`` allow position flight."""
    return (
        flags & _EKF_NEEDED == _EKF_NEEDED
        and bool(flags & _EKF_ABS_POSITION)
        and not flags & _EKF_BAD
    )


def _battery(voltage_mv: float | None, current_ca: int, remaining_pct: int) -> Battery:
    return Battery(
        voltage_v=None if voltage_mv is None else voltage_mv * _MV,
        current_a=None if current_ca < 0 else current_ca * _CA,
        remaining=None if remaining_pct < 0 else remaining_pct / 100.0,
    )


_CLOCKED = frozenset({"ATTITUDE", "GLOBAL_POSITION_INT", "LOCAL_POSITION_NED"})  # the boot clock


class VehicleStateTracker:
    """Folds the autopilot's messages into `VehicleState` snapshots; pure.

    Parameters
    ----------
    autopilot
        The autopilot found by discovery: only its messages count.
    history_len
        Position samples kept for `position_at`.

    Attributes
    ----------
    state
        The latest `VehicleState`.
    local_history, global_history
        `History` of LOCAL_POSITION_NED and GLOBAL_POSITION_INT samples.
    applied, ignored
        Messages that changed the state, and those from other sources.
    before_fix
        GLOBAL_POSITION_INT messages from before a fix (`_has_fix`), not taken.
    """

    def __init__(self, autopilot: AutopilotInfo, *, history_len: int = 6000) -> None:
        self.autopilot = autopilot
        self.state = VehicleState(autopilot.autopilot)
        self.local_history: History[LocalPosition] = History(history_len)
        self.global_history: History[GlobalPosition] = History(history_len)
        self.applied = 0
        self.ignored = 0
        self.before_fix = 0  # GLOBAL_POSITION_INT from before a fix, not taken

    def _has_fix(self, msg: Message) -> bool:
        """Whether a GLOBAL_POSITION_INT is a position: not one from before a fix.

        ArduPilot sends lat = lon = 0 until its GPS has a fix; a GPS_RAW_INT
        fix below 3D, or ArduPilot's EKF not using an absolute position
        (EKF_STATUS_REPORT), means the position is not one to fly or map by.
        """
        if msg.lat == 0 and msg.lon == 0:
            return False
        fix = self.state.gps_fix_type
        if fix is not None and fix < mavlink.GPS_FIX_TYPE_3D_FIX:
            return False
        ardupilot = self.autopilot.autopilot is Autopilot.ARDUPILOT
        return not (ardupilot and self.state.ekf_ready is False)

    def position_at(self, time_boot_ms: int) -> LocalPosition | None:
        """Local NED position at autopilot time `time_boot_ms` [ms]; None if not known."""
        return self.local_history.at(time_boot_ms)

    def global_position_at(self, time_boot_ms: int) -> GlobalPosition | None:
        """Global position at autopilot time `time_boot_ms` [ms]; None if not known."""
        return self.global_history.at(time_boot_ms)

    def apply(self, msg: Message, t: float) -> VehicleState:
        """Apply one message received at time `t` [s]; return the new snapshot.

        Messages from other sources, and types the state does not use, leave
        the snapshot as it was (the same object is returned).
        """
        if (msg.get_srcSystem(), msg.get_srcComponent()) != self.autopilot.target:
            self.ignored += 1
            return self.state
        changes = self._changes(msg, t)
        if changes is None:
            return self.state
        time_boot_ms = getattr(msg, "time_boot_ms", None)
        if time_boot_ms is not None:
            last_ms = self.state.time_boot_ms
            if msg.get_type() in _CLOCKED and last_ms is not None and time_boot_ms < last_ms - 1000:
                changes["reboot_t"] = t  # its clock started again (a reordered frame is < 1 s)
            changes["time_boot_ms"] = int(time_boot_ms)
        self.applied += 1
        self.state = dataclasses.replace(self.state, t=t, **changes)
        return self.state

    def _changes(self, msg: Message, t: float) -> dict[str, Any] | None:
        kind = msg.get_type()
        if kind == "HEARTBEAT":
            return {
                "mode": decode_mode(self.autopilot.autopilot, int(msg.custom_mode)),
                "armed": bool(msg.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED),
                "system_status": int(msg.system_status),
                "last_heartbeat_t": t,
            }
        if kind == "GLOBAL_POSITION_INT":
            if not self._has_fix(msg):
                self.before_fix += 1
                return None
            position = GlobalPosition(
                int(msg.time_boot_ms),
                msg.lat * _DEG_E7,
                msg.lon * _DEG_E7,
                msg.alt * _MM,
                msg.relative_alt * _MM,
            )
            self.global_history.add(position)
            changes: dict[str, Any] = {"global_position": position}
            if self.state.local_position is None:  # LOCAL_POSITION_NED's velocity is preferred
                changes["velocity"] = VelocityNed(msg.vx * _CM_S, msg.vy * _CM_S, msg.vz * _CM_S)
            return changes
        if kind == "LOCAL_POSITION_NED":
            local = LocalPosition(int(msg.time_boot_ms), msg.x, msg.y, msg.z)
            self.local_history.add(local)
            return {"local_position": local, "velocity": VelocityNed(msg.vx, msg.vy, msg.vz)}
        if kind == "ATTITUDE":
            return {"attitude": Attitude(msg.roll, msg.pitch, msg.yaw)}
        if kind == "HOME_POSITION":
            home = HomePosition(
                msg.latitude * _DEG_E7,
                msg.longitude * _DEG_E7,
                msg.altitude * _MM,
                msg.x,
                msg.y,
                msg.z,
            )
            return {"home": home}
        if kind == "EXTENDED_SYS_STATE":
            try:
                return {"landed_state": LandedState(msg.landed_state)}
            except ValueError:
                return {"landed_state": LandedState.UNDEFINED}
        if kind == "SYS_STATUS":
            voltage = None if msg.voltage_battery == _UINT16_MAX else float(msg.voltage_battery)
            return {
                "health": Health.from_sys_status(
                    msg.onboard_control_sensors_present,
                    msg.onboard_control_sensors_enabled,
                    msg.onboard_control_sensors_health,
                ),
                "battery": _battery(voltage, msg.current_battery, msg.battery_remaining),
            }
        if kind == "BATTERY_STATUS":
            if msg.id != 0:
                return None
            cells = [v for v in msg.voltages if v != _UINT16_MAX]
            voltage = float(sum(cells)) if cells else None
            return {"battery": _battery(voltage, msg.current_battery, msg.battery_remaining)}
        if kind == "GPS_RAW_INT":
            satellites = None if msg.satellites_visible == 255 else int(msg.satellites_visible)
            h_acc_mm = int(getattr(msg, "h_acc", 0))  # a MAVLink 2 extension: 0 if unsent
            return {
                "gps_fix_type": int(msg.fix_type),
                "gps_accuracy_m": h_acc_mm / 1000.0 if h_acc_mm > 0 else None,
                "satellites": satellites,
            }
        if kind == "EKF_STATUS_REPORT":
            return {"ekf_ready": ekf_ready(int(msg.flags))}
        if kind == "STATUSTEXT":
            if int(msg.severity) > mavlink.MAV_SEVERITY_CRITICAL:
                return None
            text = msg.text.decode(errors="replace") if isinstance(msg.text, bytes) else msg.text
            return {"alert": Alert(t, int(msg.severity), text.rstrip("\x00").strip())}
        return None
