"""The ground's dose field, estimated from readings taken in the air through the detector's kernel.

From 20-40 m a detector reads the ground's dose rate smoothed by a
footprint tens to hundreds of metres wide, so the level set of the readings
(the line the follower flies) lies off the crew's line on the ground by a
good part of a small region's radius. This module models the ground instead.

**The kernel** (`DetectorKernel`; docs/fields.md): a detector at height ``h``
sees a patch of ground at slant distance ``d = sqrt(h^2 + r^2)`` with the
uncollided weight ``exp(-mu d) / d^2``, normalised so that a uniform plane
``D`` [uSv/h at 1 m] reads ``c D`` at 1 m::

    n(x) = b + c / (2 pi E1(mu)) * integral D(y) exp(-mu |x - y|_h) / |x - y|_h^2 dy

with ``c`` the calibration's cps per uSv/h, ``b`` its background [cps]. It is
the companion's own, from ``sensor.calibration``: it works on a real vehicle
with no simulator (the test holds it against the fake's
`fakeautopilot.detector.AerialDetector`, another code).

**The model** (`GroundModel`): a Gaussian process on the ground's dose
``D``, observed through linear functionals of it (Rasmussen and Williams
2006, section 9.1; the airborne-survey form of it is a deconvolution of the
detector's kernel, Billings, Minty and Newsam 2003). ``D`` has an unknown
constant mean ``m`` and a Matern covariance of smoothness 5/2, variance
``s^2`` and length ``l`` (Rasmussen and Williams 2006, 4.2.1; the squared
exponential is too sure of itself here, `SMOOTHNESS`); each reading is ``b + (K D)(x) + e`` with
``e`` its Poisson noise (the counts it stands for). The kernel and the prior
are both isotropic, so every covariance the model needs is a function of a
distance alone, computed once on a radial table through the Hankel transform:

- between two readings: ``s^2 (k * rho * k)(r)``;
- between the ground at ``q`` and a reading: ``s^2 (rho * k)(r)``;

and the posterior of ``D(q)`` is universal kriging with those (the mean
``m`` estimated with its own uncertainty, generalised least squares). All
readings are taken at one height: the companion corrects each to
``mission.altitude_m`` as it arrives (``sensor.calibration.height_correction``).
The length and variance ``(l, s)`` are chosen on a small grid by the
restricted (marginal) likelihood: of those within `LIKELIHOOD_DROP` of the
best, the shortest length. Pure: numpy and scipy, no I/O.

**The boundary** (`GroundEstimate`): the posterior mean's level set at the
crew's threshold, and its band: the ground where the threshold is within two
posterior standard deviations of the mean, between the level sets of
``mean - 2 sd`` and ``mean + 2 sd``. It is wide where the readings do not pin
the ground (a lobe narrower than the footprint, a region's unread inside) and
narrow where they do.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import contourpy
import numpy as np
from matplotlib.path import Path as PolygonPath
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import cho_factor, cho_solve, solve_triangular
from scipy.special import exp1, j0

from companion.config.dose import MIN_HEIGHT_M, REFERENCE_HEIGHT_M
from companion.estimation import signed_area

__all__ = [
    "DetectorKernel",
    "GroundEstimate",
    "GroundModel",
    "GroundView",
    "band_across",
    "fit_ground",
]

FloatArray = NDArray[np.float64]

LENGTH_FACTORS = (0.35, 0.5, 0.7, 1.0, 1.4)
"""The prior's length ``l`` tried, in units of the detector's height plus the scale."""
SIGMA_FACTORS = (0.5, 1.0, 2.0, 4.0)
"""Its standard deviation tried, in units of the spread of the readings' dose."""
SMOOTHNESS = 2.5
"""The prior's Matern smoothness nu (`spectral_density`). The squared exponential (nu
infinite) is too sure of itself: from noise-free readings over the whole of field-plume's
box its 2-sigma band held the ground's line on 59 % of it (docs/results/ground_model.md)."""
LIKELIHOOD_DROP = 2.0
"""A length and variance whose restricted log likelihood is within this of the best may be
chosen; of those, the shortest length is (the readings cannot tell the ground's finer lengths
apart: the shortest they allow makes the widest, honest band)."""
MAX_READINGS = 2500
"""At most this many readings in the model (means over cells past it: `bin_readings`)."""
HYPER_READINGS = 600
"""At most this many choose the prior's length and variance (the marginal likelihood's grid)."""
MAX_GRID_SIDE = 120
"""Cells a side of the grid the level sets are drawn on, at most (coarser cells past it)."""
MODEL_ERROR = 0.02
"""Each reading's error beyond its counts, relative: the kernel's against the real detector
(the companion's and the simulator's agree within 3 %), the height correction's, the
calibration's."""


