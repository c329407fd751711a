"""Point-mass copter dynamics: pure, with the time step passed in.

The state is position and velocity in the local NED frame (north, east, down
[m], origin at the EKF origin on the ground) and yaw [rad]. A command is a
position or a velocity target; the controller is the usual cascade:

    v_des = dir(e) * min(v_max, sqrt(2 a_max |e|), k_p |e|)    # e = p_target - p
    v_des = clip(v_ff + k_p e, v_max)                          # ... with a feed-forward v_ff
    a     = clip(k_v (v_des - v), a_max)
    v    += a dt,  p += v dt                                   # semi-implicit Euler

with horizontal and vertical channels limited separately. The sqrt term is
the fastest speed from which the vehicle can still stop at the target, so it
arrives without overshooting. The ground is ``down = 0``: the vehicle cannot
go below it and stops there.

>>> limits = MotionLimits(1.5, 1.0, 0.8, 2.0, 2.0)
>>> state = Kinematics.at_rest((0.0, 0.0, 0.0))
>>> target = PositionCommand((0.0, 0.0, -2.0))
>>> state = advance(state, target, limits, 6.0, 0.02)
>>> round(state.position_ned_m[2], 2), round(state.velocity_ned_m_s[2], 2)
(-2.0, -0.0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

__all__ = [
    "Kinematics",
    "MotionLimits",
    "PositionCommand",
    "VelocityCommand",
    "advance",
    "step",
]

Vec3 = tuple[float, float, float]

POSITION_GAIN_1_S = 1.5  # k_p [1/s]
VELOCITY_GAIN_1_S = 4.0  # k_v [1/s]
YAW_RATE_MAX_RAD_S = math.radians(90.0)


@dataclass(frozen=True)
class MotionLimits:
    """Speed [m/s] and acceleration [m/s^2] limits of the airframe."""

    speed_horizontal_m_s: float
    speed_up_m_s: float
    speed_down_m_s: float
    accel_horizontal_m_s2: float
    accel_vertical_m_s2: float


@dataclass(frozen=True)
class Kinematics:
    """Vehicle state in local NED: position [m], velocity [m/s], acceleration [m/s^2], yaw [rad]."""

    position_ned_m: Vec3
    velocity_ned_m_s: Vec3
    accel_ned_m_s2: Vec3 = (0.0, 0.0, 0.0)
    yaw_rad: float = 0.0
    yaw_rate_rad_s: float = 0.0

    @classmethod
    def at_rest(cls, position_ned_m: Vec3, yaw_rad: float = 0.0) -> Kinematics:
        return cls(position_ned_m, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), yaw_rad, 0.0)

    @property
    def on_ground(self) -> bool:
        """Touching the ground (``down >= -1 cm``) and not climbing."""
        return self.position_ned_m[2] >= -0.01 and self.velocity_ned_m_s[2] >= -0.05

    @property
    def height_m(self) -> float:
        """Height above the ground [m]."""
        return -self.position_ned_m[2]


@dataclass(frozen=True)
class PositionCommand:
    """Fly to and hold ``position_ned_m``, turning to ``yaw_rad``; optional speed caps [m/s].

    With ``velocity_ff_ned_m_s`` (a SET_POSITION_TARGET with both position and
    velocity, as PX4 and ArduPilot read it) the position is a point on a
    trajectory moving at that velocity: the controller adds the velocity to
    its correction ``k_p e`` instead of stopping at the point.
    """

    position_ned_m: Vec3
    yaw_rad: float | None = None
    speed_limit_m_s: float | None = None
    descent_speed_m_s: float | None = None
    velocity_ff_ned_m_s: Vec3 | None = None


@dataclass(frozen=True)
class VelocityCommand:
    """Fly at ``velocity_ned_m_s``; turn to ``yaw_rad`` if given."""

    velocity_ned_m_s: Vec3
    yaw_rad: float | None = None


Command = PositionCommand | VelocityCommand | None


def _clip_norm2(x: float, y: float, limit: float) -> tuple[float, float]:
    norm = math.hypot(x, y)
    if norm <= limit or norm == 0.0:
        return x, y
    scale = limit / norm
    return x * scale, y * scale


def _approach_speed(distance_m: float, v_max: float, a_max: float) -> float:
    # min(v_max, sqrt(2 a d), k_p d): fastest speed that still stops at the target
    return min(v_max, math.sqrt(2.0 * a_max * distance_m), POSITION_GAIN_1_S * distance_m)


def _desired_velocity(state: Kinematics, command: Command, limits: MotionLimits) -> Vec3:
    if command is None:
        return (0.0, 0.0, 0.0)
    if isinstance(command, VelocityCommand):
        vn, ve = _clip_norm2(*command.velocity_ned_m_s[:2], limits.speed_horizontal_m_s)
        vd = min(max(command.velocity_ned_m_s[2], -limits.speed_up_m_s), limits.speed_down_m_s)
        return (vn, ve, vd)
    pn, pe, pd = state.position_ned_m
    tn, te, td = command.position_ned_m
    en, ee, ed = tn - pn, te - pe, td - pd
    v_h_max = limits.speed_horizontal_m_s
    if command.speed_limit_m_s is not None:
        v_h_max = min(v_h_max, command.speed_limit_m_s)
    if command.velocity_ff_ned_m_s is not None:
        fn, fe, fd = command.velocity_ff_ned_m_s
        k = POSITION_GAIN_1_S
        vn, ve = _clip_norm2(fn + k * en, fe + k * ee, v_h_max)
        vd = min(max(fd + k * ed, -limits.speed_up_m_s), limits.speed_down_m_s)
        return (vn, ve, vd)
    d_h = math.hypot(en, ee)
    if d_h > 1e-9:
        speed = _approach_speed(d_h, v_h_max, limits.accel_horizontal_m_s2)
        vn, ve = en / d_h * speed, ee / d_h * speed
    else:
        vn = ve = 0.0
    v_z_max = limits.speed_down_m_s if ed > 0 else limits.speed_up_m_s
    if ed > 0 and command.descent_speed_m_s is not None:
        v_z_max = min(v_z_max, command.descent_speed_m_s)
    vd = math.copysign(_approach_speed(abs(ed), v_z_max, limits.accel_vertical_m_s2), ed)
    return (vn, ve, vd)


def _wrap_pi(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def step(state: Kinematics, command: Command, limits: MotionLimits, dt: float) -> Kinematics:
    """Advance ``state`` by one step ``dt`` [s] under ``command``.

    ``None`` means motors off: the vehicle falls to the ground (and stays).
    """
    pn, pe, pd = state.position_ned_m
    vn, ve, vd = state.velocity_ned_m_s
    if command is None:
        # motors off: free fall, ground stops it
        an, ae, ad = -VELOCITY_GAIN_1_S * vn, -VELOCITY_GAIN_1_S * ve, 9.81
    else:
        wn, we, wd = _desired_velocity(state, command, limits)
        # a = clip(k_v (v_des - v), a_max), per channel group
        an, ae = _clip_norm2(
            VELOCITY_GAIN_1_S * (wn - vn),
            VELOCITY_GAIN_1_S * (we - ve),
            limits.accel_horizontal_m_s2,
        )
        ad = VELOCITY_GAIN_1_S * (wd - vd)
        ad = min(max(ad, -limits.accel_vertical_m_s2), limits.accel_vertical_m_s2)
    vn, ve, vd = vn + an * dt, ve + ae * dt, vd + ad * dt
    pn, pe, pd = pn + vn * dt, pe + ve * dt, pd + vd * dt
    if pd >= 0.0:  # the ground
        pd = 0.0
        vd = min(vd, 0.0)
        if vd == 0.0:
            vn = ve = 0.0
            an = ae = ad = 0.0
    yaw, yaw_rate = state.yaw_rad, 0.0
    target_yaw = None if command is None else command.yaw_rad
    if target_yaw is not None and math.isfinite(target_yaw):
        error = _wrap_pi(target_yaw - yaw)
        turn = min(max(error, -YAW_RATE_MAX_RAD_S * dt), YAW_RATE_MAX_RAD_S * dt)
        yaw, yaw_rate = _wrap_pi(yaw + turn), turn / dt
    return replace(
        state,
        position_ned_m=(pn, pe, pd),
        velocity_ned_m_s=(vn, ve, vd),
        accel_ned_m_s2=(an, ae, ad),
        yaw_rad=yaw,
        yaw_rate_rad_s=yaw_rate,
    )


def advance(
    state: Kinematics, command: Command, limits: MotionLimits, duration_s: float, max_step_s: float
) -> Kinematics:
    """Advance by ``duration_s`` in equal steps no longer than ``max_step_s``."""
    if duration_s <= 0:
        return state
    n = max(1, math.ceil(duration_s / max_step_s - 1e-9))
    dt = duration_s / n
    for _ in range(n):
        state = step(state, command, limits, dt)
    return state
