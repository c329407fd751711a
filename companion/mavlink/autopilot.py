"""Which autopilot is there, and its flight modes: ``custom_mode`` to a name and back.

`identify_autopilot` tells an autopilot's HEARTBEAT from those of ground
stations, cameras, gimbals and other companions, and says whether it is
PX4 or ArduPilot.

PX4 packs its mode into ``custom_mode`` [uint32] as::

    bits 16..23  main mode   (1 MANUAL, 2 ALTCTL, 3 POSCTL, 4 AUTO, 5 ACRO, 6 OFFBOARD, ...)
    bits 24..31  sub mode    (AUTO only: 2 TAKEOFF, 3 LOITER, 4 MISSION, 5 RTL, 6 LAND, ...)

and is set with MAV_CMD_DO_SET_MODE(param1 = MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
param2 = main mode, param3 = sub mode). ArduPilot's ``custom_mode`` is the
mode number itself, set with param2. Mode numbers differ between ArduPilot
vehicles; this table is ArduCopter's, the vehicle this project flies.

Names are PX4's own (``"AUTO.LOITER"``, as QGroundControl's and MAVSDK's
logs show them) and ArduPilot's own (``"GUIDED"``). `encode_mode` also takes
PX4's ``"HOLD"``, the user-facing name of AUTO.LOITER.

Examples
--------
>>> from companion.mavlink.codec import Codec
>>> px4 = Codec(system_id=1, component_id=1)
>>> [hb] = Codec().receive_data(px4.encode(px4.mav.heartbeat_encode(2, 12, 129, 6 << 16, 4)))
>>> identify_autopilot(hb)
AutopilotInfo(system_id=1, component_id=1, autopilot=<Autopilot.PX4: 12>, vehicle_type=2)
>>> decode_mode(Autopilot.PX4, 6 << 16)
'OFFBOARD'
>>> decode_mode(Autopilot.PX4, (4 << 16) | (3 << 24))
'AUTO.LOITER'
>>> decode_mode(Autopilot.ARDUPILOT, 4)
'GUIDED'
>>> encode_mode(Autopilot.PX4, "HOLD")
(1, 4, 3)
>>> encode_mode(Autopilot.ARDUPILOT, "LAND")
(1, 9, 0)
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.errors import UnsupportedMode
from companion.mavlink.codec import Message

__all__ = [
    "ARDUCOPTER_MODES",
    "NON_VEHICLE_TYPES",
    "PX4_MODES",
    "Autopilot",
    "AutopilotInfo",
    "decode_mode",
    "encode_mode",
    "identify_autopilot",
]


class Autopilot(enum.Enum):
    """Autopilot families the companion knows; values are MAV_AUTOPILOT numbers."""

    ARDUPILOT = mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA  # 3
    PX4 = mavlink.MAV_AUTOPILOT_PX4  # 12
    OTHER = -1

    @classmethod
    def from_heartbeat(cls, autopilot: int) -> Autopilot:
        """The family for a HEARTBEAT ``autopilot`` field."""
        try:
            return cls(autopilot)
        except ValueError:
            return cls.OTHER


NON_VEHICLE_TYPES = frozenset(
    {
        mavlink.MAV_TYPE_GCS,
        mavlink.MAV_TYPE_ONBOARD_CONTROLLER,
        mavlink.MAV_TYPE_GIMBAL,
        mavlink.MAV_TYPE_ADSB,
        mavlink.MAV_TYPE_CAMERA,
        mavlink.MAV_TYPE_CHARGING_STATION,
        mavlink.MAV_TYPE_FLARM,
        mavlink.MAV_TYPE_SERVO,
        mavlink.MAV_TYPE_ODID,
        mavlink.MAV_TYPE_ANTENNA_TRACKER,
        mavlink.MAV_TYPE_BATTERY,
        mavlink.MAV_TYPE_PARACHUTE,
        mavlink.MAV_TYPE_LOG,
        mavlink.MAV_TYPE_OSD,
        mavlink.MAV_TYPE_IMU,
        mavlink.MAV_TYPE_GPS,
        mavlink.MAV_TYPE_WINCH,
    }
)
"""HEARTBEAT ``type`` values of components that are not a vehicle's autopilot."""


@dataclass(frozen=True)
class AutopilotInfo:
    """The autopilot found on the link.

    Attributes
    ----------
    system_id, component_id
        Its MAVLink ids: where commands go, and whose telemetry counts.
    autopilot
        Its `Autopilot` family.
    vehicle_type
        Its HEARTBEAT ``type`` (MAV_TYPE: 2 quadrotor, 13 hexarotor...).
    """

    system_id: int
    component_id: int
    autopilot: Autopilot
    vehicle_type: int

    @property
    def target(self) -> tuple[int, int]:
        """``(system_id, component_id)``, for commands."""
        return self.system_id, self.component_id


