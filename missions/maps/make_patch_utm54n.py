"""Writes patch_utm54n_5m.tif: an invented Cs-137 patch on 5 m cells in UTM zone 54N (EPSG:32654).

    python missions/maps/make_patch_utm54n.py

The ground's dose rate 1 m above it [uSv/h]: a natural background of
0.06 uSv/h rising gently to the north-east, and three overlapping Gaussian
deposits whose 0.23 uSv/h line is an irregular patch 1,520 m round, 135,600 m^2
(the crew's own map of issue 33's trial, rebuilt: that map is not ours to
ship). The grid is 1,600 m a side, north up, round the mission's origin
(37.52 N, 140.92 E) at local (500, 500) m; ``missions/field-patch.yaml``
flies it from 30 m. Deterministic: no noise in the map (the detector adds
its own).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import rasterio
from pyproj import Transformer
from rasterio.transform import from_origin

HERE = Path(__file__).resolve().parent
ORIGIN = (37.52, 140.92)  # lat, lon: missions/field-patch.yaml's origin
CELL_M = 5.0
SIDE_M = 1600.0
# (peak uSv/h, centre in the mission's local metres, covariance m^2)
DEPOSITS = (
    (0.55, (500.0, 500.0), ((15000.0, 4000.0), (4000.0, 8500.0))),
    (0.35, (690.0, 400.0), ((5000.0, -1400.0), (-1400.0, 4200.0))),
    (0.30, (350.0, 640.0), ((4200.0, 0.0), (0.0, 6800.0))),
)


def dose_uSv_h(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The map at local metres (x east, y north of the origin)."""
    z = 0.06 + 0.00001 * (x + y)
    for peak, (cx, cy), cov in DEPOSITS:
        inv = np.linalg.inv(np.asarray(cov))
        dx, dy = x - cx, y - cy
        q = inv[0, 0] * dx * dx + 2 * inv[0, 1] * dx * dy + inv[1, 1] * dy * dy
        z = z + peak * np.exp(-0.5 * q)
    return z


def main() -> None:
    to_utm = Transformer.from_crs("EPSG:4326", "EPSG:32654", always_xy=True)
    east0, north0 = to_utm.transform(ORIGIN[1], ORIGIN[0])
    west, north = east0 + 500.0 - SIDE_M / 2, north0 + 500.0 + SIDE_M / 2
    n = int(SIDE_M / CELL_M)
    # cell centres: local metres (the map's own grid is UTM; near the origin the two
    # differ by the grid's convergence, about 1.2 deg here: the mission reads it through
    # the CRS, as a crew's map would be)
    east = west + CELL_M * (np.arange(n) + 0.5)
    northing = north - CELL_M * (np.arange(n) + 0.5)
    ee, nn = np.meshgrid(east, northing)
    to_geo = Transformer.from_crs("EPSG:32654", "EPSG:4326", always_xy=True)
    lon, lat = to_geo.transform(ee, nn)
    from pymap3d import geodetic2enu

    x, y, _ = geodetic2enu(lat, lon, 0.0, ORIGIN[0], ORIGIN[1], 0.0)
    z = dose_uSv_h(np.asarray(x), np.asarray(y)).astype(np.float32)
    with rasterio.open(
        HERE / "patch_utm54n_5m.tif", "w", driver="GTiff", height=n, width=n, count=1,
        dtype="float32", crs="EPSG:32654", transform=from_origin(west, north, CELL_M, CELL_M),
        compress="deflate",
    ) as dst:  # fmt: skip
        dst.write(z, 1)


if __name__ == "__main__":
    main()
