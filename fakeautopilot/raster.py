"""A georeferenced grid as a field: bilinear between cells, the edge value outside.

Two formats:

- CSV: ``x_east_m,y_north_m,value`` rows (``#`` comments, one header line),
  one row per cell centre of a rectilinear grid, in local metres;
- GeoTIFF (rasterio): one band. With a CRS, the map is resampled onto a
  local east/north grid round the mission's ``origin`` (pyproj from the
  file's CRS, pymap3d's ENU for the local frame), at the file's own cell
  size; without one, its coordinates are taken as local metres.

A map point ``p`` lands at ``offset_m + scale * p`` in the mission frame.

>>> import numpy as np
>>> m = RasterMap(np.array([0.0, 10.0]), np.array([0.0, 10.0]),
...               np.array([[0.0, 10.0], [20.0, 30.0]]), "uSv/h")
>>> float(m.value([5.0, 5.0]))
15.0
>>> m.covers((0.0, 10.0, 2.0, 8.0)), m.covers((-1.0, 10.0, 2.0, 8.0))
(True, False)
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pymap3d
from numpy.typing import ArrayLike, NDArray

from companion.config import Origin, RasterConfig

__all__ = ["RasterMap", "bilinear"]

logger = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]


def bilinear(xs: FloatArray, ys: FloatArray, z: FloatArray, xy: FloatArray) -> FloatArray:
    """``z`` (ny, nx) on the rectilinear grid ``xs`` (nx,), ``ys`` (ny,) at points (..., 2).

    Points outside the grid read its nearest edge (clamped).
    """
    x = np.clip(xy[..., 0], xs[0], xs[-1])
    y = np.clip(xy[..., 1], ys[0], ys[-1])
    i = np.clip(np.searchsorted(xs, x, side="right") - 1, 0, len(xs) - 2)
    j = np.clip(np.searchsorted(ys, y, side="right") - 1, 0, len(ys) - 2)
    tx = (x - xs[i]) / (xs[i + 1] - xs[i])
    ty = (y - ys[j]) / (ys[j + 1] - ys[j])
    # z = (1-tx)(1-ty) z00 + tx (1-ty) z10 + (1-tx) ty z01 + tx ty z11
    return np.asarray(
        (1 - tx) * (1 - ty) * z[j, i]
        + tx * (1 - ty) * z[j, i + 1]
        + (1 - tx) * ty * z[j + 1, i]
        + tx * ty * z[j + 1, i + 1],
        dtype=np.float64,
    )


@dataclass
class RasterMap:
    """A map's values [``units``] at cell centres ``xs_m`` (nx,) x ``ys_m`` (ny,) [m], ascending.

    ``values`` is (ny, nx), row ``j`` at ``ys_m[j]``. Reading outside the
    map gives the edge value and logs one warning per map.
    """

    xs_m: FloatArray
    ys_m: FloatArray
    values: FloatArray
    units: str
    source: str = "raster"
    _warned: bool = field(default=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if len(self.xs_m) < 2 or len(self.ys_m) < 2:
            raise ValueError(f"{self.source}: a raster needs at least 2 x 2 cells")
        if self.values.shape != (len(self.ys_m), len(self.xs_m)):
            raise ValueError(f"{self.source}: values {self.values.shape} do not fit the grid")
        if np.any(np.diff(self.xs_m) <= 0) or np.any(np.diff(self.ys_m) <= 0):
            raise ValueError(f"{self.source}: cell centres must increase along x and y")
        if not np.all(np.isfinite(self.values)):
            raise ValueError(f"{self.source}: the map has gaps (no-data cells)")

    @classmethod
    def from_config(cls, cfg: RasterConfig, origin: Origin | None) -> RasterMap:
        """The map of ``sim.field.raster``, placed in the mission frame round ``origin``.

        ``origin`` is needed only by a GeoTIFF with a CRS.
        """
        suffix = cfg.path.suffix.lower()
        if suffix in (".tif", ".tiff"):
            xs, ys, z = _read_geotiff(cfg.path, cfg.band, origin)
        else:
            xs, ys, z = _read_csv(cfg.path)
        return cls(
            cfg.offset_m[0] + cfg.scale * xs,
            cfg.offset_m[1] + cfg.scale * ys,
            z,
            cfg.units,
            source=str(cfg.path),
        )

    @property
    def cell_m(self) -> float:
        """The smallest spacing between cell centres [m]."""
        return float(min(np.min(np.diff(self.xs_m)), np.min(np.diff(self.ys_m))))

    def extent_m(self) -> tuple[float, float, float, float]:
        """Box (x_min, x_max, y_min, y_max) [m] of the cell centres."""
        return (
            float(self.xs_m[0]),
            float(self.xs_m[-1]),
            float(self.ys_m[0]),
            float(self.ys_m[-1]),
        )

    def covers(self, box_m: tuple[float, float, float, float]) -> bool:
        """Whether the box (x_min, x_max, y_min, y_max) [m] lies inside the map's cell centres."""
        x0, x1, y0, y1 = self.extent_m()
        return x0 <= box_m[0] and box_m[1] <= x1 and y0 <= box_m[2] and box_m[3] <= y1

    def value(self, xy_m: ArrayLike) -> FloatArray:
        """The map [``units``] at points (..., 2) [m]: bilinear, the edge value outside."""
        xy = np.asarray(xy_m, dtype=np.float64)
        if not self._warned and self.source not in _WARNED:
            x0, x1, y0, y1 = self.extent_m()
            x, y = xy[..., 0], xy[..., 1]
            if np.any((x < x0) | (x > x1) | (y < y0) | (y > y1)):
                self._warned = True
                _WARNED.add(self.source)  # once a process, however often the map is built
                logger.warning(
                    "%s: the field is read past the map's edge (x %.1f..%.1f, y %.1f..%.1f m), "
                    "where it is taken as the edge value (an aerial detector's footprint "
                    "reaches hundreds of metres)",
                    self.source,
                    x0,
                    x1,
                    y0,
                    y1,
                )
        return bilinear(self.xs_m, self.ys_m, self.values, xy)


