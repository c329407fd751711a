"""The estimation phase: a smooth closed boundary through the explored points.

Two estimators, both returning a closed ring (first point repeated last) in
local metres:

- :func:`fit_polynomial`, the paper's section 5.2: an order-4 polynomial
  ``rho(theta)`` around ``O_ref``. A polynomial in ``theta`` is not periodic,
  so its two ends generally disagree; the ring is closed by a straight
  segment across that gap, which is part of its error.
- :func:`fit_periodic`, ours: ``x(s)`` and ``y(s)`` as Fourier series in the
  normalised chord length ``s``, with a roughness penalty whose weight is
  chosen from the data by generalised cross-validation. It closes smoothly
  and needs no reference point, so it fits shapes that are not star-shaped.

>>> import numpy as np
>>> s = np.linspace(0, 2 * np.pi, 60, endpoint=False)
>>> ring = fit_periodic(np.c_[2 * np.cos(s), np.sin(s)])
>>> bool(np.allclose(ring[0], ring[-1]))
True
"""

from __future__ import annotations

import math

import contourpy
import numpy as np
from numpy.typing import ArrayLike, NDArray

from companion.config import EstimatorConfig
from companion.evaluation import path_length_m

__all__ = [
    "PeriodicFit",
    "estimate_boundary",
    "fit_periodic",
    "fit_periodic_model",
    "fit_polynomial",
    "largest_closed_ring",
    "region_measures",
    "resample_ring",
    "ring_crossings",
    "signed_area",
]

FloatArray = NDArray[np.float64]


def fit_polynomial(
    points_m: ArrayLike,
    reference_m: ArrayLike,
    *,
    degree: int = 4,
    samples: int = 400,
) -> FloatArray:
    """Least-squares ``rho(theta)`` polynomial around ``reference_m``, as in the paper.

    Parameters
    ----------
    points_m
        Explored points (N, 2) [m] in flight order (theta increasing).
    reference_m
        O_ref (2,) [m].
    degree
        Polynomial order (the paper: 4).
    samples
        Points on the returned ring.

    Returns
    -------
    ndarray, shape (samples + 1, 2)
        The ring [m], closed across the polynomial's end gap.
    """
    pts = np.asarray(points_m, dtype=np.float64)
    ref = np.asarray(reference_m, dtype=np.float64)
    d = pts - ref
    rho = np.hypot(d[:, 0], d[:, 1])
    theta = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    theta = theta - theta[0]
    deg = min(degree, max(1, len(pts) - 1))
    coeffs = np.polynomial.polynomial.polyfit(theta, rho, deg)
    grid = np.linspace(0.0, 2.0 * math.pi, samples)
    rho_fit = np.maximum(np.polynomial.polynomial.polyval(grid, coeffs), 0.0)
    angle = grid + math.atan2(d[0, 1], d[0, 0])
    ring = ref + np.c_[rho_fit * np.cos(angle), rho_fit * np.sin(angle)]
    return np.vstack([ring, ring[:1]])