@dataclass(frozen=True)
class DetectorKernel:
    """A detector's view of the ground from ``height_m`` (see the module docstring).

    Parameters
    ----------
    cps_per_uSv_h
        Counts a second over a uniform plane of 1 uSv/h, read 1 m above it.
    background_cps
        What it reads with no ground dose at all (cosmic, radon, its own).
    mu_per_m
        The air's linear attenuation [1/m].
    height_m
        The height it reads from [m].
    """

    cps_per_uSv_h: float
    background_cps: float
    mu_per_m: float
    height_m: float

    @property
    def plane_cps_per_uSv_h(self) -> float:
        """What a uniform plane of 1 uSv/h reads at `height_m` [cps]: ``c E1(mu h) / E1(mu)``."""
        h = max(self.height_m, MIN_HEIGHT_M)
        return float(
            self.cps_per_uSv_h * exp1(self.mu_per_m * h) / exp1(self.mu_per_m * REFERENCE_HEIGHT_M)
        )

    def weight(self, r_m: ArrayLike) -> FloatArray:
        """The kernel per unit ground area at ground distance ``r_m`` [cps per uSv/h per m^2]."""
        h = max(self.height_m, MIN_HEIGHT_M)
        d2 = np.asarray(r_m, dtype=np.float64) ** 2 + h * h
        norm = self.cps_per_uSv_h / (2.0 * math.pi * exp1(self.mu_per_m * REFERENCE_HEIGHT_M))
        return np.asarray(norm * np.exp(-self.mu_per_m * np.sqrt(d2)) / d2, dtype=np.float64)

    def radius_m(self, fraction: float = 0.9) -> float:
        """The radius holding ``fraction`` of the kernel's weight over a plane [m].

        With ``r dr = d dd`` the weight inside slant distance ``d`` is
        ``E1(mu h) - E1(mu d)`` of ``E1(mu h)``.
        """
        h = max(self.height_m, MIN_HEIGHT_M)
        total = exp1(self.mu_per_m * h)
        lo, hi = h, h + 20.0 / self.mu_per_m
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            if (total - exp1(self.mu_per_m * mid)) / total < fraction:
                lo = mid
            else:
                hi = mid
        return float(math.sqrt(max(lo * lo - h * h, 0.0)))

    def expected_cps(
        self, dose: object, points_m: ArrayLike, *, cell_m: float = 2.0, reach_m: float = 1500.0
    ) -> FloatArray:
        """Expected readings at ``points_m`` (N, 2) over a ground map ``dose(xy (..., 2))``.

        A plain sum over square cells of ``cell_m`` out to ``reach_m``, the
        ground beyond it taken as the map under the detector (its share,
        ``E1(mu d_reach) / E1(mu h)`` of the plane's). For tests and checks:
        a few points at a time.
        """
        pts = np.atleast_2d(np.asarray(points_m, dtype=np.float64))
        n = math.ceil(reach_m / cell_m)
        offsets = (np.arange(-n, n + 1) + 0.0) * cell_m
        ox, oy = np.meshgrid(offsets, offsets)
        r = np.hypot(ox, oy)
        inside = r <= reach_m
        w = self.weight(r[inside]) * cell_m * cell_m
        h = max(self.height_m, MIN_HEIGHT_M)
        d_reach = math.sqrt(reach_m * reach_m + h * h)
        tail = exp1(self.mu_per_m * d_reach) / exp1(self.mu_per_m * h)
        out = np.empty(len(pts))
        for i, p in enumerate(pts):
            ground = dose(np.stack([p[0] + ox[inside], p[1] + oy[inside]], axis=-1))  # type: ignore[operator]
            under = dose(p[None, :])[0]  # type: ignore[operator]
            out[i] = float(w @ ground) + self.plane_cps_per_uSv_h * tail * float(under)
        return out + self.background_cps


