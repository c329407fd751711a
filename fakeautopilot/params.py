"""The parameter table of each flavour: a small, honest set that the fake acts on.

Every parameter here changes what the vehicle does; there are no decorative
ones. Values are stored in the autopilot's own units (ArduPilot speaks cm/s and
cm) and converted to SI through ``si(role)``, where ``role`` is the
``VehicleConfig`` field the parameter overrides.

On the wire PX4 sends integer parameters *bytewise* (the int's four bytes
reinterpreted as the float ``param_value``), ArduPilot casts them to float:
MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE vs _C_CAST in AUTOPILOT_VERSION.

>>> from companion.config import VehicleConfig
>>> table = ParamTable(Flavour.ARDUPILOT, VehicleConfig())
>>> table.get("WPNAV_SPEED"), table.si("max_speed_horizontal_m_s")
(150.0, 1.5)
>>> px4 = ParamTable(Flavour.PX4, VehicleConfig())
>>> px4.get("COM_OBL_RC_ACT"), px4.decode_wire("COM_OBL_RC_ACT", px4.wire_value("COM_OBL_RC_ACT"))
(4, 4)
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.config import VehicleConfig
from fakeautopilot.modes import Flavour

__all__ = ["ParamSpec", "ParamTable", "offboard_loss_action_code"]

REAL32 = int(mavlink.MAV_PARAM_TYPE_REAL32)
INT32 = int(mavlink.MAV_PARAM_TYPE_INT32)
INT16 = int(mavlink.MAV_PARAM_TYPE_INT16)
INT8 = int(mavlink.MAV_PARAM_TYPE_INT8)

# PX4 COM_OBL_RC_ACT values: 3 Return, 4 Land, 5 Hold.
_PX4_OBL_CODES = {"return": 3, "land": 4, "hold": 5}
_INT_RANGES = {INT8: (-128, 127), INT16: (-32768, 32767), INT32: (-(2**31), 2**31 - 1)}


def offboard_loss_action_code(action: str) -> int:
    """PX4 ``COM_OBL_RC_ACT`` code of a ``VehicleConfig.offboard_loss_action``."""
    return _PX4_OBL_CODES[action]


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: its MAVLink type, the config role it overrides, its unit scale."""

    name: str
    param_type: int
    role: str | None
    to_si: float = 1.0
    minimum: float = 0.0
    maximum: float = 1.0e6

    @property
    def is_integer(self) -> bool:
        return self.param_type != REAL32


def _px4_specs() -> tuple[ParamSpec, ...]:
    return (
        ParamSpec("MIS_TAKEOFF_ALT", REAL32, "takeoff_alt_m", maximum=1000.0),
        ParamSpec("COM_OF_LOSS_T", REAL32, "offboard_loss_timeout_s", minimum=0.1, maximum=60.0),
        ParamSpec("COM_OBL_RC_ACT", INT32, "offboard_loss_action", maximum=7),
        ParamSpec("COM_FAIL_ACT_T", REAL32, "failsafe_hold_s", maximum=25.0),
        ParamSpec("COM_DISARM_PRFLT", REAL32, "disarm_unflown_s", minimum=0.1, maximum=60.0),
        ParamSpec("COM_DISARM_LAND", REAL32, "disarm_landed_s", maximum=20.0),
        ParamSpec("MPC_XY_VEL_MAX", REAL32, "max_speed_horizontal_m_s", minimum=0.1, maximum=20.0),
        ParamSpec("MPC_Z_VEL_MAX_UP", REAL32, "max_speed_up_m_s", minimum=0.1, maximum=8.0),
        ParamSpec("MPC_Z_VEL_MAX_DN", REAL32, "max_speed_down_m_s", minimum=0.1, maximum=4.0),
        ParamSpec("MPC_ACC_HOR", REAL32, "max_accel_horizontal_m_s2", minimum=0.1, maximum=15.0),
        ParamSpec("MPC_ACC_UP_MAX", REAL32, "max_accel_vertical_m_s2", minimum=0.1, maximum=15.0),
        ParamSpec("MPC_LAND_SPEED", REAL32, "land_speed_m_s", minimum=0.1, maximum=4.0),
        ParamSpec("RTL_RETURN_ALT", REAL32, "return_alt_m", maximum=150.0),
        ParamSpec("BAT1_CAPACITY", REAL32, "battery_capacity_mah", minimum=1.0, maximum=1.0e5),
        ParamSpec("MAV_SIGN_CFG", INT32, "sign_cfg", maximum=2),
    )


