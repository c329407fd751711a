"""The pilot's side of the mission: a manual take-off handed over, and a takeover handed back.

The pilot is a ground station on its own link of the fake (``harness.Pilot``),
sending the commands a pilot's transmitter or QGroundControl would.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

from harness import (
    FAST,
    Pilot,
    assert_aborted,
    assert_done,
    faults,
    fly_in_memory,
    heartbeat_modes,
    merge,
    write_mission,
)
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.mission.phases import MissionPhase
from fakeautopilot.modes import Flavour, FlightMode
from fakeautopilot.server import FakeAutopilot


class ManualTakeoff:
    """PX4: arm, take off to the mission height, hover in Hold, then switch to OFFBOARD."""

    def __init__(self, altitude_m: float, origin_alt_m: float) -> None:
        self.altitude_m = altitude_m
        self.origin_alt_m = origin_alt_m
        self.pilot: Pilot | None = None
        self.next_try_t = 6.0  # the estimator warms up first
        self.up_t: float | None = None
        self.offboard_asks = 0
        self.handed_over = False

    def __call__(self, fake: FakeAutopilot, t: float) -> None:
        if self.pilot is None:
            self.pilot = Pilot(fake)
        if fake.vehicle.mode is FlightMode.OFFBOARD:
            self.handed_over = True
        if t < self.next_try_t or self.handed_over:
            return  # after the hand-over, hands off
        self.next_try_t = t + 1.0
        status = fake.vehicle.status(t)
        height_m = -status.position_ned_m[2]
        if not fake.vehicle.armed:
            self.pilot.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        elif height_m < 0.1 and status.flight_mode is not FlightMode.TAKEOFF:
            nan = math.nan
            alt = self.origin_alt_m + self.altitude_m
            self.pilot.command(mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, nan, nan, nan, alt)
        elif height_m > 0.95 * self.altitude_m and status.flight_mode is FlightMode.HOLD:
            if self.up_t is None:
                self.up_t = t
            elif t - self.up_t >= 3.0:  # hover a while, then hand over
                self.pilot.set_mode(FlightMode.OFFBOARD)
                self.offboard_asks += 1


async def test_manual_takeoff_is_handed_over_by_a_mode_switch(tmp_path: Path) -> None:
    path = write_mission(tmp_path, merge(FAST, {"mission": {"takeoff": "manual"}}))
    pilot = ManualTakeoff(altitude_m=2.0, origin_alt_m=0.0)
    flight = await fly_in_memory(path, Flavour.PX4, out=tmp_path, during=pilot, watch_downlink=True)
    assert_done(flight)
    assert pilot.up_t is not None and pilot.offboard_asks == 1  # accepted at the first ask
    # the companion never armed nor took off itself ...
    assert not flight.wire.commands(mavlink.MAV_CMD_COMPONENT_ARM_DISARM)
    assert not flight.wire.commands(mavlink.MAV_CMD_NAV_TAKEOFF)
    assert not flight.wire.commands(mavlink.MAV_CMD_DO_SET_MODE)
    # ... but streamed a hold setpoint before the switch, so PX4 accepted OFFBOARD
    offboard_t = next(t for t, m in heartbeat_modes(flight) if m is FlightMode.OFFBOARD)
    primed = [t for t, _ in flight.wire.setpoints() if t < offboard_t]
    assert primed and offboard_t - primed[0] > 1.0
    assert any("pilot handed over" in e for e in flight.outcome.events)


# a takeover at 60 s to POSITION that the mission may resume from
RESUMABLE_TAKEOVER = merge(
    merge(FAST, {"mission": {"failsafes": {"resume_after_takeover": True}}}),
    faults(pilot_takeovers=[{"at_s": 60, "mode": "position"}]),
)


def switch_once(at_s: float, mode: FlightMode) -> Callable[[FakeAutopilot, float], None]:
    """A pilot who switches the vehicle to ``mode`` once, at ``at_s``."""
    pilot: list[Pilot] = []

    def during(fake: FakeAutopilot, t: float) -> None:
        if not pilot:
            pilot.append(Pilot(fake))
        if t >= at_s and not pilot[0].sent:
            pilot[0].set_mode(mode)

    return during


async def test_a_takeover_handed_back_resumes_when_the_mission_allows(tmp_path: Path) -> None:
    path = write_mission(tmp_path, RESUMABLE_TAKEOVER)
    hand_back = switch_once(70.0, FlightMode.GUIDED)
    flight = await fly_in_memory(
        path, Flavour.ARDUPILOT, out=tmp_path, during=hand_back, watch_downlink=True
    )
    assert_done(flight)
    modes = heartbeat_modes(flight)
    taken = next(t for t, m in modes if t > 59.5 and m is FlightMode.POSITION)
    back = next(t for t, m in modes if t > 69.5 and m is FlightMode.GUIDED)
    assert [t for t, _ in flight.wire.setpoints() if taken < t < back] == []
    assert [t for t, _ in flight.wire.setpoints() if t > back]
    events = flight.outcome.events
    assert any(e.startswith("pilot took over") for e in events)
    assert any(e.startswith("pilot handed back") for e in events)
    assert flight.outcome.phase is MissionPhase.DONE


async def test_a_takeoff_never_handed_over_ends_after_the_wait(tmp_path: Path) -> None:
    overrides = {"mission": {"takeoff": "manual", "failsafes": {"handback_wait_s": 20.0}}}
    path = write_mission(tmp_path, merge(FAST, overrides))
    flight = await fly_in_memory(path, Flavour.PX4, out=tmp_path, watch_downlink=True)
    assert_aborted(flight, "handover")
    assert "within 20 s" in str(flight.outcome.failsafe)
    assert flight.outcome.flight_time_s < 30.0
    assert not flight.wire.commands(mavlink.MAV_CMD_COMPONENT_ARM_DISARM)  # never flew it


async def test_a_pilot_who_lands_instead_of_handing_back_ends_the_mission(tmp_path: Path) -> None:
    path = write_mission(tmp_path, RESUMABLE_TAKEOVER)
    land = switch_once(65.0, FlightMode.LAND)
    flight = await fly_in_memory(path, Flavour.ARDUPILOT, out=tmp_path, during=land)
    assert_aborted(flight, "pilot_takeover")
    assert "landed and disarmed" in str(flight.outcome.failsafe)
    assert not flight.fake.vehicle.armed
    assert len(flight.outcome.path) > 20  # the readings before the takeover are kept
