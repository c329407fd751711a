"""The ``sim`` section: everything in a mission file that exists only in simulation.

The field, the simulated vehicle and the faults. The fake autopilot reads a
mission through :func:`load_sim_mission`, which validates these sections and
``origin`` and ``sensor`` and ignores the companion's ``mission``; it imports
nothing else of the companion.

Every model is frozen and rejects unknown keys. Errors name the file and the
dotted field path::

    missions/x.yaml: sim.field.components.0.cov_m2: must be symmetric positive definite

A raster's ``path`` is relative to the mission file: :func:`load_sim_mission`
validates with :func:`mission_context`, which tells the validator the file's
folder, and the model holds the resolved path (``model_validate(data,
context=mission_context(path))`` does the same for any model holding a
``sim`` section).

>>> FieldConfig().sensing_radius_m
0.25
>>> len(FieldConfig().components)
2
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)

from companion.config.base import (
    Frozen,
    Mat2,
    NonNegative,
    Positive,
    Vec2,
    format_validation_error,
    mission_relative,
    read_yaml,
)
from companion.config.dose import DOSE_UNITS
from companion.config.faults import FaultsConfig
from companion.config.sim_vehicle import VehicleConfig
from companion.config.vehicle import Origin, SensorConfig

__all__ = [
    "MAX_GRID_CELLS",
    "DetectorConfig",
    "FieldComponent",
    "FieldConfig",
    "MapUnits",
    "NoiseConfig",
    "RasterConfig",
    "SimConfig",
    "SimMissionFile",
    "check_detector",
    "load_sim_mission",
    "mission_context",
]

MapUnits = Literal["nSv/h", "uSv/h", "mSv/h", "cps", "counts"]
MAX_GRID_CELLS = 4_000_000  # the largest grid a field's ground truth may need (32 MB a layer)


class FieldComponent(Frozen):
    """One Gaussian of the mixture, eq. (19): weight pi_i, mean mu_i, covariance Sigma_i."""

    weight: Positive = 1.0
    mean_m: Vec2
    cov_m2: Mat2
    # the ground map's value at the mean, in ``sim.field.units``; the aerial detector's
    # component is ``peak * exp(-0.5 (x - mu)^T Sigma^-1 (x - mu))`` and ignores ``weight``
    peak: Positive | None = None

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


class RasterConfig(Frozen):
    """A georeferenced grid as (part of) the field: GeoTIFF or an ``x_east_m,y_north_m,value`` CSV.

    ``path`` is relative to the mission file. A map point ``p`` (the CSV's
    metres, or a GeoTIFF's CRS transformed to the local frame round
    ``origin``) lands at ``offset_m + scale * p`` in the mission frame.
    Between cells the map is bilinear; outside it, its edge value.
    """

    path: Path
    units: MapUnits
    scale: Positive = 1.0  # multiplies the map's distances (0.01: 1:100)
    offset_m: Vec2 = (0.0, 0.0)  # where the map's origin lands in the mission frame [m]
    band: int = Field(default=1, ge=1)  # a GeoTIFF's band

    @field_validator("path")
    @classmethod
    def _resolved(cls, value: Path, info: ValidationInfo) -> Path:
        path = mission_relative(value, info)
        if not path.is_file():
            raise ValueError(f"no such file: {path}")
        if path.suffix.lower() not in (".csv", ".txt", ".tif", ".tiff"):
            raise ValueError(f"{path.name}: a raster is a .csv grid or a .tif GeoTIFF")
        return path


class FieldConfig(Frozen):
    """The radiation field emulator: the paper's mixture (section 5), a raster map, or both summed.

    Without ``raster``, ``components`` defaults to the paper's scene 2; with
    one and no ``components``, the field is the raster alone.
    """

    particles: int = Field(default=20000, ge=1)
    sensing_radius_m: Positive = 0.25
    components: tuple[FieldComponent, ...] = Field(default_factory=_paper_scene2)
    background_per_m2: float = Field(default=0.0, ge=0)
    noise: NoiseConfig = NoiseConfig()
    seed: int = 1
    raster: RasterConfig | None = None
    # the units of the components' ``peak`` and ``uniform_level``: the raster's, or uSv/h
    units: MapUnits | None = None
    uniform_level: NonNegative = 0.0  # a level everywhere on the ground map, in ``units``
    truth_spacing_m: Positive | None = None  # the ground truth's grid; None: from the field's scale

    @model_validator(mode="before")
    @classmethod
    def _components_default(cls, data: Any) -> Any:
        if isinstance(data, dict) and "components" not in data and data.get("raster") is not None:
            return {**data, "components": ()}
        return data

    @model_validator(mode="after")
    def _something_to_read(self) -> FieldConfig:
        if not self.components and self.raster is None:
            raise ValueError("components: a field needs at least one component or a raster")
        if self.raster is not None and self.units is not None and self.units != self.raster.units:
            raise ValueError(
                f"units: {self.units} differs from raster.units {self.raster.units}; "
                "the components' peaks are in the map's units"
            )
        return self

    @property
    def map_units(self) -> str:
        """The units of the ground map: the raster's, else ``units``, else uSv/h."""
        if self.raster is not None:
            return self.raster.units
        return self.units or "uSv/h"


