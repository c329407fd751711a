"""The contour follower's local view: the plane through its last readings, the boundary behind.

Each reading, the follower fits a plane to the readings of the last
``fit_window_s`` (`fit_local_plane`, a ridge prior holding the gradient
across a straight stretch), and a quadratic to the boundary points of the
last ``tangent_window_m`` of path (`LocalBoundary`), whose slope is the
tangent it steers along (:mod:`companion.tracking.contour`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["LocalBoundary", "fit_local_plane"]

FloatArray = NDArray[np.float64]


def fit_local_plane(
    offsets_m: FloatArray,
    values: FloatArray,
    weights: FloatArray,
    prior_gradient: FloatArray,
    prior_weight: float,
) -> tuple[float, FloatArray]:
    """Weighted least-squares plane ``z = a + g . d`` with a ridge prior on ``g``.

    Minimises ``sum_i w_i (z_i - a - g . d_i)^2 + lambda abs(g - g0)^2``.

    Parameters
    ----------
    offsets_m
        Reading positions relative to the point of interest, d_i (N, 2) [m].
    values
        Readings z_i (N,) [counts].
    weights
        w_i (N,).
    prior_gradient
        g0 (2,) [counts/m].
    prior_weight
        lambda [counts^0 m^2 per unit weight].

    Returns
    -------
    a : float
        The value at the point of interest [counts].
    g : ndarray (2,)
        The gradient [counts/m].

    >>> d = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    >>> a, g = fit_local_plane(d, 3.0 + 2.0 * d[:, 0] - d[:, 1], np.ones(3), np.zeros(2), 0.0)
    >>> round(a, 6), np.round(g, 6).tolist()
    (3.0, [2.0, -1.0])
    """
    design = np.c_[np.ones(len(values)), offsets_m]
    weighted = design.T * weights
    normal = weighted @ design
    rhs = weighted @ values
    # (A^T W A + Lambda) [a, g] = A^T W z + Lambda [0, g0]
    normal[1:, 1:] += prior_weight * np.eye(2)
    rhs[1:] += prior_weight * prior_gradient
    solution = np.linalg.lstsq(normal, rhs, rcond=None)[0]
    return float(solution[0]), np.asarray(solution[1:], dtype=np.float64)


@dataclass(frozen=True)
class LocalBoundary:
    """The boundary just behind the vehicle: ``y = a + b x + c x^2`` in a local frame.

    Attributes
    ----------
    origin_m : ndarray (2,)
        The frame's origin, the newest boundary point q [m].
    frame_rad : float
        Direction of the frame's x axis (the plane's tangent) [rad]; y is to its left.
    coefficients : tuple
        (a [m], b, c [1/m]).

    >>> local = LocalBoundary(np.zeros(2), math.pi / 2, (0.0, 0.0, 0.5))  # x axis north
    >>> [round(v, 9) for v in local.frame(np.array([-1.0, 2.0]))], local.y(1.0)
    ([2.0, 1.0], 0.5)
    """

    origin_m: FloatArray
    frame_rad: float
    coefficients: tuple[float, float, float]

    def frame(self, xy_m: FloatArray) -> tuple[float, float]:
        """``xy_m`` (2,) [m] in the local frame: (along, left) [m]."""
        c, s = math.cos(self.frame_rad), math.sin(self.frame_rad)
        dx, dy = np.asarray(xy_m, dtype=np.float64) - self.origin_m
        return float(c * dx + s * dy), float(-s * dx + c * dy)

    def y(self, x: float) -> float:
        """The boundary's offset to the left at ``x`` along the frame [m]."""
        a, b, c = self.coefficients
        return a + b * x + c * x * x
