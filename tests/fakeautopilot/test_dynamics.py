"""The point-mass copter: limits, arrival, ground."""

from __future__ import annotations

import math

import pytest

from fakeautopilot.dynamics import (
    Kinematics,
    MotionLimits,
    PositionCommand,
    VelocityCommand,
    advance,
    step,
)

LIMITS = MotionLimits(1.5, 1.0, 0.8, 2.0, 2.0)


def _fly(command, seconds: float, state: Kinematics | None = None, dt: float = 0.02):
    state = state or Kinematics.at_rest((0.0, 0.0, -2.0))
    trace = [state]
    for _ in range(round(seconds / dt)):
        state = step(state, command, LIMITS, dt)
        trace.append(state)
    return trace


def test_speed_and_acceleration_limits_hold_on_a_long_leg() -> None:
    trace = _fly(PositionCommand((20.0, 0.0, -2.0)), 8.0)
    speeds = [math.hypot(*s.velocity_ned_m_s[:2]) for s in trace]
    accels = [math.hypot(*s.accel_ned_m_s2[:2]) for s in trace]
    assert max(speeds) <= 1.5 + 1e-9 and max(speeds) > 1.49
    assert max(accels) <= 2.0 + 1e-9


def test_arrives_without_overshooting_more_than_2cm() -> None:
    trace = _fly(PositionCommand((3.0, -2.0, -4.0)), 15.0)
    final = trace[-1].position_ned_m
    assert math.dist(final, (3.0, -2.0, -4.0)) < 0.005
    overshoot = max(s.position_ned_m[0] for s in trace) - 3.0
    assert overshoot < 0.02


def test_climb_and_descent_limits_differ() -> None:
    up = _fly(PositionCommand((0.0, 0.0, -10.0)), 5.0)
    down = _fly(PositionCommand((0.0, 0.0, 8.0)), 5.0, Kinematics.at_rest((0.0, 0.0, -10.0)))
    assert min(s.velocity_ned_m_s[2] for s in up) >= -1.0 - 1e-9
    assert max(s.velocity_ned_m_s[2] for s in down) <= 0.8 + 1e-9


def test_ground_stops_a_descent_and_motors_off_falls() -> None:
    landed = _fly(PositionCommand((0.0, 0.0, 1.0), descent_speed_m_s=0.5), 8.0)[-1]
    assert landed.position_ned_m[2] == 0.0 and landed.on_ground
    fallen = advance(Kinematics.at_rest((0.0, 0.0, -3.0)), None, LIMITS, 2.0, 0.02)
    assert fallen.on_ground


def test_velocity_command_is_clipped_and_yaw_turns_at_a_bounded_rate() -> None:
    state = advance(
        Kinematics.at_rest((0.0, 0.0, -2.0)),
        VelocityCommand((5.0, 5.0, 0.0), math.pi / 2),
        LIMITS,
        3.0,
        0.02,
    )
    assert abs(math.hypot(*state.velocity_ned_m_s[:2]) - 1.5) < 1e-4
    assert abs(state.yaw_rad - math.pi / 2) < 1e-6
    half = advance(
        Kinematics.at_rest((0.0, 0.0, -2.0)),
        VelocityCommand((0, 0, 0), math.pi / 2),
        LIMITS,
        0.5,
        0.02,
    )
    assert abs(half.yaw_rad - math.radians(45.0)) < 1e-6


def test_substeps_match_small_steps() -> None:
    command = PositionCommand((2.0, 1.0, -3.0))
    coarse = advance(Kinematics.at_rest((0.0, 0.0, 0.0)), command, LIMITS, 1.0, 0.02)
    fine = _fly(command, 1.0, Kinematics.at_rest((0.0, 0.0, 0.0)))[-1]
    assert math.dist(coarse.position_ned_m, fine.position_ned_m) < 1e-9


def test_a_position_with_velocity_feed_forward_is_flown_through_not_stopped_at() -> None:
    # a point moving east at 1 m/s, re-sent as it moves (as a companion streams it)
    state = Kinematics.at_rest((0.0, 0.0, -2.0))
    dt = 0.02
    for k in range(250):
        t = k * dt
        command = PositionCommand((0.0, 1.0 * t, -2.0), velocity_ff_ned_m_s=(0.0, 1.0, 0.0))
        state = step(state, command, LIMITS, dt)
    # 5 s on, the vehicle moves with the point at its speed, close behind it
    assert state.velocity_ned_m_s[1] == pytest.approx(1.0, abs=0.02)
    assert 5.0 - state.position_ned_m[1] < 0.05


def test_feed_forward_is_capped_at_the_speed_limit() -> None:
    command = PositionCommand((0.0, 0.0, -2.0), velocity_ff_ned_m_s=(0.0, 5.0, 0.0))
    trace = _fly(command, 2.0)
    assert max(math.hypot(*s.velocity_ned_m_s[:2]) for s in trace) <= 1.5 + 1e-9
