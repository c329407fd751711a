"""The mission's local frame (x east, y north [m] from ``origin``) against WGS84.

A thin wrapper over pymap3d's ENU conversions, so every other module speaks
metres. Altitudes are metres above mean sea level, as in ``origin.alt_m``.

>>> frame = LocalFrame(36.4440, 136.5930, 10.0)
>>> lat, lon, alt = frame.to_geodetic(3.0, 4.0, 2.0)
>>> x, y, up = frame.from_geodetic(lat, lon, alt)
>>> round(x, 6), round(y, 6), round(up, 6)
(3.0, 4.0, 2.0)
"""

from __future__ import annotations

from dataclasses import dataclass

import pymap3d

__all__ = ["LocalFrame"]


@dataclass(frozen=True)
class LocalFrame:
    """East-north-up tangent frame at (``lat_deg``, ``lon_deg``, ``alt_m``)."""

    lat_deg: float
    lon_deg: float
    alt_m: float

    def to_geodetic(self, east_m: float, north_m: float, up_m: float) -> tuple[float, float, float]:
        """(lat [deg], lon [deg], alt AMSL [m]) of a local point."""
        lat, lon, alt = pymap3d.enu2geodetic(
            east_m, north_m, up_m, self.lat_deg, self.lon_deg, self.alt_m
        )
        return float(lat), float(lon), float(alt)

    def from_geodetic(
        self, lat_deg: float, lon_deg: float, alt_m: float
    ) -> tuple[float, float, float]:
        """(east, north, up) [m] of a WGS84 point."""
        e, n, u = pymap3d.geodetic2enu(
            lat_deg, lon_deg, alt_m, self.lat_deg, self.lon_deg, self.alt_m
        )
        return float(e), float(n), float(u)
