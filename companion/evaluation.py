"""Scores of an estimated boundary against the ground truth (the paper's eq. (20)).

>>> import numpy as np
>>> t = np.linspace(0, 2 * np.pi, 200)
>>> inner = np.c_[np.cos(t), np.sin(t)]
>>> round(hausdorff_m(inner, 1.5 * inner), 3)
0.5
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

__all__ = [
    "hausdorff_m",
    "highest_reading",
    "mean_distance_m",
    "path_length_m",
    "resample_polyline",
]

FloatArray = NDArray[np.float64]


def highest_reading(path: Sequence[tuple[float, float, float]]) -> dict[str, Any] | None:
    """The highest of a flight's readings ``(x, y, value)`` and where it was taken; None if none.

    What a crew asks of a flight that found no region: how high did it read, and where.

    >>> highest_reading([(0.0, 0.0, 3.0), (5.0, 1.0, 40.0)])
    {'value': 40.0, 'x_east_m': 5.0, 'y_north_m': 1.0}
    """
    if not path:
        return None
    x, y, value = max(path, key=lambda p: p[2])
    return {"value": float(value), "x_east_m": float(x), "y_north_m": float(y)}


def path_length_m(points_m: ArrayLike) -> float:
    """Length [m] of a polyline (N, 2), in the order given."""
    pts = np.asarray(points_m, dtype=np.float64).reshape(-1, 2)
    if len(pts) < 2:
        return 0.0
    return float(np.sum(np.hypot(*np.diff(pts, axis=0).T)))


def resample_polyline(points_m: ArrayLike, spacing_m: float = 0.005) -> FloatArray:
    """The polyline with points inserted so no gap exceeds ``spacing_m``."""
    pts = np.asarray(points_m, dtype=np.float64).reshape(-1, 2)
    if len(pts) < 2:
        return pts
    out = [pts[:1]]
    for a, b in itertools.pairwise(pts):
        n = max(1, int(np.ceil(np.hypot(*(b - a)) / spacing_m)))
        f = (np.arange(1, n + 1) / n)[:, None]
        out.append(a + f * (b - a))
    return np.concatenate(out)


DENSE_SPACING_M = 0.005  # polylines are compared resampled this fine ...
DENSE_POINTS = 20000  # ... or into this many points, if coarser


def _nearest(a: FloatArray, b: FloatArray) -> tuple[FloatArray, FloatArray]:
    d_ab, _ = cKDTree(b).query(a)
    d_ba, _ = cKDTree(a).query(b)
    return np.asarray(d_ab), np.asarray(d_ba)


def _dense_nearest(
    estimate_m: ArrayLike, truth_m: ArrayLike, spacing_m: float | None
) -> tuple[FloatArray, FloatArray]:
    """Both directions' nearest distances between the two polylines, resampled densely.

    ``spacing_m`` defaults to 5 mm, or 1/``DENSE_POINTS`` of the longer
    line if coarser: the paper's scenes keep their 5 mm, a boundary of
    kilometres is not cut into millions of points.
    """
    a = np.asarray(estimate_m, dtype=np.float64).reshape(-1, 2)
    b = np.asarray(truth_m, dtype=np.float64).reshape(-1, 2)
    if spacing_m is None:
        spacing_m = max(DENSE_SPACING_M, max(path_length_m(a), path_length_m(b)) / DENSE_POINTS)
    return _nearest(resample_polyline(a, spacing_m), resample_polyline(b, spacing_m))


def hausdorff_m(estimate_m: ArrayLike, truth_m: ArrayLike, spacing_m: float | None = None) -> float:
    """Eq. (20): the larger of the two directed sup-inf distances [m], on dense polylines."""
    d_ab, d_ba = _dense_nearest(estimate_m, truth_m, spacing_m)
    return float(max(d_ab.max(), d_ba.max()))


def mean_distance_m(
    estimate_m: ArrayLike, truth_m: ArrayLike, spacing_m: float | None = None
) -> float:
    """Mean of both directions' nearest distances [m] (a typical, not worst, error)."""
    d_ab, d_ba = _dense_nearest(estimate_m, truth_m, spacing_m)
    return float(0.5 * (d_ab.mean() + d_ba.mean()))
