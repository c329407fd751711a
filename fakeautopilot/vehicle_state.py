"""The fake vehicle's records: what it sends, what it reports, what a reboot resets.

``Outgoing`` (a message and the link it goes on) and ``VehicleStatus`` (the
one-shot view) are what :class:`~fakeautopilot.vehicle.FakeVehicle` hands
out; ``LinkKind`` and ``LandedState`` what it is told and tells. The
underscored records are the vehicle's own working state, shared by the
``fakeautopilot.vehicle*`` modules and nothing else: ``_State`` (everything a
reboot resets), a link's streams (``_Link``), a command being answered
(``_CommandRequest``), the offboard and GUIDED targets, the battery, and the
two sets of modes that hold a position or fly by themselves.
"""

from __future__ import annotations

import enum
from collections.abc import Hashable
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from fakeautopilot.dynamics import Command
from fakeautopilot.modes import FlightMode
from fakeautopilot.telemetry import StreamTable

__all__ = ["AUTOPILOT_COMPONENT", "LandedState", "LinkId", "LinkKind", "Outgoing", "VehicleStatus"]

LinkId = Hashable
AUTOPILOT_COMPONENT = 1

_POSITION_MODES = {
    FlightMode.POSITION,
    FlightMode.HOLD,
    FlightMode.TAKEOFF,
    FlightMode.RETURN,
    FlightMode.MISSION,
    FlightMode.OFFBOARD,
    FlightMode.GUIDED,
}
_AUTO_MODES = {
    FlightMode.HOLD,
    FlightMode.TAKEOFF,
    FlightMode.RETURN,
    FlightMode.MISSION,
    FlightMode.LAND,
}


class LinkKind(enum.Enum):
    """What is on the other end: a ground station or an onboard computer (PX4 rates differ)."""

    GCS = "gcs"
    ONBOARD = "onboard"


class LandedState(enum.IntEnum):
    """MAV_LANDED_STATE."""

    ON_GROUND = mavlink.MAV_LANDED_STATE_ON_GROUND
    IN_AIR = mavlink.MAV_LANDED_STATE_IN_AIR
    TAKEOFF = mavlink.MAV_LANDED_STATE_TAKEOFF
    LANDING = mavlink.MAV_LANDED_STATE_LANDING


class _ReturnPhase(enum.Enum):
    CLIMB = "climb"
    TRANSIT = "transit"
    DESCEND = "descend"


@dataclass(frozen=True)
class Outgoing:
    """A message to send from ``component_id`` on ``link`` (``None``: every link)."""

    message: mavlink.MAVLink_message
    link: LinkId | None = None
    component_id: int = AUTOPILOT_COMPONENT


@dataclass(frozen=True)
class VehicleStatus:
    """A one-shot view for the status line and for tests."""

    t_s: float
    mode: str
    flight_mode: FlightMode
    armed: bool
    landed_state: LandedState
    position_ned_m: tuple[float, float, float]
    mission_xy_m: tuple[float, float]
    battery_fraction: float
    gps_ok: bool
    rebooting: bool


@dataclass
class _Link:
    kind: LinkKind
    streams: StreamTable
    heartbeat_next_t: float | None = None
    named_value_sent: int = 0


@dataclass
class _CommandRequest:
    command: int
    params: tuple[float, float, float, float, float, float, float]
    source: tuple[int, int]
    link: LinkId
    confirmation: int
    frame: int | None = None  # COMMAND_INT's frame


@dataclass
class _NamedValue:
    name: str
    value: float
    time_boot_ms: int
    count: int = 0


@dataclass
class _Offboard:
    target: Command = None
    last_t: float | None = None
    stream_start_t: float | None = None


@dataclass
class _Guided:
    target: Command = None
    target_t: float = 0.0
    takeoff_down_m: float | None = None
    takeoff_xy: tuple[float, float] = (0.0, 0.0)


@dataclass
class _Battery:
    used_mah: float = 0.0
    failsafe_done: bool = False
    critical_done: bool = False


@dataclass
class _State:
    """Everything a reboot resets."""

    boot_t: float
    mode: FlightMode
    armed: bool = False
    armed_t: float = 0.0
    has_flown: bool = False
    touchdown_t: float | None = None
    hold_ned_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    takeoff_ned_m: tuple[float, float, float] | None = None
    return_phase: _ReturnPhase = _ReturnPhase.CLIMB
    return_height_m: float = 0.0
    failsafe_action_t: float | None = None
    offboard: _Offboard = field(default_factory=_Offboard)
    guided: _Guided = field(default_factory=_Guided)
    accepted: dict[tuple[int, int], tuple[object, float]] = field(default_factory=dict)
    critical: bool = False
