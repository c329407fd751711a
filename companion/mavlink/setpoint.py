"""Position setpoints: SET_POSITION_TARGET_GLOBAL_INT and SET_POSITION_TARGET_LOCAL_NED.

Position, with an optional yaw and an optional velocity: every other field
(acceleration, yaw rate, and velocity when none is given) is marked ignored
in ``type_mask`` (POSITION_TARGET_TYPEMASK), and yaw too when none is given,
so the autopilot keeps its heading. A velocity sent with the position is the
trajectory's feed-forward: both autopilots then fly through the point at that
velocity rather than stopping at it. PX4
(OFFBOARD) and ArduPilot (GUIDED) read the same bits the same way, so one
mask serves both; they differ in what must happen around the setpoints
(PX4 needs them streamed before and during OFFBOARD), which is the mission
runner's business, not the message's.

=================  ======================================  ==========
with yaw?          ignored                                 type_mask
=================  ======================================  ==========
no                 vx vy vz ax ay az yaw yaw_rate          3576
yes                vx vy vz ax ay az yaw_rate              2552
no, with velocity  ax ay az yaw yaw_rate                   3520
=================  ======================================  ==========

Examples
--------
>>> msg = global_position_target(47.3977420, 8.5455940, 15.0, target=(1, 1), time_boot_ms=1000)
>>> msg.lat_int, msg.lon_int, msg.alt, msg.type_mask, msg.coordinate_frame
(473977420, 85455940, 15.0, 3576, 6)
>>> local_position_target(10.0, -5.0, -15.0, target=(1, 1), time_boot_ms=0, yaw_rad=0.5).type_mask
2552
>>> local_position_target(
...     10.0, -5.0, -15.0, target=(1, 1), time_boot_ms=0, velocity_ned_m_s=(1.0, 0.0, 0.0)
... ).type_mask
3520
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.mavlink.codec import Message

__all__ = [
    "POSITION_ONLY_TYPE_MASK",
    "POSITION_YAW_TYPE_MASK",
    "global_position_target",
    "local_position_target",
]

_IGNORE_VELOCITY = (
    mavlink.POSITION_TARGET_TYPEMASK_VX_IGNORE
    | mavlink.POSITION_TARGET_TYPEMASK_VY_IGNORE
    | mavlink.POSITION_TARGET_TYPEMASK_VZ_IGNORE
)
_IGNORE_ACCELERATION = (
    mavlink.POSITION_TARGET_TYPEMASK_AX_IGNORE
    | mavlink.POSITION_TARGET_TYPEMASK_AY_IGNORE
    | mavlink.POSITION_TARGET_TYPEMASK_AZ_IGNORE
)
POSITION_YAW_TYPE_MASK = (
    _IGNORE_VELOCITY | _IGNORE_ACCELERATION | mavlink.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE
)
"""type_mask for position and yaw: 2552."""

POSITION_ONLY_TYPE_MASK = POSITION_YAW_TYPE_MASK | mavlink.POSITION_TARGET_TYPEMASK_YAW_IGNORE
"""type_mask for position only, heading kept: 3576."""

_DEG_E7 = 1e7  # [degE7] per deg


def _check_finite(**values: float) -> None:
    for name, value in values.items():
        if not math.isfinite(value):
            raise ValueError(f"{name} must be finite, got {value}")


def _mask_and_velocity(
    yaw_rad: float | None, velocity_ned_m_s: tuple[float, float, float] | None
) -> tuple[int, tuple[float, float, float]]:
    """The type_mask and the (vx, vy, vz) fields for an optional yaw and velocity."""
    mask = POSITION_ONLY_TYPE_MASK if yaw_rad is None else POSITION_YAW_TYPE_MASK
    if yaw_rad is not None:
        _check_finite(yaw_rad=yaw_rad)
    if velocity_ned_m_s is None:
        return mask, (0.0, 0.0, 0.0)
    vn, ve, vd = velocity_ned_m_s
    _check_finite(vn=vn, ve=ve, vd=vd)
    return mask & ~_IGNORE_VELOCITY, (vn, ve, vd)


def global_position_target(
    lat_deg: float,
    lon_deg: float,
    relative_alt_m: float,
    *,
    target: tuple[int, int],
    time_boot_ms: int,
    yaw_rad: float | None = None,
    velocity_ned_m_s: tuple[float, float, float] | None = None,
) -> Message:
    """SET_POSITION_TARGET_GLOBAL_INT to a point, altitude above home.

    Parameters
    ----------
    lat_deg, lon_deg
        WGS84 latitude [-90..90], longitude [-180..180] [deg].
    relative_alt_m
        Altitude above home [m] (MAV_FRAME_GLOBAL_RELATIVE_ALT_INT).
    target
        ``(system_id, component_id)`` of the autopilot.
    time_boot_ms
        Our time since start [ms] (wraps at 2**32).
    yaw_rad
        Heading [rad] from north, clockwise; None keeps the current one.
    velocity_ned_m_s
        Feed-forward velocity (north, east, down) [m/s]; None to stop at the point.

    Raises
    ------
    ValueError
        If a value is not finite or a coordinate is out of range.
    """
    _check_finite(lat_deg=lat_deg, lon_deg=lon_deg, relative_alt_m=relative_alt_m)
    if not -90.0 <= lat_deg <= 90.0 or not -180.0 <= lon_deg <= 180.0:
        raise ValueError(f"({lat_deg}, {lon_deg}) is not a latitude/longitude in degrees")
    mask, velocity = _mask_and_velocity(yaw_rad, velocity_ned_m_s)
    return mavlink.MAVLink_set_position_target_global_int_message(
        time_boot_ms & 0xFFFFFFFF,
        *target,
        mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        mask,
        round(lat_deg * _DEG_E7),
        round(lon_deg * _DEG_E7),
        relative_alt_m,
        *velocity,
        0.0,
        0.0,
        0.0,
        0.0 if yaw_rad is None else yaw_rad,
        0.0,
    )


def local_position_target(
    north_m: float,
    east_m: float,
    down_m: float,
    *,
    target: tuple[int, int],
    time_boot_ms: int,
    yaw_rad: float | None = None,
    velocity_ned_m_s: tuple[float, float, float] | None = None,
) -> Message:
    """SET_POSITION_TARGET_LOCAL_NED to a point in the local NED frame (MAV_FRAME_LOCAL_NED).

    Parameters
    ----------
    north_m, east_m, down_m
        Position from the autopilot's local origin [m]; down is negative above it.
    target
        ``(system_id, component_id)`` of the autopilot.
    time_boot_ms
        Our time since start [ms] (wraps at 2**32).
    yaw_rad
        Heading [rad] from north, clockwise; None keeps the current one.
    velocity_ned_m_s
        Feed-forward velocity (north, east, down) [m/s]; None to stop at the point.

    Raises
    ------
    ValueError
        If a value is not finite.
    """
    _check_finite(north_m=north_m, east_m=east_m, down_m=down_m)
    mask, velocity = _mask_and_velocity(yaw_rad, velocity_ned_m_s)
    return mavlink.MAVLink_set_position_target_local_ned_message(
        time_boot_ms & 0xFFFFFFFF,
        *target,
        mavlink.MAV_FRAME_LOCAL_NED,
        mask,
        north_m,
        east_m,
        down_m,
        *velocity,
        0.0,
        0.0,
        0.0,
        0.0 if yaw_rad is None else yaw_rad,
        0.0,
    )
