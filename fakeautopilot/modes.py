"""Flight modes and how each autopilot encodes them in ``custom_mode``.

One internal ``FlightMode`` says what the vehicle does; the two tables below
say how PX4 and ArduCopter name and number it. PX4 packs its main mode in bits
16-23 and its sub mode (for AUTO) in bits 24-31 of ``HEARTBEAT.custom_mode``;
ArduCopter sends its mode number as is.

>>> encode_custom_mode(Flavour.PX4, FlightMode.OFFBOARD)
393216
>>> hex(encode_custom_mode(Flavour.PX4, FlightMode.HOLD))
'0x3040000'
>>> decode_custom_mode(Flavour.ARDUPILOT, 4)
<FlightMode.GUIDED: 'guided'>
>>> mode_name(Flavour.PX4, FlightMode.HOLD)
'AUTO.LOITER'
"""

from __future__ import annotations

import enum

from pymavlink.dialects.v20 import ardupilotmega as mavlink

__all__ = [
    "Flavour",
    "FlightMode",
    "decode_custom_mode",
    "decode_set_mode",
    "encode_custom_mode",
    "mode_from_name",
    "mode_name",
]


class Flavour(enum.Enum):
    """Which autopilot the fake impersonates."""

    PX4 = "px4"
    ARDUPILOT = "ardupilot"

    @property
    def mav_autopilot(self) -> int:
        """``HEARTBEAT.autopilot``: MAV_AUTOPILOT_PX4 (12) or ARDUPILOTMEGA (3)."""
        if self is Flavour.PX4:
            return int(mavlink.MAV_AUTOPILOT_PX4)
        return int(mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA)


class FlightMode(enum.Enum):
    """What the vehicle does; a flavour may lack some (PX4 has no GUIDED)."""

    MANUAL = "manual"
    STABILIZED = "stabilized"
    ALTITUDE = "altitude"
    POSITION = "position"
    HOLD = "hold"
    TAKEOFF = "takeoff"
    LAND = "land"
    RETURN = "return"
    MISSION = "mission"
    OFFBOARD = "offboard"
    GUIDED = "guided"


# PX4 main modes (px4_custom_mode.h) and AUTO sub modes.
_PX4_MANUAL, _PX4_ALTCTL, _PX4_POSCTL, _PX4_AUTO, _PX4_OFFBOARD, _PX4_STABILIZED = 1, 2, 3, 4, 6, 7
_PX4_AUTO_TAKEOFF, _PX4_AUTO_LOITER, _PX4_AUTO_MISSION, _PX4_AUTO_RTL, _PX4_AUTO_LAND = (
    2,
    3,
    4,
    5,
    6,
)

_PX4: dict[FlightMode, tuple[int, int, str]] = {
    FlightMode.MANUAL: (_PX4_MANUAL, 0, "MANUAL"),
    FlightMode.ALTITUDE: (_PX4_ALTCTL, 0, "ALTCTL"),
    FlightMode.POSITION: (_PX4_POSCTL, 0, "POSCTL"),
    FlightMode.TAKEOFF: (_PX4_AUTO, _PX4_AUTO_TAKEOFF, "AUTO.TAKEOFF"),
    FlightMode.HOLD: (_PX4_AUTO, _PX4_AUTO_LOITER, "AUTO.LOITER"),
    FlightMode.MISSION: (_PX4_AUTO, _PX4_AUTO_MISSION, "AUTO.MISSION"),
    FlightMode.RETURN: (_PX4_AUTO, _PX4_AUTO_RTL, "AUTO.RTL"),
    FlightMode.LAND: (_PX4_AUTO, _PX4_AUTO_LAND, "AUTO.LAND"),
    FlightMode.OFFBOARD: (_PX4_OFFBOARD, 0, "OFFBOARD"),
    FlightMode.STABILIZED: (_PX4_STABILIZED, 0, "STABILIZED"),
}

# ArduCopter mode numbers (ArduCopter/mode.h).
_ARDUCOPTER: dict[FlightMode, tuple[int, str]] = {
    FlightMode.STABILIZED: (0, "STABILIZE"),
    FlightMode.ALTITUDE: (2, "ALT_HOLD"),
    FlightMode.MISSION: (3, "AUTO"),
    FlightMode.GUIDED: (4, "GUIDED"),
    FlightMode.POSITION: (5, "LOITER"),
    FlightMode.RETURN: (6, "RTL"),
    FlightMode.LAND: (9, "LAND"),
    FlightMode.HOLD: (17, "BRAKE"),
}


def available_modes(flavour: Flavour) -> tuple[FlightMode, ...]:
    """The modes ``flavour`` has."""
    return tuple(_PX4 if flavour is Flavour.PX4 else _ARDUCOPTER)


def encode_custom_mode(flavour: Flavour, mode: FlightMode) -> int:
    """``HEARTBEAT.custom_mode`` of ``mode``; ``KeyError`` if the flavour lacks it."""
    if flavour is Flavour.PX4:
        main, sub, _ = _PX4[mode]
        return (main << 16) | (sub << 24)
    return _ARDUCOPTER[mode][0]


def decode_custom_mode(flavour: Flavour, custom_mode: int) -> FlightMode | None:
    """The mode a ``custom_mode`` names, or ``None`` if it names none."""
    if flavour is Flavour.PX4:
        return _decode_px4((custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF)
    for mode, (number, _) in _ARDUCOPTER.items():
        if number == custom_mode:
            return mode
    return None


def _decode_px4(main: int, sub: int) -> FlightMode | None:
    for mode, (m, s, _) in _PX4.items():
        if m == main and (main != _PX4_AUTO or s == sub):  # PX4 ignores sub outside AUTO
            return mode
    if main == _PX4_AUTO and sub == 0:
        return FlightMode.HOLD  # PX4 treats bare AUTO as AUTO.LOITER
    return None


def decode_set_mode(
    flavour: Flavour, base_mode: float, custom: float, sub: float
) -> FlightMode | None:
    """The mode asked for by MAV_CMD_DO_SET_MODE (176) params 1-3.

    PX4 reads main mode from param2 and sub mode from param3; ArduCopter reads
    its mode number from param2. Both need MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    in param1.
    """
    if not int(base_mode) & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
        return None
    if flavour is Flavour.PX4:
        return _decode_px4(int(custom), int(sub))
    return decode_custom_mode(flavour, int(custom))


def mode_name(flavour: Flavour, mode: FlightMode) -> str:
    """The autopilot's own name for ``mode`` (``AUTO.LOITER``, ``GUIDED``)."""
    if flavour is Flavour.PX4:
        return _PX4[mode][2] if mode in _PX4 else mode.name
    return _ARDUCOPTER[mode][1] if mode in _ARDUCOPTER else mode.name


def mode_from_name(flavour: Flavour, name: str) -> FlightMode | None:
    """Inverse of ``mode_name`` (case-insensitive), also accepting ``FlightMode`` values."""
    wanted = name.strip().upper()
    for mode in available_modes(flavour):
        if mode_name(flavour, mode) == wanted or mode.value.upper() == wanted:
            return mode
    return None