class DetectorConfig(Frozen):
    """How the simulated detector reads the field; its calibration is ``sensor.calibration``.

    ``disk``: the paper's, particles in a disk round the vehicle's xy.
    ``aerial``: a dose-rate detector at the vehicle's true height, reading
    the ground map through air (1/d^2 and exp(-mu d)), Poisson counts over
    each reading's period while the vehicle moves, optional non-paralysable
    dead time; readings in counts per second (docs/fields.md).
    """

    model: Literal["disk", "aerial"] = "disk"
    dead_time_s: NonNegative = 0.0  # non-paralysable: m = n / (1 + n tau)
    integrate: bool = True  # aerial: the mean rate over the period, not the rate at its end


class SimConfig(Frozen):
    """The ``sim`` section: everything that exists only in simulation.

    ``vehicle`` is ``companion.config.VehicleConfig`` and
    ``faults`` is ``fakeautopilot.faults.FaultsConfig``.
    """

    field: FieldConfig = FieldConfig()
    detector: DetectorConfig = DetectorConfig()
    vehicle: VehicleConfig = VehicleConfig()
    faults: FaultsConfig = FaultsConfig()

    @model_validator(mode="before")
    @classmethod
    def _aerial_counts_photons(cls, data: Any) -> Any:
        """The aerial detector's noise is Poisson unless the file says otherwise (and then
        ``_detector_reads_the_field`` refuses anything else): a file that leaves it out gets
        poisson, written so in the resolved mission that ``demo`` hands the fake."""
        if not isinstance(data, dict):
            return data
        detector, field = data.get("detector"), data.get("field")
        model = detector.get("model") if isinstance(detector, dict) else None
        if model == "aerial" and isinstance(field, dict) and "noise" not in field:
            return {**data, "field": {**field, "noise": {"kind": "poisson"}}}
        return data

    @model_validator(mode="after")
    def _detector_reads_the_field(self) -> SimConfig:
        f = self.field
        if self.detector.model == "aerial":
            if f.map_units not in DOSE_UNITS:
                raise ValueError(
                    f"field: the aerial detector reads a dose-rate map; units {f.map_units} "
                    f"is not one of {', '.join(DOSE_UNITS)}"
                )
            for i, c in enumerate(f.components):
                if c.peak is None:
                    raise ValueError(
                        f"field.components.{i}.peak: the aerial detector needs each "
                        f"component's dose rate at its mean (in {f.map_units})"
                    )
            if "noise" in f.model_fields_set and f.noise.kind != "poisson":
                raise ValueError(
                    "field.noise.kind: the aerial detector counts photons (poisson); "
                    f"not {f.noise.kind}"
                )
        else:
            for i, c in enumerate(f.components):
                if c.peak is not None:
                    raise ValueError(
                        f"field.components.{i}.peak: read only by detector.model aerial "
                        "(the disk model counts the component's share of the particles)"
                    )
        return self


class SimMissionFile(BaseModel):
    """The keys of a mission file the fake autopilot reads; others are the companion's."""

    model_config = ConfigDict(frozen=True, extra="ignore", allow_inf_nan=False)

    origin: Origin = Origin(lat_deg=36.4440, lon_deg=136.5930, alt_m=0.0)
    sensor: SensorConfig = SensorConfig()
    sim: SimConfig = SimConfig()

    @model_validator(mode="after")
    def _calibrated(self) -> SimMissionFile:
        check_detector(self.sensor, self.sim)
        return self


def check_detector(sensor: SensorConfig, sim: SimConfig) -> None:
    """Raise ValueError if ``sim.detector`` needs what ``sensor`` lacks (its calibration).

    A model holding both sections (the whole mission file too) calls this in
    its own after-validator.
    """
    if sim.detector.model == "aerial" and sensor.calibration is None:
        raise ValueError(
            "sensor.calibration: sim.detector.model aerial needs the detector's calibration "
            "(`calibration: {}` for the default 2x2-inch NaI(Tl) probe)"
        )


def mission_context(path: str | Path) -> dict[str, Path]:
    """The validation context of the mission file at ``path``: its folder, for raster paths."""
    return {"mission_dir": Path(path).resolve().parent}


def load_sim_mission(path: str | Path) -> SimMissionFile:
    """Load the simulator's view of a mission file (raster paths relative to it)."""
    data = read_yaml(path)
    try:
        return SimMissionFile.model_validate(data, context=mission_context(path))
    except ValidationError as exc:
        raise format_validation_error(path, exc) from exc