_WARNED: set[str] = set()  # the maps read past their edge in this process, warned once


def _read_csv(path: Path) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Cell centres and values of an ``x_east_m,y_north_m,value`` grid file."""
    rows = np.loadtxt(path, delimiter=",", comments="#", skiprows=_header_line(path) + 1, ndmin=2)
    if rows.shape[1] < 3:
        raise ValueError(f"{path}: needs columns x_east_m,y_north_m,value")
    xs, ix = np.unique(rows[:, 0], return_inverse=True)
    ys, iy = np.unique(rows[:, 1], return_inverse=True)
    z = np.full((len(ys), len(xs)), np.nan)
    z[iy, ix] = rows[:, 2]
    if len(rows) != z.size or np.isnan(z).any():
        raise ValueError(
            f"{path}: {len(rows)} rows are not a full {len(xs)} x {len(ys)} grid "
            "(one row per cell centre)"
        )
    return xs, ys, z


def _header_line(path: Path) -> int:
    """Index of the first line that is not a ``#`` comment (the column header)."""
    with path.open(encoding="utf-8") as f:
        for k, line in enumerate(f):
            if not line.lstrip().startswith("#"):
                if "x_east_m" not in line:
                    raise ValueError(f"{path}: line {k + 1} must be x_east_m,y_north_m,value")
                return k
    raise ValueError(f"{path}: no header line x_east_m,y_north_m,value")


def _read_geotiff(
    path: Path, band: int, origin: Origin | None
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """A GeoTIFF's band on a local grid round ``origin`` (or its own metres without a CRS)."""
    import rasterio
    from pyproj import CRS, Transformer

    with rasterio.open(path) as src:
        if band > src.count:
            raise ValueError(f"{path}: band {band} of {src.count}")
        data = src.read(band).astype(np.float64)
        if src.nodata is not None:
            data[data == src.nodata] = np.nan
        t = src.transform
        crs = src.crs
    if t.b != 0 or t.d != 0:
        raise ValueError(f"{path}: rotated GeoTIFFs are not read")
    rows, cols = data.shape
    # cell centres in the file's coordinates; rows flipped so that y ascends
    fx = t.c + t.a * (np.arange(cols) + 0.5)
    fy = t.f + t.e * (np.arange(rows) + 0.5)
    if t.e < 0:
        fy, data = fy[::-1], data[::-1]
    if crs is None:
        return fx, fy, data
    if origin is None:
        raise ValueError(f"{path}: a GeoTIFF with a CRS is placed round the mission's origin")
    to_file = Transformer.from_crs(CRS.from_epsg(4326), CRS.from_user_input(crs), always_xy=True)
    to_wgs84 = Transformer.from_crs(CRS.from_user_input(crs), CRS.from_epsg(4326), always_xy=True)
    # the file's cell centres in the local frame: the local grid's box and spacing
    gx, gy = np.meshgrid(fx, fy)
    lon, lat = to_wgs84.transform(gx, gy)
    east, north, _ = pymap3d.geodetic2enu(lat, lon, 0.0, origin.lat_deg, origin.lon_deg, 0.0)
    spacing = float(
        min(
            np.median(np.hypot(np.diff(east, axis=1), np.diff(north, axis=1))),
            np.median(np.hypot(np.diff(east, axis=0), np.diff(north, axis=0))),
        )
    )
    xs = np.arange(np.min(east), np.max(east) + 0.5 * spacing, spacing)
    ys = np.arange(np.min(north), np.max(north) + 0.5 * spacing, spacing)
    # each local node back into the file's coordinates, read there (bilinear, edge-clamped)
    lx, ly = np.meshgrid(xs, ys)
    lat2, lon2, _ = pymap3d.enu2geodetic(lx, ly, 0.0, origin.lat_deg, origin.lon_deg, 0.0)
    ux, uy = to_file.transform(lon2, lat2)
    z = bilinear(fx, fy, data, np.stack([ux, uy], axis=-1))
    return xs, ys, z