@dataclass
class _Tables:
    """The covariances as functions of distance, on a radial table, for one length ``l``."""

    r_m: FloatArray
    ground_reading: FloatArray  # (rho * k)(r) [cps per (uSv/h)^2 of prior variance]
    reading_reading: FloatArray  # (k * rho * k)(r) [cps^2 per (uSv/h)^2]

    def gr(self, r: FloatArray) -> FloatArray:
        return np.interp(r, self.r_m, self.ground_reading, right=0.0)

    def rr(self, r: FloatArray) -> FloatArray:
        return np.interp(r, self.r_m, self.reading_reading, right=0.0)


def spectral_density(w: FloatArray, length_m: float, smoothness: float) -> FloatArray:
    """The prior's covariance in the 2-D Fourier domain, normalised so that ``rho(0) = 1``.

    ``smoothness`` is Matern's nu (Rasmussen and Williams 2006, eq. 4.15, in
    two dimensions): ``4 pi nu a^nu (a + w^2)^-(nu + 1)`` with ``a = 2 nu / l^2``;
    infinite is the squared exponential's ``2 pi l^2 exp(-l^2 w^2 / 2)``.
    """
    if math.isinf(smoothness):
        return np.asarray(2.0 * math.pi * length_m**2 * np.exp(-0.5 * (length_m * w) ** 2))
    a = 2.0 * smoothness / length_m**2
    return np.asarray(4.0 * math.pi * smoothness * a**smoothness * (a + w * w) ** -(smoothness + 1))


def _tables(kernel: DetectorKernel, length_m: float, reach_m: float, smoothness: float) -> _Tables:
    """The radial covariance tables, through the 2-D Fourier transform of isotropic functions.

    For isotropic ``f`` the transform is the Hankel transform
    ``F(w) = 2 pi int f(r) J0(w r) r dr``, and a convolution is a product:
    ``(rho * k)(r) = 1/(2 pi) int rho^(w) k^(w) J0(w r) w dw``, with the
    prior's ``rho^(w)`` (`spectral_density`). The readings' table
    is then a sum of ``J0(w r)`` with weights ``rho^ k^2 >= 0``: positive
    definite as a covariance must be (a convolution on a lag grid by FFT, then
    interpolated, is so only nearly, and a Cholesky factor fails on it).
    """
    h = max(kernel.height_m, MIN_HEIGHT_M)
    finest = min(length_m, h)
    # at the end the kernel's k^ is about e^-12 of its peak (it falls as e^(-h w)), and the
    # prior's rho^ e^-72 (squared exponential) or under 1e-5 (Matern 5/2)
    w = np.linspace(0.0, 12.0 / finest, 1200)
    dw = w[1] - w[0]
    r_in = np.arange(0.0, reach_m, min(finest / 20.0, 1.0))
    dr = r_in[1] - r_in[0]
    k_hat = np.empty_like(w)
    weights = kernel.weight(r_in) * r_in * dr * 2.0 * math.pi
    for lo in range(0, len(w), 200):
        k_hat[lo : lo + 200] = j0(np.outer(w[lo : lo + 200], r_in)) @ weights
    rho_hat = spectral_density(w, length_m, smoothness)
    r_out = np.arange(0.0, reach_m, min(finest / 40.0, 0.5))
    basis = j0(np.outer(r_out, w)) * (w * dw / (2.0 * math.pi))
    return _Tables(
        r_out,
        np.asarray(basis @ (rho_hat * k_hat), dtype=np.float64),
        np.asarray(basis @ (rho_hat * k_hat * k_hat), dtype=np.float64),
    )


def _distances(a: FloatArray, b: FloatArray) -> FloatArray:
    d = a[:, None, :] - b[None, :, :]
    return np.asarray(np.hypot(d[..., 0], d[..., 1]), dtype=np.float64)


