"""``setpoint_frame: local``: the same mission flown with SET_POSITION_TARGET_LOCAL_NED."""

from __future__ import annotations

import asyncio
import math
from pathlib import Path

import numpy as np
import pytest
from harness import FAST, assert_done, fly_in_memory, merge, write_mission

from companion.mavlink.setpoint import POSITION_ONLY_TYPE_MASK
from fakeautopilot.modes import Flavour

POSITION_VELOCITY_MASK = 3520  # position and velocity; yaw, yaw rate, acceleration ignored


@pytest.mark.parametrize("flavour", list(Flavour))
def test_a_local_ned_mission_flies_and_sends_only_local_setpoints(
    tmp_path: Path, flavour: Flavour
) -> None:
    overrides = merge(
        FAST, {"mission": {"setpoint_frame": "local", "tracker": {"method": "contour"}}}
    )
    path = write_mission(tmp_path, overrides)
    flight = asyncio.run(fly_in_memory(path, flavour, out=tmp_path))
    assert_done(flight)
    setpoints = [m for _, m in flight.wire.setpoints()]
    assert setpoints
    assert {m.get_type() for m in setpoints} == {"SET_POSITION_TARGET_LOCAL_NED"}
    assert {m.coordinate_frame for m in setpoints} == {1}  # MAV_FRAME_LOCAL_NED
    # position only to get there and back; the carrot's position and velocity while following
    assert {m.type_mask for m in setpoints} == {POSITION_ONLY_TYPE_MASK, POSITION_VELOCITY_MASK}
    moving = [m for m in setpoints if m.type_mask == POSITION_VELOCITY_MASK]
    cruise = flight.mission.mission.cruise_speed_m_s
    speeds = [math.hypot(m.vx, m.vy) for m in moving]
    assert len(moving) > 50 and max(speeds) <= cruise + 1e-6
    assert np.median(speeds) == pytest.approx(cruise)  # the carrot walks at cruise speed ...
    # ... but slows where the target is near, as offline: round the contour probe's circle
    probe = [v for v in speeds[:12] if v > 0.1]
    assert probe and max(probe) < 0.8 * cruise
    assert all(m.vz == 0.0 for m in moving)
    altitude = flight.mission.mission.altitude_m
    assert all(math.isclose(m.z, -altitude, abs_tol=1e-6) for m in setpoints)
    assert flight.outcome.estimate is not None  # it flew the loop from these setpoints
