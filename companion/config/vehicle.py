"""The parts of a mission file about the real world, read by the companion and the simulator.

``origin`` places the mission's local frame on the Earth; ``sensor`` says how
the radiation sensor appears on MAVLink.

>>> SensorConfig().component_id
158
"""

from __future__ import annotations

from pydantic import Field, field_validator

from companion.config.base import Frozen, Positive, Vec2

__all__ = ["Origin", "SensorConfig"]


class Origin(Frozen):
    """WGS84 origin of the mission's local frame (x east, y north, metres)."""

    lat_deg: float = Field(ge=-90, le=90)
    lon_deg: float = Field(ge=-180, le=180)
    alt_m: float = 0.0


class SensorConfig(Frozen):
    """The radiation sensor as it appears on MAVLink (both sides read this)."""

    name: str = Field(default="RAD_CPS", min_length=1, max_length=10)
    component_id: int = Field(default=158, ge=1, le=255)
    rate_hz: Positive = 5.0
    valid_range: Vec2 = (0.0, 1.0e7)
    units: str = Field(default="counts", min_length=1)  # what a reading is in, for the crew

    @field_validator("valid_range")
    @classmethod
    def _ordered(cls, value: Vec2) -> Vec2:
        if not value[0] < value[1]:
            raise ValueError("must be [low, high] with low < high")
        return value