class PeriodicFit:
    """A fitted closed curve ``(x(s), y(s))``, ``s`` in [0, 1).

    Attributes
    ----------
    coefficients : ndarray (2K + 1, 2)
        Fourier coefficients of x and y: constant, then cos/sin pairs.
    harmonics : int
        K.
    penalty : float
        The roughness weight chosen by GCV.
    residual_std_m : float
        Root-mean-square distance of the points from the fit [m].
    s : ndarray (N,)
        The parameter of each input point.
    residuals_m : ndarray (N, 2)
        Point minus fit, per input point [m].
    """

    def __init__(
        self,
        coefficients: FloatArray,
        harmonics: int,
        penalty: float,
        s: FloatArray,
        residuals_m: FloatArray,
        spread: FloatArray | None = None,
    ) -> None:
        self.coefficients = coefficients
        self.harmonics = harmonics
        self.penalty = penalty
        self.s = s
        self.residuals_m = residuals_m
        self.residual_std_m = float(np.sqrt(np.mean(np.sum(residuals_m**2, axis=1))))
        # C = (G + lambda R)^-1 G (G + lambda R)^-1: Cov(coefficients) = sigma^2 C for
        # independent point errors of variance sigma^2 per coordinate
        self.spread = spread

    def leverage(self, s: ArrayLike) -> FloatArray:
        """``b(s)^T C b(s)``: the fit's variance at ``s`` per unit point variance."""
        if self.spread is None:
            raise ValueError("this fit kept no spread matrix")
        b = _basis(np.asarray(s, dtype=np.float64), self.harmonics)
        return np.asarray(np.einsum("ij,jk,ik->i", b, self.spread, b), dtype=np.float64)

    def derivative(self, s: ArrayLike) -> FloatArray:
        """Tangent vectors (M, 2) dx/ds, dy/ds [m per unit s] at parameters ``s``."""
        s = np.asarray(s, dtype=np.float64)
        cols = [np.zeros_like(s)]
        for k in range(1, self.harmonics + 1):
            w = 2 * math.pi * k
            cols += [-w * np.sin(w * s), w * np.cos(w * s)]
        return np.stack(cols, axis=1) @ self.coefficients

    def __call__(self, s: ArrayLike) -> FloatArray:
        """Points (M, 2) [m] at parameters ``s``."""
        return _basis(np.asarray(s, dtype=np.float64), self.harmonics) @ self.coefficients

    def ring(self, samples: int = 400) -> FloatArray:
        """The closed ring (samples + 1, 2) [m]."""
        pts = self(np.arange(samples) / samples)
        return np.vstack([pts, pts[:1]])


def _basis(s: FloatArray, harmonics: int) -> FloatArray:
    cols = [np.ones_like(s)]
    for k in range(1, harmonics + 1):
        cols += [np.cos(2 * math.pi * k * s), np.sin(2 * math.pi * k * s)]
    return np.stack(cols, axis=1)


def chord_parameter(points_m: FloatArray) -> FloatArray:
    """Normalised cumulative chord length of a closed point sequence, in [0, 1)."""
    steps = np.hypot(*np.diff(np.vstack([points_m, points_m[:1]]), axis=0).T)
    total = float(steps.sum())
    if total <= 0:
        raise ValueError("the points do not span any length")
    return np.concatenate([[0.0], np.cumsum(steps[:-1])]) / total


