"""The ``sim`` section: everything in a mission file that exists only in simulation.

The field, the simulated vehicle and the faults. The fake autopilot reads a
mission through :func:`load_sim_mission`, which validates these sections and
``origin`` and ``sensor`` and ignores the companion's ``mission``; it imports
nothing else of the companion.

Every model is frozen and rejects unknown keys. Errors name the file and the
dotted field path::

    missions/x.yaml: sim.field.components.0.cov_m2: must be symmetric positive definite

>>> FieldConfig().sensing_radius_m
0.25
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from companion.config.base import Frozen, Mat2, Positive, Vec2, format_validation_error, read_yaml
from companion.config.faults import FaultsConfig
from companion.config.sim_vehicle import VehicleConfig
from companion.config.vehicle import Origin, SensorConfig

__all__ = [
    "FieldComponent",
    "FieldConfig",
    "NoiseConfig",
    "SimConfig",
    "SimMissionFile",
    "load_sim_mission",
]


class FieldComponent(Frozen):
    """One Gaussian of the mixture, eq. (19): weight pi_i, mean mu_i, covariance Sigma_i."""

    weight: Positive = 1.0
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
    sensing_radius_m: Positive = 0.25
    components: tuple[FieldComponent, ...] = Field(default_factory=_paper_scene2, min_length=1)
    background_per_m2: float = Field(default=0.0, ge=0)
    noise: NoiseConfig = NoiseConfig()
    seed: int = 1


class SimConfig(Frozen):
    """The ``sim`` section: everything that exists only in simulation.

    ``vehicle`` is ``companion.config.VehicleConfig`` and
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


def load_sim_mission(path: str | Path) -> SimMissionFile:
    """Load the simulator's view of a mission file."""
    data = read_yaml(path)
    try:
        return SimMissionFile.model_validate(data)
    except ValidationError as exc:
        raise format_validation_error(path, exc) from exc