def _ardupilot_specs() -> tuple[ParamSpec, ...]:
    cm = 0.01
    return (
        ParamSpec("WPNAV_SPEED", REAL32, "max_speed_horizontal_m_s", cm, 10.0, 2000.0),
        ParamSpec("WPNAV_SPEED_UP", REAL32, "max_speed_up_m_s", cm, 10.0, 1000.0),
        ParamSpec("WPNAV_SPEED_DN", REAL32, "max_speed_down_m_s", cm, 10.0, 500.0),
        ParamSpec("WPNAV_ACCEL", REAL32, "max_accel_horizontal_m_s2", cm, 50.0, 500.0),
        ParamSpec("WPNAV_ACCEL_Z", REAL32, "max_accel_vertical_m_s2", cm, 50.0, 500.0),
        ParamSpec("LAND_SPEED", INT16, "land_speed_m_s", cm, 30.0, 200.0),
        ParamSpec("RTL_ALT", INT32, "return_alt_m", cm, 30.0, 300000.0),
        ParamSpec("DISARM_DELAY", INT8, "disarm_unflown_s", 1.0, 0.0, 127.0),
        ParamSpec("GUID_TIMEOUT", REAL32, "guided_timeout_s", 1.0, 0.1, 5.0),
        ParamSpec("BATT_CAPACITY", INT32, "battery_capacity_mah", 1.0, 1.0, 1.0e6),
    )


class ParamTable:
    """Parameters of one flavour, initialised from ``VehicleConfig``.

    Parameters
    ----------
    flavour
        PX4 or ArduPilot: which names, types and wire encoding.
    config
        Defaults for every parameter (converted to the autopilot's units).
    """

    def __init__(self, flavour: Flavour, config: VehicleConfig) -> None:
        self.flavour = flavour
        self.config = config
        self.specs = _px4_specs() if flavour is Flavour.PX4 else _ardupilot_specs()
        self._by_name = {spec.name: spec for spec in self.specs}
        self._by_role = {spec.role: spec for spec in self.specs if spec.role}
        self._values: dict[str, float | int] = {}
        for spec in self.specs:
            assert spec.role is not None
            default = getattr(config, spec.role)
            if spec.role == "offboard_loss_action":
                self._values[spec.name] = offboard_loss_action_code(default)
            else:
                raw = default / spec.to_si
                self._values[spec.name] = round(raw) if spec.is_integer else float(raw)

    def __len__(self) -> int:
        return len(self.specs)

    def __contains__(self, name: object) -> bool:
        return name in self._by_name

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(spec.name for spec in self.specs)

    def index(self, name: str) -> int:
        return self.names.index(name)

    def get(self, name: str) -> float | int:
        """The value in the autopilot's units."""
        return self._values[name]

    def si(self, role: str) -> float:
        """The SI value of the parameter standing for config field ``role``, or the config's."""
        spec = self._by_role.get(role)
        if spec is None:
            return float(getattr(self.config, role))
        return float(self._values[spec.name]) * spec.to_si

    def set(self, name: str, value: float) -> bool:
        """Set ``name`` (autopilot units), clamped to its range; ``False`` if unknown."""
        spec = self._by_name.get(name)
        if spec is None:
            return False
        clamped = min(max(value, spec.minimum), spec.maximum)
        self._values[name] = round(clamped) if spec.is_integer else float(clamped)
        return True

    # -- wire encoding -------------------------------------------------------

    def wire_value(self, name: str) -> float:
        """``PARAM_VALUE.param_value`` of ``name`` in this flavour's encoding."""
        spec = self._by_name[name]
        value = self._values[name]
        if spec.is_integer and self.flavour is Flavour.PX4:
            return float(struct.unpack("<f", struct.pack("<i", int(value)))[0])
        return float(value)

    def decode_wire(self, name: str, wire: float) -> float | int:
        """The value a ``PARAM_SET.param_value`` carries for ``name``."""
        spec = self._by_name[name]
        if not spec.is_integer:
            return float(wire)
        if self.flavour is Flavour.PX4:
            return int(struct.unpack("<i", struct.pack("<f", wire))[0])
        low, high = _INT_RANGES[spec.param_type]
        return int(min(max(round(wire), low), high))

    def value_message(self, name: str) -> mavlink.MAVLink_param_value_message:
        """The PARAM_VALUE that reports ``name``."""
        spec = self._by_name[name]
        return mavlink.MAVLink_param_value_message(
            name.encode("ascii"),
            self.wire_value(name),
            spec.param_type,
            len(self.specs),
            self.index(name),
        )
