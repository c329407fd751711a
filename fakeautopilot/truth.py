"""Ground truth as a level set on a bounded grid: the window grows from a point, never past a cap.

A field's truth is the closed isoline ``{z = level}`` of some map ``z`` (the
expected reading, or the ground's dose rate) round a point. The map is
sampled on a regular grid over a window round that point, the window
doubling until the ring it picks lies clear inside it or the window holds
the whole field; a grid over :data:`MAX_GRID_CELLS` cells is a
:class:`FieldTooLargeError` naming the mission key that made it so.

>>> import numpy as np
>>> def cone(xs, ys):
...     xx, yy = np.meshgrid(xs, ys)
...     return 10.0 - np.hypot(xx, yy)
>>> ring = windowed_boundary(cone, 5.0, near_m=(5.0, 0.0), spacing_m=0.1,
...                          extent_m=(-20.0, 20.0, -20.0, 20.0), key="sim.field")
>>> round(float(np.max(np.hypot(*ring.T))), 2)
5.0
"""

from __future__ import annotations

from collections.abc import Callable

import contourpy
import numpy as np
from matplotlib.path import Path as PolygonPath
from numpy.typing import ArrayLike, NDArray

from companion.config.base import FieldTooLargeError  # the schema's: the companion catches it
from companion.config.sim import MAX_GRID_CELLS

__all__ = [
    "MAX_GRID_CELLS",
    "FieldTooLargeError",
    "check_cells",
    "closed_contours",
    "grid_peak_m",
    "pick_ring",
    "polygon_area",
    "windowed_boundary",
]

FloatArray = NDArray[np.float64]
Box = tuple[float, float, float, float]
Sampler = Callable[[FloatArray, FloatArray], FloatArray]  # xs (nx,), ys (ny,) -> z (ny, nx)


def check_cells(nx: int, ny: int, spacing_m: float, key: str) -> None:
    """Raise :class:`FieldTooLargeError` if an ``nx`` x ``ny`` grid is over the cap."""
    if nx * ny > MAX_GRID_CELLS:
        raise FieldTooLargeError(
            key,
            f"the ground truth needs a {nx} x {ny} grid at {spacing_m:.3g} m "
            f"({nx * ny / 1e6:.1f} million cells, over the {MAX_GRID_CELLS / 1e6:g} million "
            "the simulator computes): the field is too fine for its size; make its "
            "narrowest feature wider or its extent smaller, or set sim.field.truth_spacing_m",
        )


def polygon_area(ring: FloatArray) -> float:
    """Signed area [m^2] of a polyline ring by the shoelace formula (> 0 counter-clockwise)."""
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def closed_contours(
    xs: FloatArray, ys: FloatArray, z: FloatArray, level: float
) -> tuple[list[FloatArray], list[FloatArray]]:
    """Closed rings (counter-clockwise) and open lines of ``{z = level}`` (contourpy)."""
    rings, lines = [], []
    for raw in contourpy.contour_generator(xs, ys, z).lines(level):
        line = np.asarray(raw, dtype=np.float64)
        if len(line) >= 4 and np.allclose(line[0], line[-1]):
            rings.append(line if polygon_area(line) > 0 else line[::-1].copy())
        elif len(line) >= 2:
            lines.append(line)
    return rings, lines


def grid_peak_m(xs: FloatArray, ys: FloatArray, z: FloatArray) -> FloatArray:
    """Position (2,) [m] of a grid's highest value, to the grid's precision."""
    iy, ix = np.unravel_index(int(np.argmax(z)), z.shape)
    return np.array([xs[ix], ys[iy]])


def _distance(line: FloatArray, point: FloatArray) -> float:
    return float(np.min(np.hypot(*(line - point).T)))


def pick_ring(
    rings: list[FloatArray],
    point: FloatArray,
    *,
    near: bool,
) -> FloatArray | None:
    """The ring passing closest to ``point`` (``near``), or the smallest holding it; None."""
    if near:
        return min(rings, key=lambda r: _distance(r, point)) if rings else None
    inside = (float(point[0]), float(point[1]))
    holding = [r for r in rings if PolygonPath(r).contains_point(inside)]
    return min(holding, key=polygon_area) if holding else None


def windowed_boundary(
    sample: Sampler,
    level: float,
    *,
    interior_m: ArrayLike | None = None,
    near_m: ArrayLike | None = None,
    spacing_m: float,
    extent_m: Box,
    key: str,
    start_half_m: float | None = None,
) -> FloatArray:
    """The closed isoline of ``sample`` at ``level`` near or round a point, on a growing window.

    ``near_m``: the ring passing closest to it; else the smallest ring holding
    ``interior_m``. The window starts ``start_half_m`` (default 128 cells)
    either side of the point, within ``extent_m``, and doubles while no
    ring qualifies or an open line (cut by the window) passes closer.

    Raises
    ------
    FieldTooLargeError
        If a window's grid would be over the cap.
    ValueError
        If no closed contour qualifies over the whole extent.
    """
    near = near_m is not None
    point = np.asarray(near_m if near else interior_m, dtype=np.float64)
    half = start_half_m if start_half_m is not None else 128 * spacing_m
    x0, x1, y0, y1 = extent_m
    while True:
        box = (
            max(x0, min(point[0] - half, x1 - 2 * spacing_m)),
            min(x1, max(point[0] + half, x0 + 2 * spacing_m)),
            max(y0, min(point[1] - half, y1 - 2 * spacing_m)),
            min(y1, max(point[1] + half, y0 + 2 * spacing_m)),
        )
        whole = box == (x0, x1, y0, y1)
        # a lattice anchored at the extent's corner, so windows share nodes
        i0, i1 = np.floor((box[0] - x0) / spacing_m), np.ceil((box[1] - x0) / spacing_m)
        j0, j1 = np.floor((box[2] - y0) / spacing_m), np.ceil((box[3] - y0) / spacing_m)
        xs = x0 + spacing_m * np.arange(i0, i1 + 1)
        ys = y0 + spacing_m * np.arange(j0, j1 + 1)
        check_cells(len(xs), len(ys), spacing_m, key)
        rings, lines = closed_contours(xs, ys, sample(xs, ys), level)
        ring = pick_ring(rings, point, near=near)
        cut_closer = (
            near
            and ring is not None
            and any(_distance(line, point) < _distance(ring, point) for line in lines)
        )
        if whole or (ring is not None and not cut_closer):
            if ring is None:
                raise ValueError(
                    f"no closed contour at {level:g} around ({point[0]:.2f}, {point[1]:.2f})"
                )
            return ring
        half *= 2.0
