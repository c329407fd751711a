"""The simulator's part of a mission file: ``origin``, ``sensor`` and ``sim``.

A mission file is one YAML document shared by the companion and the fake
autopilot. This module validates the keys the simulator reads; the companion
validates the rest (``companion.config``) and reuses these models for the
sections both sides read, so one key is never described twice.

Every model is frozen and rejects unknown keys. Errors name the file and the
dotted field path::

    missions/x.yaml: sim.field.components.0.cov_m2: must be symmetric positive definite

>>> FieldConfig().sensing_radius_m
0.25
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from fakeautopilot.faults import FaultsConfig
from fakeautopilot.vehicle_config import VehicleConfig

__all__ = [
    "ConfigError",
    "FieldComponent",
    "FieldConfig",
    "NoiseConfig",
    "Origin",
    "SensorConfig",
    "SimConfig",
    "SimMissionFile",
    "format_validation_error",
    "load_sim_mission",
    "read_yaml",
]

Vec2 = tuple[float, float]
Mat2 = tuple[tuple[float, float], tuple[float, float]]
PositiveFloat = Annotated[float, Field(gt=0)]


class ConfigError(ValueError):
    """A mission file that cannot be flown: the message names file and field."""

    def __init__(self, path: str | Path, field: str, message: str) -> None:
        self.path = str(path)
        self.field = field
        self.message = message
        where = f"{self.path}: {field}: " if field else f"{self.path}: "
        super().__init__(where + message)


class Frozen(BaseModel):
    """Base of every mission-file model: immutable, unknown keys rejected."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


class Origin(Frozen):
    """WGS84 origin of the mission's local frame (x east, y north, metres)."""

    lat_deg: float = Field(ge=-90, le=90)
    lon_deg: float = Field(ge=-180, le=180)
    alt_m: float = 0.0


class SensorConfig(Frozen):
    """The radiation sensor as it appears on MAVLink (both sides read this)."""

    name: str = Field(default="RAD_CPS", min_length=1, max_length=10)
    component_id: int = Field(default=158, ge=1, le=255)
    rate_hz: PositiveFloat = 5.0
    valid_range: Vec2 = (0.0, 1.0e7)
    units: str = Field(default="counts", min_length=1)  # what a reading is in, for the crew

    @field_validator("valid_range")
    @classmethod
    def _ordered(cls, value: Vec2) -> Vec2:
        if not value[0] < value[1]:
            raise ValueError("must be [low, high] with low < high")
        return value


class FieldComponent(Frozen):
    """One Gaussian of the mixture, eq. (19): weight pi_i, mean mu_i, covariance Sigma_i."""

    weight: PositiveFloat = 1.0
    mean_m: Vec2
    cov_m2: Mat2

    @field_validator("cov_m2")
    @classmethod
    def _spd(cls, value: Mat2) -> Mat2:
        cov = np.asarray(value, dtype=float)
        if not np.allclose(cov, cov.T, rtol=0, atol=1e-12):
            raise ValueError("must be symmetric")
        if np.any(np.linalg.eigvalsh(cov) <= 0):
            raise ValueError("must be positive definite")
        return value


class NoiseConfig(Frozen):
    """How a reading departs from its expectation."""

    kind: Literal["particles", "poisson", "gaussian"] = "particles"
    std: float = Field(default=0.0, ge=0)

    @model_validator(mode="after")
    def _std_only_for_gaussian(self) -> NoiseConfig:
        if self.kind == "gaussian" and self.std <= 0:
            raise ValueError("gaussian noise needs std > 0")
        return self


def _paper_scene2() -> tuple[FieldComponent, ...]:
    return (
        FieldComponent(weight=1.0, mean_m=(1.0, 2.0), cov_m2=((2.0, 0.0), (0.0, 0.5))),
        FieldComponent(weight=1.0, mean_m=(2.0, 2.0), cov_m2=((1.0, 0.0), (0.0, 1.0))),
    )


class FieldConfig(Frozen):
    """The radiation field emulator (the paper's sensor model, section 5)."""

    particles: int = Field(default=20000, ge=1)
    sensing_radius_m: PositiveFloat = 0.25
    components: tuple[FieldComponent, ...] = Field(default_factory=_paper_scene2, min_length=1)
    background_per_m2: float = Field(default=0.0, ge=0)
    noise: NoiseConfig = NoiseConfig()
    seed: int = 1


class SimConfig(Frozen):
    """The ``sim`` section: everything that exists only in simulation.

    ``vehicle`` is ``fakeautopilot.vehicle_config.VehicleConfig`` and
    ``faults`` is ``fakeautopilot.faults.FaultsConfig``.
    """

    field: FieldConfig = FieldConfig()
    vehicle: VehicleConfig = VehicleConfig()
    faults: FaultsConfig = FaultsConfig()


class SimMissionFile(BaseModel):
    """The keys of a mission file the fake autopilot reads; others are the companion's."""

    model_config = ConfigDict(frozen=True, extra="ignore", allow_inf_nan=False)

    origin: Origin = Origin(lat_deg=36.4440, lon_deg=136.5930, alt_m=0.0)
    sensor: SensorConfig = SensorConfig()
    sim: SimConfig = SimConfig()


def format_validation_error(path: str | Path, exc: ValidationError) -> ConfigError:
    """Turn pydantic's first error into ``file: dotted.field: message``."""
    first = exc.errors()[0]
    field = ".".join(str(part) for part in first["loc"])
    message = first["msg"]
    if first["type"] == "extra_forbidden":
        message = "unknown key"
    elif message.startswith("Value error, "):
        message = message.removeprefix("Value error, ")
    return ConfigError(path, field, message)


def read_yaml(path: str | Path) -> dict[str, Any]:
    """Read a YAML mapping, naming the file in every failure."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(path, "", f"cannot read: {exc.strerror or exc}") from exc
    except UnicodeDecodeError as exc:
        raise ConfigError(path, "", f"not UTF-8 text ({exc.reason} at byte {exc.start})") from exc
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(path, "", f"not valid YAML: {exc}") from exc
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(path, "", "must be a mapping of keys to values")
    return data


def load_sim_mission(path: str | Path) -> SimMissionFile:
    """Load the simulator's view of a mission file."""
    data = read_yaml(path)
    try:
        return SimMissionFile.model_validate(data)
    except ValidationError as exc:
        raise format_validation_error(path, exc) from exc