def fit_periodic_model(
    points_m: ArrayLike, *, max_harmonics: int = 24, s: ArrayLike | None = None
) -> PeriodicFit:
    """Penalised Fourier fit of a closed point sequence, smoothing chosen by GCV.

    The penalty is ``lambda * sum_k (2 pi k)^4 (a_k^2 + b_k^2)``, the integral
    of the squared second derivative; ``lambda`` minimises the generalised
    cross-validation score ``N RSS / (N - tr H)^2`` over a log grid.

    Parameters
    ----------
    points_m
        Points (N, 2) [m]; in order around the curve unless ``s`` is given.
    max_harmonics
        Upper bound on the harmonics K.
    s
        The parameter of each point in [0, 1) (N,); the normalised chord
        length of the sequence when None. Given, the points may come in any
        order and go round more than once (a second look).
    """
    pts = np.asarray(points_m, dtype=np.float64)
    n = len(pts)
    if n < 5:
        raise ValueError(f"a closed fit needs at least 5 points, got {n}")
    s = chord_parameter(pts) if s is None else np.mod(np.asarray(s, dtype=np.float64), 1.0)
    # No harmonic shorter than twice the widest gap between points (Nyquist on
    # the sparsest stretch) and at most N/4: beyond that, the fit is free to
    # oscillate between the points, and GCV, which only sees the points, cannot tell.
    ordered = np.sort(s)
    widest_gap = float(np.max(np.diff(np.concatenate([ordered, [ordered[0] + 1.0]]))))
    harmonics = max(1, min(max_harmonics, n // 4, int(0.5 / max(widest_gap, 1e-9))))
    basis = _basis(s, harmonics)
    gram = basis.T @ basis
    rhs = basis.T @ pts
    k = np.repeat(np.arange(1, harmonics + 1), 2)
    roughness = np.diag(np.concatenate([[0.0], (2 * math.pi * k) ** 4]))
    scale = np.trace(gram) / max(np.trace(roughness), 1e-300)
    best: tuple[float, float, FloatArray, FloatArray] | None = None
    for lam in np.logspace(-10, 2, 49) * scale:
        system = gram + lam * roughness
        coeffs = np.linalg.solve(system, rhs)
        trace_h = float(np.trace(np.linalg.solve(system, gram)))
        rss = float(np.sum((basis @ coeffs - pts) ** 2))
        gcv = n * rss / max(n - trace_h, 1e-9) ** 2
        if best is None or gcv < best[0]:
            best = (gcv, float(lam), coeffs, system)
    assert best is not None
    _, lam, coeffs, system = best
    inverse = np.linalg.inv(system)
    return PeriodicFit(coeffs, harmonics, lam, s, pts - basis @ coeffs, inverse @ gram @ inverse)


def fit_periodic(points_m: ArrayLike, *, max_harmonics: int = 24, samples: int = 400) -> FloatArray:
    """The closed ring (samples + 1, 2) [m] of :func:`fit_periodic_model`."""
    return fit_periodic_model(points_m, max_harmonics=max_harmonics).ring(samples)


def estimate_boundary(
    points_m: ArrayLike, reference_m: tuple[float, float] | None, cfg: EstimatorConfig
) -> FloatArray:
    """The estimation phase with a mission's ``mission.estimator`` settings."""
    if cfg.method == "polynomial":
        if reference_m is None:
            raise ValueError("the polynomial estimator needs O_ref")
        return fit_polynomial(
            points_m, reference_m, degree=cfg.polynomial_degree, samples=cfg.resample_points
        )
    return fit_periodic(points_m, max_harmonics=cfg.max_harmonics, samples=cfg.resample_points)


def ring_crossings(ring_m: ArrayLike) -> int:
    """How many times a closed ring crosses itself: pairs of its segments that cross.

    Segments that share a vertex (neighbours, and the last with the first)
    do not count; a simple closed curve has none.

    >>> square = [(0, 0), (1, 0), (1, 1), (0, 1), (0, 0)]
    >>> ring_crossings(square)
    0
    >>> ring_crossings([(0, 0), (1, 1), (1, 0), (0, 1), (0, 0)])  # a bow tie
    1
    """
    p = np.asarray(ring_m, dtype=np.float64)
    if len(p) > 1 and np.allclose(p[0], p[-1]):
        p = p[:-1]
    n = len(p)
    if n < 4:
        return 0
    a, d = p, np.roll(p, -1, axis=0) - p  # segment k runs from a[k] along d[k]

    def cross(u: FloatArray, v: FloatArray) -> FloatArray:
        return np.asarray(u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0])

    i, j = np.triu_indices(n, 2)
    apart = ~((i == 0) & (j == n - 1))
    i, j = i[apart], j[apart]
    r = a[j] - a[i]
    den = cross(d[i], d[j])
    with np.errstate(divide="ignore", invalid="ignore"):
        t = cross(r, d[j]) / den  # a[i] + t d[i] = a[j] + u d[j]
        u = cross(r, d[i]) / den
    return int(np.count_nonzero((t > 0) & (t < 1) & (u > 0) & (u < 1)))


def signed_area(ring_m: ArrayLike) -> float:
    """Area [m^2] a closed ring (N, 2) encloses by the shoelace formula, > 0 counter-clockwise.

    >>> signed_area([(0, 0), (2, 0), (2, 1), (0, 1), (0, 0)])
    2.0
    """
    p = np.asarray(ring_m, dtype=np.float64)
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def region_measures(
    ring_m: ArrayLike, inner_m: ArrayLike | None = None, outer_m: ArrayLike | None = None
) -> dict[str, float]:
    """What a crew asks of a closed boundary first: the area it encloses and its length.

    ``boundary_area_m2`` and ``boundary_perimeter_m`` of ``ring_m``; with an
    uncertainty band (``inner_m``, ``outer_m``), the areas its two rings
    enclose, ``boundary_area_inner_m2`` and ``boundary_area_outer_m2``: the
    region's area lies between them as often as the boundary lies in the band.
    A flight passes the band as written, widened by the vehicle's position
    error: a fixed offset of the whole map would move the region without
    changing its area, but a receiver's error drifts during the loop and
    bends the map (the demo flown on a 0.5 m GNSS, in
    ``tests/integration/test_memory_flight.py``: 11 % low, outside the areas
    of the field's band alone).

    >>> import numpy as np
    >>> t = np.linspace(0, 2 * np.pi, 2001)
    >>> unit = np.c_[np.cos(t), np.sin(t)]
    >>> m = region_measures(unit, 0.9 * unit, 1.1 * unit)
    >>> {k: round(v, 3) for k, v in m.items()}  # doctest: +NORMALIZE_WHITESPACE
    {'boundary_area_m2': 3.142, 'boundary_perimeter_m': 6.283,
     'boundary_area_inner_m2': 2.545, 'boundary_area_outer_m2': 3.801}
    """
    out = {
        "boundary_area_m2": abs(signed_area(ring_m)),
        "boundary_perimeter_m": path_length_m(ring_m),
    }
    if inner_m is not None and outer_m is not None:
        out["boundary_area_inner_m2"] = abs(signed_area(inner_m))
        out["boundary_area_outer_m2"] = abs(signed_area(outer_m))
    return out


def largest_closed_ring(
    xs: FloatArray,
    ys: FloatArray,
    values: ArrayLike,
    level: float,
    *,
    near_m: tuple[float, float] | None = None,
    within_m: float = 0.5,
) -> FloatArray | None:
    """The closed line ``{values = level}`` on a grid that encloses most area, counter-clockwise.

    ``values`` is (len(ys), len(xs)), masked where unknown. Lines that leave
    the grid (or a masked cell) do not close and do not count. With
    ``near_m``, only the lines passing within ``within_m`` of it count, if
    any does: two regions side by side can both close, and the one wanted is
    the one a loop started on. Returns the ring (K, 2), first point repeated
    last, or None when no line closes.
    """
    rings = []
    for raw in contourpy.contour_generator(xs, ys, values).lines(level):
        line = np.asarray(raw, dtype=np.float64)
        if len(line) >= 4 and np.allclose(line[0], line[-1]):
            rings.append(line)
    if near_m is not None:
        near = [r for r in rings if np.min(np.hypot(*(r - np.asarray(near_m)).T)) <= within_m]
        rings = near or rings
    if not rings:
        return None
    best = max(rings, key=lambda r: abs(signed_area(r)))
    return best if signed_area(best) > 0 else best[::-1].copy()


def resample_ring(ring_m: ArrayLike, samples: int) -> FloatArray:
    """A closed ring (samples + 1, 2) [m], evenly spaced in arc length, counter-clockwise.

    >>> ring = resample_ring([(0, 0), (0, 2), (2, 2), (2, 0), (0, 0)], 4)  # clockwise in
    >>> ring.tolist()
    [[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0], [0.0, 0.0]]
    """
    p = np.asarray(ring_m, dtype=np.float64)
    if not np.allclose(p[0], p[-1]):
        p = np.vstack([p, p[:1]])
    if signed_area(p) < 0:
        p = p[::-1]
    along = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(p, axis=0).T))])
    s = np.arange(samples) * along[-1] / samples
    out = np.c_[np.interp(s, along, p[:, 0]), np.interp(s, along, p[:, 1])]
    return np.vstack([out, out[:1]])
