"""The mission's local frame (x east, y north from ``origin``) against WGS84.

Conversions go through pymap3d's ENU functions, once, at the edge.

>>> from companion.config import Origin
>>> frame = MissionFrame(Origin(lat_deg=36.444, lon_deg=136.593, alt_m=0.0))
>>> lat, lon = frame.to_global((100.0, 0.0))
>>> [round(v, 3) for v in frame.to_local(lat, lon)]
[100.0, 0.0]
"""

from __future__ import annotations

import pymap3d

from companion.config import Origin

__all__ = ["MissionFrame"]


class MissionFrame:
    """Local east/north metres around the mission's origin."""

    def __init__(self, origin: Origin) -> None:
        self.origin = origin

    def to_local(self, lat_deg: float, lon_deg: float) -> tuple[float, float]:
        """(x east, y north) [m] of a WGS84 point (heights ignored)."""
        e, n, _ = pymap3d.geodetic2enu(
            lat_deg,
            lon_deg,
            self.origin.alt_m,
            self.origin.lat_deg,
            self.origin.lon_deg,
            self.origin.alt_m,
        )
        return (float(e), float(n))

    def to_global(self, xy_m: tuple[float, float]) -> tuple[float, float]:
        """(lat_deg, lon_deg) of a local point."""
        lat, lon, _ = pymap3d.enu2geodetic(
            xy_m[0], xy_m[1], 0.0, self.origin.lat_deg, self.origin.lon_deg, self.origin.alt_m
        )
        return (float(lat), float(lon))
