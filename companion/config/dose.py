"""Dose rates and what a detector in the air reads of them: pure conversions.

A survey's threshold is a dose rate at 1 m above ground (Japan's
decontamination level: 0.23 uSv/h); the tracker follows counts per second
at flight height. This module holds the conversion both sides use: the
companion to turn ``mission.threshold`` into the tracker's ``beta``, the
simulator to build its detector from the same numbers.

Over a uniform plane of dose rate ``D`` [uSv/h] a detector at height ``h``
sees the uncollided photons of every patch of ground at slant distance
``d = sqrt(h^2 + r^2)`` with weight ``exp(-mu d) / d^2``. Integrating over
the plane (``r dr = d dd``)::

    integral_0^inf exp(-mu d) / d^2 * 2 pi r dr = 2 pi E1(mu h)

with ``E1`` the exponential integral and ``mu`` the air's linear attenuation
coefficient [1/m]. A detector calibrated to read ``cps_per_uSv_h * D`` at
1 m therefore reads ``cps_per_uSv_h * D * E1(mu h) / E1(mu * 1 m)`` at ``h``:
the *height correction* of aerial surveys, here with uncollided photons only
(no build-up, which makes the true fall-off with height a little slower).

``mu`` for Cs-137's 662 keV line: NIST's mass attenuation coefficient of dry
air (Hubbell & Seltzer, NISTIR 5632 / XCOM), interpolated log-log between
0.6 MeV (0.08055 cm^2/g) and 0.8 MeV (0.07074 cm^2/g), is 0.0770 cm^2/g;
times the sea-level air density 1.225 kg/m^3 that is 0.0094 /m (one mean
free path: 106 m).

>>> round(to_uSv_h(230.0, "nSv/h"), 3)
0.23
>>> round(height_factor(30.0, CS137_AIR_ATTENUATION_PER_M), 3)
0.232
>>> cal = DetectorCalibration(cps_per_uSv_h=1400.0, background_cps=20.0)
>>> round(count_rate_at_height(0.23, 1.0, cal), 1)
342.0
>>> round(count_rate_at_height(0.23, 30.0, cal), 1)
94.6
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

from scipy.special import exp1

__all__ = [
    "CS137_AIR_ATTENUATION_PER_M",
    "DOSE_UNITS",
    "MIN_HEIGHT_M",
    "REFERENCE_HEIGHT_M",
    "Calibration",
    "DetectorCalibration",
    "at_nominal_height",
    "count_rate_at_height",
    "height_factor",
    "to_uSv_h",
]

# NIST XCOM mu/rho of dry air at 662 keV [cm^2/g] x rho_air at sea level (ISA, 15 C) [g/cm^3],
# per cm -> per m
CS137_AIR_ATTENUATION_PER_M = 0.0770 * 1.225e-3 * 100.0  # [1/m] = 0.00943
REFERENCE_HEIGHT_M = 1.0  # a dose-rate map is the rate 1 m above ground
MIN_HEIGHT_M = 0.5  # below this a detector reads as here (the kernel's 1/d^2 has no floor)

DOSE_UNITS: dict[str, float] = {"nSv/h": 1e-3, "uSv/h": 1.0, "mSv/h": 1e3}  # -> uSv/h


class Calibration(Protocol):
    """What a conversion needs of a detector: ``sensor.calibration``'s three numbers."""

    @property
    def cps_per_uSv_h(self) -> float: ...  # [cps per uSv/h] over a uniform plane at 1 m
    @property
    def background_cps(self) -> float: ...  # [cps] cosmic, radon, the probe's own
    @property
    def air_attenuation_per_m(self) -> float: ...  # mu [1/m]


@dataclass(frozen=True)
class DetectorCalibration:
    """A :class:`Calibration` as plain numbers (the schema's is ``SensorCalibration``)."""

    cps_per_uSv_h: float
    background_cps: float = 0.0
    air_attenuation_per_m: float = CS137_AIR_ATTENUATION_PER_M


def to_uSv_h(value: float, units: str) -> float:
    """A dose rate in ``units`` (``nSv/h``, ``uSv/h`` or ``mSv/h``) in uSv/h.

    Raises
    ------
    ValueError
        For units that are not a dose rate (``cps``, ``counts``, ...).

    >>> to_uSv_h(2.0, "mSv/h")
    2000.0
    """
    try:
        return value * DOSE_UNITS[units]
    except KeyError:
        known = ", ".join(DOSE_UNITS)
        raise ValueError(f"{units!r} is not a dose rate (one of {known})") from None


def height_factor(height_m: float, mu_per_m: float) -> float:
    """Reading over a uniform plane at ``height_m`` over the reading at 1 m: E1(mu h) / E1(mu).

    Heights under :data:`MIN_HEIGHT_M` count as that height.

    >>> height_factor(1.0, 0.0094)
    1.0
    >>> round(height_factor(80.0, 0.0094), 3)
    0.083
    """
    h = max(height_m, MIN_HEIGHT_M)
    return float(exp1(mu_per_m * h) / exp1(mu_per_m * REFERENCE_HEIGHT_M))


def at_nominal_height(
    cps: float, height_m: float, nominal_m: float, calibration: Calibration
) -> float:
    """A reading taken at ``height_m`` as it would read at ``nominal_m`` [cps].

    The height correction aerial surveys apply to each reading from its
    altimeter: the ground's share, ``cps - background_cps``, times
    ``E1(mu nominal) / E1(mu height)``; the background does not follow the
    ground. A vehicle holding 28.4 m for a mission's 30 m (PX4 SIH's
    altitude hold) reads 3.6 % too much, and that moves a boundary where the
    field changes 1.2 % a metre by 3 m. The same first-order correction as
    :func:`count_rate_at_height`: exact over a uniform plane.

    >>> cal = DetectorCalibration(cps_per_uSv_h=1400.0, background_cps=20.0)
    >>> low = count_rate_at_height(0.23, 28.35, cal)
    >>> round(low, 2), round(at_nominal_height(low, 28.35, 30.0, cal), 2)
    (98.01, 94.63)
    """
    mu = calibration.air_attenuation_per_m
    ground = cps - calibration.background_cps
    return ground * height_factor(nominal_m, mu) / height_factor(height_m, mu) + (
        calibration.background_cps
    )


def count_rate_at_height(dose_uSv_h: float, height_m: float, calibration: Calibration) -> float:
    """Expected count rate [cps] at ``height_m`` over ground of uniform dose rate ``dose_uSv_h``.

    ``cps_per_uSv_h * D * E1(mu h) / E1(mu) + background_cps``: what the
    tracker reads where the ground is at ``dose_uSv_h`` over a wide area; a
    threshold's ``beta``. For a boundary narrower than the footprint the
    reading over it is less (the simulator's ``truth_boundary`` draws that).
    """
    if not math.isfinite(dose_uSv_h) or dose_uSv_h < 0:
        raise ValueError(f"a dose rate must be >= 0, not {dose_uSv_h!r}")
    factor = height_factor(height_m, calibration.air_attenuation_per_m)
    return calibration.cps_per_uSv_h * dose_uSv_h * factor + calibration.background_cps
