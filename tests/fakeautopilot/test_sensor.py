"""The radiation sensor component and the standalone sensor's tracker."""

from __future__ import annotations

import math

from fakekit import ORIGIN, StubField, wire
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.config import SensorConfig
from fakeautopilot.geodesy import LocalFrame
from fakeautopilot.sensor import AutopilotTracker, RadiationSensor


def test_publishes_readings_at_rate_with_the_autopilot_clock() -> None:
    field = StubField()
    sensor = RadiationSensor(SensorConfig(name="GAMMA", rate_hz=4.0), field)
    out = []
    for k in range(101):  # 2 s at 50 Hz
        t = 0.02 * k
        out += [(t, m) for m in sensor.tick(t, (1.0 + t, 2.0), 5000 + round(t * 1000))]
    values = [(t, m) for t, m in out if m.get_type() == "NAMED_VALUE_FLOAT"]
    beats = [m for _, m in out if m.get_type() == "HEARTBEAT"]
    assert len(values) == 9 and len(beats) == 3  # t = 0, 0.25, ..., 2.0 ; 0, 1, 2
    t, last = values[-1]
    assert last.name == "GAMMA" and last.time_boot_ms == 5000 + round(t * 1000)
    assert last.value == 100.0 + 10.0 * (1.0 + t) + 2.0  # the field at the true position
    assert field.positions[-1] == (1.0 + t, 2.0)
    assert (
        beats[0].type == mavlink.MAV_TYPE_GENERIC
        and beats[0].autopilot == mavlink.MAV_AUTOPILOT_INVALID
    )


def test_no_position_means_heartbeat_only() -> None:
    sensor = RadiationSensor(SensorConfig(), StubField())
    assert [m.get_type() for m in sensor.tick(0.0, None, 0)] == ["HEARTBEAT"]
    assert [m.get_type() for m in sensor.tick(0.01, (0.0, 0.0), 10)] == ["NAMED_VALUE_FLOAT"]


def test_tracker_places_global_position_in_the_mission_frame_and_follows_the_clock() -> None:
    frame = LocalFrame(ORIGIN.lat_deg, ORIGIN.lon_deg, ORIGIN.alt_m)
    tracker = AutopilotTracker(frame)
    lat, lon, alt = frame.to_geodetic(1.5, -0.5, 2.0)
    position = mavlink.MAVLink_global_position_int_message(
        7000, round(lat * 1e7), round(lon * 1e7), round(alt * 1000), 2000, 100, 50, 0, 0
    )
    tracker.apply(wire(position, 1, 1), 10.0)  # ignored: no autopilot heartbeat yet
    assert tracker.fix is None
    tracker.apply(wire(mavlink.MAVLink_heartbeat_message(2, 12, 0, 0, 3, 3), 1, 1), 10.0)
    tracker.apply(wire(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3), 255, 190), 10.0)
    assert tracker.system_id == 1
    tracker.apply(wire(position, 1, 1), 10.05)
    x, y = tracker.position_xy_m(10.05)
    assert math.hypot(x - 1.5, y + 0.5) < 0.01
    x2, y2 = tracker.position_xy_m(11.05)  # extrapolated with vx=1 m/s north, vy=0.5 m/s east
    assert math.hypot(x2 - 2.0, y2 - 0.5) < 0.01
    assert tracker.time_boot_ms(11.05) == 8000
    assert tracker.position_xy_m(12.5) is None  # stale
