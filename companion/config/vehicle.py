"""The parts of a mission file about the real world, read by the companion and the simulator.

``origin`` places the mission's local frame on the Earth; ``sensor`` says how
the radiation sensor appears on MAVLink and, for a dose-rate detector, how
its counts relate to the dose rate on the ground (``sensor.calibration``;
:mod:`companion.config.dose` converts with it).

>>> SensorConfig().component_id
158
>>> SensorConfig.model_validate({"calibration": {}}).calibration.cps_per_uSv_h
1400.0
"""

from __future__ import annotations

from pydantic import Field, field_validator, model_validator

from companion.config.base import Frozen, NonNegative, Positive, Vec2
from companion.config.dose import CS137_AIR_ATTENUATION_PER_M
from companion.config.source import MavlinkSource, SourceConfig, unit_factor

__all__ = ["Origin", "SensorCalibration", "SensorConfig"]


class Origin(Frozen):
    """WGS84 origin of the mission's local frame (x east, y north, metres)."""

    lat_deg: float = Field(ge=-90, le=90)
    lon_deg: float = Field(ge=-180, le=180)
    alt_m: float = 0.0


class SensorCalibration(Frozen):
    """A dose-rate detector's calibration, the numbers both the companion and the simulator use.

    The defaults are a 2x2-inch NaI(Tl) probe (Ludlum Model 44-10 class) for
    Cs-137: the maker's and NUREG-1575 (MARSSIM) Table 6.7's 900 cpm per
    uR/h, with 1 uR/h = 8.76 nGy/h of air kerma and H*(10)/K_a = 1.20 Sv/Gy
    at 662 keV (ICRP 74), is 1430 cps per uSv/h, rounded to 1400. The
    background (cosmic rays, airborne radon progeny, the probe's own) is a
    round 20 cps, an assumption: the ground's own natural rate is the map's.
    See docs/fields.md.
    """

    cps_per_uSv_h: Positive = 1400.0  # over a uniform plane at 1 m [cps per uSv/h]
    background_cps: NonNegative = 20.0  # what it reads of no ground at all [cps]
    air_attenuation_per_m: Positive = CS137_AIR_ATTENUATION_PER_M  # mu [1/m], 662 keV
    # the companion corrects each reading to mission.altitude_m from the height it was
    # taken at, as aerial surveys do (a dose-rate threshold only; docs/fields.md)
    height_correction: bool = True


class SensorConfig(Frozen):
    """The radiation sensor: where the companion reads it, and what it reads (both sides read this).

    ``source`` is where (``companion.config.source``); ``name`` and
    ``component_id`` are its NAMED_VALUE_FLOAT on MAVLink, which the
    simulator publishes whatever the source and ``companion sensor
    --publish`` republishes any source as.
    """

    name: str = Field(default="RAD_CPS", min_length=1, max_length=10)
    component_id: int = Field(default=158, ge=1, le=255)
    rate_hz: Positive = 5.0
    valid_range: Vec2 = (0.0, 1.0e7)
    units: str = Field(default="counts", min_length=1)  # what a reading is in, for the crew
    # counts per dose rate, for a dose-rate threshold; None: a count sensor (the paper's)
    calibration: SensorCalibration | None = None
    source: SourceConfig = MavlinkSource()

    @field_validator("valid_range")
    @classmethod
    def _ordered(cls, value: Vec2) -> Vec2:
        if not value[0] < value[1]:
            raise ValueError("must be [low, high] with low < high")
        return value

    @model_validator(mode="after")
    def _source_units(self) -> SensorConfig:
        source = self.source
        units = getattr(source, "units", None)
        try:
            unit_factor(units, self.units)
        except ValueError as exc:
            raise ValueError(f"source.units: {exc} (sensor.units)") from exc
        return self

    @property
    def counts_per_unit(self) -> float:
        """The counts one unit of a reading stands for: what its Poisson noise is in.

        A reading in counts a second (``cps``) is the counts of one sensor
        period (``1 / rate_hz``) over that period; a reading in ``counts`` (the
        paper's disk of particles) is counts. At 4 Hz a 95 cps reading is 24
        counts, as noisy as 24 counts are, not 95.
        """
        per_second = self.units.lower() in ("cps", "counts/s", "counts per second")
        return 1.0 / self.rate_hz if per_second else 1.0
