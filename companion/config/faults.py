"""The ``sim.faults`` section: which faults the simulator injects, and when.

``fakeautopilot.faults.FaultPlan`` applies it; see that module for a YAML
example. The empty section injects nothing.

>>> FaultsConfig().link.loss_up_probability
0.0
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, field_validator
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.config.base import Frozen, NonNegative

__all__ = [
    "BatteryDrop",
    "CommandDenial",
    "FaultsConfig",
    "LinkFaults",
    "PilotTakeover",
    "Reboot",
    "SensorFaults",
    "Window",
]

Probability = Annotated[float, Field(ge=0, le=1)]


class Window(Frozen):
    """A stretch of sim time ``[start_s, start_s + duration_s)``."""

    start_s: NonNegative
    duration_s: Annotated[float, Field(gt=0)]

    def holds(self, t: float) -> bool:
        return self.start_s <= t < self.start_s + self.duration_s


class LinkFaults(Frozen):
    """Faults of every external link, applied per packet."""

    loss_up_probability: Probability = 0.0
    loss_down_probability: Probability = 0.0
    duplicate_probability: Probability = 0.0
    reorder_probability: Probability = 0.0
    reorder_delay_s: Annotated[float, Field(gt=0)] = 0.1
    latency_s: NonNegative = 0.0
    jitter_s: NonNegative = 0.0
    blackouts: tuple[Window, ...] = ()


class SensorFaults(Frozen):
    """Faults of the radiation sensor, applied per reading."""

    dropout_probability: Probability = 0.0
    dropouts: tuple[Window, ...] = ()
    garbage_probability: Probability = 0.0
    garbage_kinds: tuple[Literal["nan", "negative", "spike"], ...] = ("nan", "negative", "spike")
    spike_factor: Annotated[float, Field(gt=1)] = 50.0

    @field_validator("garbage_kinds")
    @classmethod
    def _some(cls, value: tuple[str, ...]) -> tuple[str, ...]:
        if not value:
            raise ValueError("must name at least one kind")
        return value


class CommandDenial(Frozen):
    """Deny the first ``count`` attempts of ``command`` from ``after_s`` on."""

    command: int | str
    count: Annotated[int, Field(ge=1)] = 1
    after_s: NonNegative = 0.0
    result: Literal["DENIED", "TEMPORARILY_REJECTED", "FAILED", "UNSUPPORTED"] = (
        "TEMPORARILY_REJECTED"
    )

    @field_validator("command")
    @classmethod
    def _known(cls, value: int | str) -> int | str:
        if isinstance(value, str):
            name = value if value.startswith("MAV_CMD_") else "MAV_CMD_" + value
            if not hasattr(mavlink, name):
                raise ValueError(f"unknown MAVLink command {value!r}")
        return value

    @property
    def command_id(self) -> int:
        if isinstance(self.command, int):
            return self.command
        name = self.command if self.command.startswith("MAV_CMD_") else "MAV_CMD_" + self.command
        return int(getattr(mavlink, name))


class BatteryDrop(Frozen):
    """At ``at_s`` the battery suddenly reads ``remaining_fraction``."""

    at_s: NonNegative
    remaining_fraction: Annotated[float, Field(ge=0, le=1)]


class PilotTakeover(Frozen):
    """At ``at_s`` a pilot switches the mode (default: position/loiter)."""

    at_s: NonNegative
    mode: Literal["position", "hold", "altitude", "land", "return"] = "position"


class Reboot(Frozen):
    """At ``at_s`` the autopilot reboots."""

    at_s: NonNegative


class FaultsConfig(Frozen):
    """The ``sim.faults`` section; the empty section injects nothing."""

    seed: int = 0
    link: LinkFaults = LinkFaults()
    sensor: SensorFaults = SensorFaults()
    deny_commands: tuple[CommandDenial, ...] = ()
    gps_loss: tuple[Window, ...] = ()
    battery_drops: tuple[BatteryDrop, ...] = ()
    pilot_takeovers: tuple[PilotTakeover, ...] = ()
    reboots: tuple[Reboot, ...] = ()