@dataclass
class GroundModel:
    """The posterior of the ground's dose given readings (see the module docstring).

    Build it with `fit_ground`. `predict` gives the posterior mean and
    standard deviation of ``D`` [uSv/h at 1 m] anywhere.
    """

    kernel: DetectorKernel
    length_m: float
    sigma_uSv_h: float
    xy_m: FloatArray  # (N, 2) where the readings were taken
    mean_uSv_h: float  # the GLS estimate of the constant mean
    log_likelihood: float
    _tables: _Tables = field(repr=False)
    _chol: tuple[FloatArray, bool] = field(repr=False)
    _alpha: FloatArray = field(repr=False)  # S^-1 (y - b - F m)
    _s_inv_ones: FloatArray = field(repr=False)  # S^-1 h, h = F 1 the readings' regressor
    _ones_s_ones: float = field(repr=False)  # h^T S^-1 h

    def predict(self, q_m: ArrayLike, *, with_sd: bool = True) -> tuple[FloatArray, FloatArray]:
        """Posterior mean and standard deviation of the ground's dose at ``q_m`` (M, 2)."""
        q = np.atleast_2d(np.asarray(q_m, dtype=np.float64))
        mean = np.empty(len(q))
        sd = np.full(len(q), np.nan)  # unless with_sd
        s2 = self.sigma_uSv_h**2
        for lo in range(0, len(q), 2048):
            chunk = q[lo : lo + 2048]
            c = s2 * self._tables.gr(_distances(chunk, self.xy_m))  # (M, N)
            mean[lo : lo + 2048] = self.mean_uSv_h + c @ self._alpha
            if with_sd:
                lower = self._chol[0]
                v = solve_triangular(lower, c.T, lower=True, check_finite=False)
                gls = 1.0 - c @ self._s_inv_ones
                var = s2 - np.sum(v * v, axis=0) + gls * gls / self._ones_s_ones
                sd[lo : lo + 2048] = np.sqrt(np.maximum(var, 0.0))
        return mean, sd


def _fit_one(
    kernel: DetectorKernel,
    tables: _Tables,
    xy: FloatArray,
    excess: FloatArray,
    noise_var: FloatArray,
    sigma: float,
) -> tuple[float, tuple[FloatArray, bool], FloatArray, FloatArray, float, float]:
    f = kernel.plane_cps_per_uSv_h
    s = sigma * sigma * tables.rr(_distances(xy, xy)) + np.diag(noise_var)
    try:
        chol = cho_factor(s, lower=True, check_finite=False)
    except np.linalg.LinAlgError:  # the tables' interpolation is PSD only nearly
        s[np.diag_indices_from(s)] += 1e-6 * float(np.max(np.diag(s)))
        chol = cho_factor(s, lower=True, check_finite=False)
    ones = np.full(len(xy), f)
    s_inv_ones = cho_solve(chol, ones, check_finite=False)
    ones_s_ones = float(ones @ s_inv_ones)
    mean = float(s_inv_ones @ excess) / ones_s_ones
    resid = excess - f * mean
    alpha = cho_solve(chol, resid, check_finite=False)
    log_det = 2.0 * float(np.sum(np.log(np.diag(chol[0]))))
    loglik = -0.5 * float(resid @ alpha) - 0.5 * log_det - 0.5 * math.log(ones_s_ones)
    return loglik, chol, alpha, s_inv_ones, ones_s_ones, mean