def identify_autopilot(heartbeat: Message) -> AutopilotInfo | None:
    """The `AutopilotInfo` if `heartbeat` comes from an autopilot, else None.

    An autopilot's heartbeat has ``autopilot != MAV_AUTOPILOT_INVALID`` and a
    ``type`` that is a vehicle (not in `NON_VEHICLE_TYPES`).
    """
    if heartbeat.get_type() != "HEARTBEAT":
        return None
    if heartbeat.autopilot == mavlink.MAV_AUTOPILOT_INVALID:
        return None
    if heartbeat.type in NON_VEHICLE_TYPES:
        return None
    return AutopilotInfo(
        heartbeat.get_srcSystem(),
        heartbeat.get_srcComponent(),
        Autopilot.from_heartbeat(heartbeat.autopilot),
        int(heartbeat.type),
    )


PX4_MODES: dict[str, tuple[int, int]] = {
    "MANUAL": (1, 0),
    "ALTCTL": (2, 0),
    "POSCTL": (3, 0),
    "POSCTL.ORBIT": (3, 1),
    "AUTO.READY": (4, 1),
    "AUTO.TAKEOFF": (4, 2),
    "AUTO.LOITER": (4, 3),
    "AUTO.MISSION": (4, 4),
    "AUTO.RTL": (4, 5),
    "AUTO.LAND": (4, 6),
    "AUTO.FOLLOW_TARGET": (4, 8),
    "AUTO.PRECLAND": (4, 9),
    "ACRO": (5, 0),
    "OFFBOARD": (6, 0),
    "STABILIZED": (7, 0),
}
"""PX4 mode name -> (main mode, sub mode), from PX4's ``px4_custom_mode.h``."""

_PX4_ALIASES = {"HOLD": "AUTO.LOITER"}

ARDUCOPTER_MODES: dict[str, int] = {
    "STABILIZE": 0,
    "ACRO": 1,
    "ALT_HOLD": 2,
    "AUTO": 3,
    "GUIDED": 4,
    "LOITER": 5,
    "RTL": 6,
    "CIRCLE": 7,
    "LAND": 9,
    "DRIFT": 11,
    "SPORT": 13,
    "FLIP": 14,
    "AUTOTUNE": 15,
    "POSHOLD": 16,
    "BRAKE": 17,
    "THROW": 18,
    "AVOID_ADSB": 19,
    "GUIDED_NOGPS": 20,
    "SMART_RTL": 21,
    "FLOWHOLD": 22,
    "FOLLOW": 23,
    "ZIGZAG": 24,
    "SYSTEMID": 25,
    "AUTOROTATE": 26,
    "AUTO_RTL": 27,
}
"""ArduCopter mode name -> ``custom_mode`` number, from ArduCopter's ``mode.h``."""

_PX4_BY_NUMBER = {numbers: name for name, numbers in PX4_MODES.items()}
_ARDUCOPTER_BY_NUMBER = {number: name for name, number in ARDUCOPTER_MODES.items()}


def decode_mode(autopilot: Autopilot, custom_mode: int) -> str:
    """The mode name for a HEARTBEAT's ``custom_mode``.

    Parameters
    ----------
    autopilot
        Which family sent the heartbeat.
    custom_mode
        The HEARTBEAT ``custom_mode`` field.

    Returns
    -------
    str
        The mode name; for a number not in the table, ``"UNKNOWN(...)"``
        with the numbers, so a log still says what was seen.
    """
    if autopilot is Autopilot.PX4:
        main, sub = (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF
        name = _PX4_BY_NUMBER.get((main, sub))
        if name is None and main != 4:  # only AUTO's sub modes are distinct modes
            name = _PX4_BY_NUMBER.get((main, 0))
        return name or f"UNKNOWN(main={main},sub={sub})"
    if autopilot is Autopilot.ARDUPILOT:
        return _ARDUCOPTER_BY_NUMBER.get(custom_mode, f"UNKNOWN({custom_mode})")
    return f"UNKNOWN({custom_mode})"


def encode_mode(autopilot: Autopilot, name: str) -> tuple[int, int, int]:
    """MAV_CMD_DO_SET_MODE params 1..3 that select mode `name`.

    Parameters
    ----------
    autopilot
        The target's family (PX4 or ArduPilot).
    name
        A mode name from `PX4_MODES` (or ``"HOLD"``) or `ARDUCOPTER_MODES`;
        case does not matter.

    Returns
    -------
    tuple of int
        ``(base_mode, custom_mode, custom_sub_mode)``: base_mode is always
        MAV_MODE_FLAG_CUSTOM_MODE_ENABLED.

    Raises
    ------
    UnsupportedMode
        If the autopilot has no such mode.
    """
    key = name.upper()
    flag = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    if autopilot is Autopilot.PX4:
        numbers = PX4_MODES.get(_PX4_ALIASES.get(key, key))
        if numbers is not None:
            return (flag, *numbers)
    elif autopilot is Autopilot.ARDUPILOT:
        number = ARDUCOPTER_MODES.get(key)
        if number is not None:
            return (flag, number, 0)
    raise UnsupportedMode(autopilot.name, name)