def bin_readings(
    xy_m: FloatArray, cps: FloatArray, counts_per_unit: float, max_points: int
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """At most ``max_points`` readings: means over square cells, the cell the smallest that does.

    Returns (places (K, 2), values (K,), counts each stands for (K,)). A mean
    over a cell is taken at its readings' mean place: the cells start at a
    metre and grow by half until few enough are filled, so a survey's lines
    are smeared along themselves by a cell, far less than the footprint.
    """
    if len(xy_m) <= max_points:
        return xy_m, cps, np.full(len(cps), counts_per_unit)
    cell = 1.0
    while True:
        keys = np.floor(xy_m / cell).astype(np.int64)
        _, which, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
        if len(counts) <= max_points:
            break
        cell *= 1.5
    which = which.ravel()
    n = len(counts)
    places = np.c_[
        np.bincount(which, xy_m[:, 0], n) / counts, np.bincount(which, xy_m[:, 1], n) / counts
    ]
    values = np.bincount(which, cps, n) / counts
    return places, values, counts_per_unit * counts.astype(np.float64)


def fit_ground(
    kernel: DetectorKernel,
    xy_m: ArrayLike,
    cps: ArrayLike,
    counts_per_unit: float,
    *,
    scale_m: float,
    lengths_m: tuple[float, ...] | None = None,
) -> GroundModel:
    """The ground model of readings ``cps`` (N,) taken at ``xy_m`` (N, 2), at the kernel's height.

    ``counts_per_unit``: the counts one unit of a reading stands for (its
    Poisson noise: a reading ``n`` has variance ``n / counts_per_unit``).
    ``scale_m``: the mission's scale, which sets the lengths tried (with the
    height) unless ``lengths_m`` are given. The length and variance are
    chosen on at most `HYPER_READINGS` of the readings (cell means), the
    model then made from at most `MAX_READINGS`.
    """
    xy_all = np.asarray(xy_m, dtype=np.float64)
    y_all = np.asarray(cps, dtype=np.float64)
    f = kernel.plane_cps_per_uSv_h
    base = kernel.height_m + scale_m
    lengths = lengths_m or tuple(base * x for x in LENGTH_FACTORS)
    extent = float(np.ptp(xy_all[:, 0]) + np.ptp(xy_all[:, 1]))

    def prepared(max_points: int) -> tuple[FloatArray, FloatArray, FloatArray]:
        xy, y, per_reading = bin_readings(xy_all, y_all, counts_per_unit, max_points)
        noise_var = np.maximum(y, 1.0) / per_reading + (MODEL_ERROR * y) ** 2
        return xy, y - kernel.background_cps, noise_var

    xy, excess, noise_var = prepared(HYPER_READINGS)
    spread = max(float(np.std(excess)) / f, 1e-6)
    tried: list[tuple[float, float, float]] = []  # (log likelihood, length, sigma)
    tables_of: dict[float, _Tables] = {}
    for length in lengths:
        reach = extent + 4.0 * length + kernel.radius_m(0.99)
        tables_of[length] = _tables(kernel, length, reach, SMOOTHNESS)
        for factor in SIGMA_FACTORS:
            loglik = _fit_one(kernel, tables_of[length], xy, excess, noise_var, spread * factor)[0]
            tried.append((loglik, length, spread * factor))
    best = max(tried)[0]
    # the shortest length the readings do not reject: the band's honest end of them
    _, length, sigma = min(
        (t for t in tried if t[0] >= best - LIKELIHOOD_DROP), key=lambda t: (t[1], -t[0])
    )
    xy, excess, noise_var = prepared(MAX_READINGS)
    loglik, chol, alpha, s_inv_ones, ones_s_ones, mean = _fit_one(
        kernel, tables_of[length], xy, excess, noise_var, sigma
    )
    return GroundModel(
        kernel, length, sigma, xy, mean, loglik, tables_of[length], chol, alpha,
        s_inv_ones, ones_s_ones,
    )  # fmt: skip


@dataclass
class GroundEstimate:
    """The ground's line at a threshold, and its band, from a `GroundModel` on a grid."""

    ring_m: FloatArray  # the posterior mean's level set [m]
    inner_m: FloatArray | None  # level set of mean - 2 sd: inside it the region surely is
    outer_m: FloatArray | None  # level set of mean + 2 sd: outside it surely not
    grid: tuple[FloatArray, FloatArray, FloatArray, FloatArray] = field(repr=False)

    @classmethod
    def of(
        cls,
        model: GroundModel,
        threshold_uSv_h: float,
        near_m: FloatArray,
        *,
        margin_m: float,
        cell_m: float,
        sigmas: float = 2.0,
        with_band: bool = True,
    ) -> GroundEstimate | None:
        """The level sets nearest the ring ``near_m`` (the visible estimate), or None.

        ``with_band`` False: the mean's level set alone (the posterior's standard
        deviation on the grid, the costliest part, is not computed).
        """
        lo = near_m.min(axis=0) - margin_m
        hi = near_m.max(axis=0) + margin_m
        cell_m = max(cell_m, float(np.max(hi - lo)) / MAX_GRID_SIDE)  # the closing's cost
        xs = np.arange(lo[0], hi[0] + cell_m, cell_m)
        ys = np.arange(lo[1], hi[1] + cell_m, cell_m)
        xx, yy = np.meshgrid(xs, ys)
        mean, sd = model.predict(np.c_[xx.ravel(), yy.ravel()], with_sd=with_band)
        mean, sd = mean.reshape(xx.shape), sd.reshape(xx.shape)
        ring = _nearest_ring(xs, ys, mean, threshold_uSv_h, near_m)
        if ring is None:
            return None
        if not with_band:
            return cls(ring, None, None, (xs, ys, mean, sd))
        inner = _nearest_ring(xs, ys, mean - sigmas * sd, threshold_uSv_h, ring)
        outer = _nearest_ring(xs, ys, mean + sigmas * sd, threshold_uSv_h, ring)
        # a band's ring on the wrong side of the line is another line's (the one that
        # belongs there ran off the grid): no ring rather than a wrong one
        area = abs(signed_area(ring))
        inner = None if inner is None or abs(signed_area(inner)) > area else inner
        outer = None if outer is None or abs(signed_area(outer)) < area else outer
        return cls(ring, inner, outer, (xs, ys, mean, sd))


def band_across(
    model: GroundModel, ring_m: FloatArray, *, sigmas: float = 2.0, step_m: float = 1.0
) -> tuple[FloatArray, FloatArray]:
    """Rings ``sigmas`` posterior standard deviations inside and outside ``ring_m``, point by point.

    At each point the half-width is ``sigmas * sd / |grad mean|``, across the
    ring along the mean's gradient (into the region where the dose rises),
    as the follower's field model draws its band: the rings keep the ring's
    points, one for one (`BoundaryEstimate`). The gradient is the posterior
    mean's, by central differences ``step_m`` apart; where it is flatter than
    the standard deviation over the region's scale, the band is that scale.
    """
    ring = np.asarray(ring_m, dtype=np.float64)
    _, sd = model.predict(ring)
    dx = np.array([step_m, 0.0])
    dy = np.array([0.0, step_m])
    gx = model.predict(ring + dx, with_sd=False)[0] - model.predict(ring - dx, with_sd=False)[0]
    gy = model.predict(ring + dy, with_sd=False)[0] - model.predict(ring - dy, with_sd=False)[0]
    grad = np.c_[gx, gy] / (2.0 * step_m)
    slope = np.hypot(grad[:, 0], grad[:, 1])
    floor = np.maximum(sd, 1e-9) / model.length_m  # a band of the prior's length at most
    inward = grad / np.maximum(slope, 1e-12)[:, None]
    half = sigmas * sd / np.maximum(slope, floor)
    return ring + half[:, None] * inward, ring - half[:, None] * inward


def _nearest_ring(
    xs: FloatArray, ys: FloatArray, z: FloatArray, level: float, near_m: FloatArray
) -> FloatArray | None:
    """The closed level set of ``z`` at ``level`` whose points lie nearest ``near_m`` on average."""
    gen = contourpy.contour_generator(xs, ys, z)
    best, best_d = None, math.inf
    centre = near_m.mean(axis=0)
    for line in gen.lines(level):
        line = np.asarray(line, dtype=np.float64)
        if len(line) < 4 or np.hypot(*(line[0] - line[-1])) > 1e-6:
            continue  # open: runs off the grid
        d = float(np.mean(np.min(_distances(near_m[:: max(1, len(near_m) // 100)], line), axis=1)))
        if not _winds_round(line, centre):
            d += 1e9
        if d < best_d:
            best, best_d = line, d
    return best


def _winds_round(ring: FloatArray, point: FloatArray) -> bool:
    return bool(PolygonPath(ring).contains_point(tuple(point)))


@dataclass(frozen=True)
class GroundView:
    """What a tracker needs to hand over the ground's line: the kernel, the crew's threshold.

    ``scale_m`` is the mission's scale (the prior's lengths are tried round
    the height plus it).
    """

    kernel: DetectorKernel
    threshold_uSv_h: float
    scale_m: float

    def estimate(
        self,
        xy_m: FloatArray,
        values: FloatArray,
        counts_per_unit: float,
        *,
        near_m: FloatArray,
        sigmas: float,
    ) -> tuple[FloatArray, FloatArray, FloatArray] | None:
        """The ground's line nearest ``near_m`` and its band's rings, point for point; or None.

        Readings at ``xy_m`` with values ``values`` [cps], all at the kernel's
        height. None where the model's level set does not close round the
        region within the footprint of ``near_m``.
        """
        model = fit_ground(self.kernel, xy_m, values, counts_per_unit, scale_m=self.scale_m)
        found = GroundEstimate.of(
            model,
            self.threshold_uSv_h,
            near_m,
            margin_m=self.kernel.radius_m(0.9),
            cell_m=5.0,
            with_band=False,  # the band handed over is across the ring, point for point
        )
        if found is None:
            return None
        inner, outer = band_across(model, found.ring_m, sigmas=sigmas)
        return found.ring_m, inner, outer
