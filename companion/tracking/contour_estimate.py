"""The contour follower's estimate: a field model of ``ln z``, its level set, a closed fit.

What :class:`~companion.tracking.contour.ContourTracker` builds its boundary
from, once the loop closes (and again after a second look):

- :class:`LogFieldModel`: ``ln z`` round the flown path, a quadratic trend
  plus a Gaussian process on the readings. :meth:`LogFieldModel.level_points`
  places seeds along the path on its level set ``ln beta``;
  :meth:`LogFieldModel.level_set` and :func:`level_set_near_path` trace that
  level set on a grid, the estimate where the closed fit fails.
- :func:`stretch_gap_m`: how far along the path each placed point is from
  the stretch of path nearest it, which drops points that slid onto another
  stretch (across a thin neck).
- :func:`fit_with_band`: the closed Fourier fit of the placed points
  (:func:`companion.estimation.fit_periodic_model`), reparametrised by
  nearest place, with its pointwise uncertainty band (:class:`BandedFit`).

docs/contour.md, "Estimation", says why each is so.

Readings on a weave round a single Gaussian, ``z = 1000 exp(-r^2 / 2)``
(whose ``ln z`` the trend holds exactly): the level set of ``beta = z(1)``
is the unit circle.

>>> t = np.linspace(0.0, 2.0 * math.pi, 40, endpoint=False)
>>> r = 1.0 + 0.1 * np.sin(7.0 * t)
>>> xy = np.c_[r * np.cos(t), r * np.sin(t)]
>>> model = LogFieldModel(xy, 1000.0 * np.exp(-0.5 * r**2), length_m=0.9)
>>> ring = model.level_set(math.log(1000.0) - 0.5, xy, margin_m=0.3)
>>> round(float(np.hypot(*ring.T).min()), 2), round(float(np.hypot(*ring.T).max()), 2)
(1.0, 1.0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from companion.config import COUNT_FLOOR
from companion.estimation import PeriodicFit, fit_periodic_model, largest_closed_ring

__all__ = [
    "COUNT_FLOOR",
    "GRID_CELLS",
    "GRID_SPACING_M",
    "LEVEL_SET_WIDER",
    "MAX_MODEL_READINGS",
    "MIN_GRADIENT_PER_M",
    "BandedFit",
    "LogFieldModel",
    "fit_with_band",
    "level_set_near_path",
    "nearest_parameter",
    "run_means",
    "stretch_gap_m",
]

FloatArray = NDArray[np.float64]

MIN_GRADIENT_PER_M = (
    0.2  # abs(grad ln z) is floored at this in d = (u - ln beta) / abs(g) [1/m] ...
)
PAPER_LENGTH_M = 0.9  # ... and a step onto the level set is at most 0.25 m, for a model this long:
# both follow the model's length scale (gp_length_m), as every length does (companion.config.scale)
REPARAMETRISATIONS = 5  # times each point's parameter moves to its nearest place on the fit
SIGNAL_VAR_FACTORS = np.logspace(0.0, 2.0, 9)  # the process's variance: this x the residuals'
GRID_SPACING_M = 0.03  # the field model's level set is traced on a grid this fine ...
GRID_CELLS = 400  # ... or this many cells across its box, if coarser
# a field model is fitted to at most this many points (its cost is N^2 in memory and N^3
# in time: 4,400 readings took 1.1 GB): past it, to means of runs of consecutive readings
MAX_MODEL_READINGS = 1500
MEAN_CHUNK_ELEMENTS = 2_000_000  # grid points x readings in one chunk of LogFieldModel.mean
LEVEL_SET_WIDER = 2.0  # a level set that runs off its grid is traced again on one this much wider


def stretch_gap_m(
    points_m: FloatArray,
    points_flown_m: FloatArray,
    path_m: FloatArray,
    path_flown_m: FloatArray,
    loop_length_m: float = math.inf,
) -> FloatArray:
    """Path between each point's seed and the stretch of path nearest the point [m].

    Parameters
    ----------
    points_m, points_flown_m
        Placed points (K, 2) [m] and the path flown to each one's seed (K,) [m].
    path_m, path_flown_m
        The flown path, sampled (N, 2) [m], and the path flown to each sample (N,) [m].
    loop_length_m
        The closed loop's length [m]: a gap of about one loop is none (the
        loop's end is back at its start); ``inf`` before closure.

    >>> path = np.c_[np.linspace(0.0, 4.0, 41), np.zeros(41)]
    >>> flown = np.linspace(0.0, 4.0, 41)
    >>> stretch_gap_m(np.array([[0.5, 0.1], [3.5, 0.1]]), np.array([0.5, 0.5]), path, flown)
    array([0., 3.])
    """
    nearest = cKDTree(path_m).query(points_m)[1]
    gap = np.abs(path_flown_m[nearest] - points_flown_m)
    if math.isfinite(loop_length_m):
        gap = np.minimum(gap, np.abs(gap - loop_length_m))
    return np.asarray(gap, dtype=np.float64)


@dataclass(frozen=True)
class BandedFit:
    """A closed fit with its uncertainty band.

    Attributes
    ----------
    fit : PeriodicFit
    s : ndarray (M,)
        Parameters of the ring's points (the last repeats the first).
    ring_m, inner_m, outer_m : ndarray (M, 2)
        The estimate and the band's rings [m].
    half_width_m : ndarray (M,)
        The band's half-width at each ring point [m].
    """

    fit: PeriodicFit
    s: FloatArray
    ring_m: FloatArray
    inner_m: FloatArray
    outer_m: FloatArray
    half_width_m: FloatArray


def nearest_parameter(
    fit: PeriodicFit,
    points_m: FloatArray,
    samples: int = 2000,
    *,
    around: FloatArray | None = None,
    reach: float = 0.08,
) -> FloatArray:
    """Parameter of each point's nearest place on ``fit``; within ``reach`` of ``around``.

    The window keeps a point by a thin neck on its own side of it.
    """
    grid = np.arange(samples) / samples
    curve = fit(grid)
    d2 = np.sum((points_m[:, None, :] - curve[None, :, :]) ** 2, axis=2)
    if around is not None:
        gap = np.abs((grid[None, :] - around[:, None] + 0.5) % 1.0 - 0.5)
        d2 = np.where(gap <= reach, d2, np.inf)
    return np.asarray(grid[np.argmin(d2, axis=1)], dtype=np.float64)


def fit_with_band(
    points_m: FloatArray,
    *,
    point_std_m: FloatArray,
    band_sigmas: float,
    max_harmonics: int = 24,
    samples: int = 400,
    s: FloatArray | None = None,
) -> BandedFit:
    """Closed fit of placed boundary points, its parameter corrected once, with a band.

    The first fit uses the chord parameter (or ``s``); every point's parameter is
    then moved to its nearest place on that curve, and the curve refitted (twice). The
    band's half-width at ``s`` is

        h(s) = k * sqrt(sigma_gp(s)^2 + sigma_n(s)^2 * b(s)^T C b(s))

    with ``sigma_gp(s)`` the points' own standard deviation across the level set
    (``point_std_m``, from the field model) and ``sigma_n(s)`` the RMS of their
    normal residuals about the curve, both smoothed along the curve by a
    periodic Gaussian kernel of 0.5 m in arc length; ``b(s)^T C b(s)`` is the
    fit's leverage (:meth:`PeriodicFit.leverage`) and ``k`` = ``band_sigmas``.
    """
    fit = fit_periodic_model(points_m, max_harmonics=max_harmonics, s=s)
    for _ in range(REPARAMETRISATIONS):
        s_points = nearest_parameter(fit, points_m, around=fit.s)
        fit = fit_periodic_model(points_m, max_harmonics=max_harmonics, s=s_points)
    grid = np.arange(samples) / samples
    curve = fit(grid)
    tangent = fit.derivative(grid)
    length_m = float(np.sum(np.hypot(*tangent.T)) / samples)
    area = 0.5 * float(np.sum(curve[:, 0] * tangent[:, 1] - curve[:, 1] * tangent[:, 0]))
    # outward normal: the tangent turned by -90 deg on a counter-clockwise curve
    unit = tangent / np.maximum(np.hypot(*tangent.T), 1e-12)[:, None]
    outward = np.c_[unit[:, 1], -unit[:, 0]] * (1.0 if area > 0 else -1.0)
    point_normal = fit.derivative(fit.s)
    point_normal /= np.maximum(np.hypot(*point_normal.T), 1e-12)[:, None]
    residual_n = np.abs(
        fit.residuals_m[:, 0] * point_normal[:, 1] - fit.residuals_m[:, 1] * point_normal[:, 0]
    )
    bandwidth = 0.5 / max(length_m, 1e-9)  # [unit s]
    gap = (grid[:, None] - fit.s[None, :] + 0.5) % 1.0 - 0.5
    kernel = np.exp(-0.5 * (gap / bandwidth) ** 2)
    total = np.maximum(kernel.sum(axis=1), 1e-12)
    local_var = (kernel @ residual_n**2) / total
    gp_var = (kernel @ np.asarray(point_std_m) ** 2) / total
    leverage = np.maximum(fit.leverage(grid), 0.0)
    half = band_sigmas * np.sqrt(gp_var + local_var * leverage)
    ring = np.vstack([curve, curve[:1]])
    inner = curve - half[:, None] * outward
    outer = curve + half[:, None] * outward
    return BandedFit(
        fit=fit,
        s=np.append(grid, 1.0),
        ring_m=ring,
        inner_m=np.vstack([inner, inner[:1]]),
        outer_m=np.vstack([outer, outer[:1]]),
        half_width_m=np.append(half, half[:1]),
    )


def run_means(a: FloatArray, runs: int) -> FloatArray:
    """Means of ``a``'s consecutive rows in runs of ``runs`` (the last may be shorter).

    >>> run_means(np.arange(5.0), 2).tolist()
    [0.5, 2.5, 4.0]
    """
    starts = np.arange(0, len(a), runs)
    sums = np.add.reduceat(np.asarray(a, dtype=np.float64), starts, axis=0)
    counts = np.diff(np.append(starts, len(a)))
    return np.asarray(sums / (counts if sums.ndim == 1 else counts[:, None]), dtype=np.float64)


class LogFieldModel:
    """``u(x) = ln z(x)`` near the flown path: a quadratic trend plus a Gaussian process.

    ==========  ===============================================  ==========
    symbol      meaning                                          code
    ==========  ===============================================  ==========
    u_i         ln max(z_i, 1), the log reading                  ``u``
    c           the counts one unit of z stands for              ``counts_per_unit``
    m(x)        quadratic trend, weighted least squares          ``trend``
    k(x, x')    s_f^2 exp(-abs(x - x')^2 / (2 l^2))              ``length_m``
    s_n,i^2     1 / (c max(z_i, 1)): a count's variance, in ln z ``noise_var``
    mu, var     posterior mean (+ trend) and variance at x       ``predict``
    ==========  ===============================================  ==========

    The variance adds the trend's own, ``a(x)^T Cov(trend) a(x)``: fitted to
    readings on a thin ribbon, the trend's offset and curvature trade off, and
    that moves a whole stretch of the level set at once.

    A single Gaussian's ``ln z`` is exactly quadratic, so the trend carries most
    of the field and the process only the mixture's departures from it.

    The process's variance ``s_f^2`` is the one of ``SIGNAL_VAR_FACTORS`` times
    the residuals' own variance (less the noise's) with the highest marginal
    likelihood. Fitted to a mixture along a ribbon, the quadratic trend
    underestimates the gradient across the ribbon (by 15-40 % on the paper's
    scene 2, noise-free), and that gradient sets how far each reading is moved
    onto the level set. The residuals' variance alone held the process too
    close to the trend; the likelihood picks a variance 3-10 times larger,
    which lets the weave's readings either side of the boundary correct it.

    A reading's noise is that of the counts behind it: ``counts_per_unit``
    (the sensor's period for a reading in cps, ``SensorConfig.counts_per_unit``)
    times the reading. Over ``max_readings``, the model is fitted to the means
    of runs of consecutive readings (a long loop is read far more densely
    than the process's length), each given the noise of one of its readings,
    not of their sum: a run also averages the field over its length, and at
    the sum's noise that error is fitted as signal (a kriged survey of 1,891
    readings in runs of 5 drew its circle 0.036-0.059 m off at the sum's
    noise, 0.029-0.049 m at one reading's, over six seeds).
    """

    def __init__(
        self,
        xy_m: FloatArray,
        z: FloatArray,
        *,
        length_m: float,
        counts_per_unit: float = 1.0,
        max_readings: int = MAX_MODEL_READINGS,
    ) -> None:
        runs = math.ceil(len(z) / max_readings)
        if runs > 1:
            xy_m, z = run_means(xy_m, runs), run_means(z, runs)
        floored = np.maximum(z, COUNT_FLOOR)
        self.u = np.log(floored)
        self.noise_var = 1.0 / (floored * counts_per_unit)
        self.centre = xy_m.mean(axis=0)
        self.xy = xy_m
        self.length_m = length_m
        self._scale = length_m / PAPER_LENGTH_M
        self.min_gradient_per_m = MIN_GRADIENT_PER_M / self._scale
        design = self._design(xy_m)
        w = 1.0 / self.noise_var
        weighted = design * np.sqrt(w)[:, None]
        self.trend = np.linalg.lstsq(weighted, self.u * np.sqrt(w), rcond=None)[0]
        residual = self.u - design @ self.trend
        # Cov(trend) = (A^T W A)^-1 chi^2, chi^2 the weighted residual per degree of freedom
        chi2 = float(np.sum(w * residual**2)) / max(len(self.u) - design.shape[1], 1)
        self._trend_information = weighted.T @ weighted  # A^T W A
        self._chi2 = chi2
        self.trend_cov = np.linalg.pinv(self._trend_information) * chi2
        scale = max(float(np.var(residual)) - float(np.mean(self.noise_var)), 1e-4)
        self.signal_var = 1.0
        shape = self._kernel(xy_m, xy_m)  # the kernel at unit variance
        best: tuple[float, float, FloatArray] | None = None
        for factor in SIGNAL_VAR_FACTORS:
            signal_var = float(factor) * scale
            chol = np.linalg.cholesky(signal_var * shape + np.diag(self.noise_var))
            white = np.linalg.solve(chol, residual)
            # ln p(r | s_f^2) = -r^T K^-1 r / 2 - ln det K / 2 + const
            log_likelihood = -0.5 * float(white @ white) - float(np.sum(np.log(np.diag(chol))))
            if best is None or log_likelihood > best[0]:
                best = (log_likelihood, signal_var, np.asarray(chol, dtype=np.float64))
        assert best is not None
        _, self.signal_var, self._chol = best
        self._alpha = np.linalg.solve(self._chol.T, np.linalg.solve(self._chol, residual))

    def _design(self, xy_m: FloatArray) -> FloatArray:
        dx, dy = (xy_m - self.centre).T
        return np.c_[np.ones_like(dx), dx, dy, dx * dx, dx * dy, dy * dy]

    def _kernel(self, a: FloatArray, b: FloatArray) -> FloatArray:
        d2 = np.sum((a[:, None, :] - b[None, :, :]) ** 2, axis=2)
        return np.asarray(self.signal_var * np.exp(-0.5 * d2 / self.length_m**2))

    def predict(self, q_m: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Mean ``mu`` (M,), gradient (M, 2) [1/m] and variance (M,) of ``u`` at ``q_m``."""
        k = self._kernel(q_m, self.xy)  # (M, N)
        dx, dy = (q_m - self.centre).T
        c = self.trend
        mean = self._design(q_m) @ c + k @ self._alpha
        trend_grad = np.c_[c[1] + 2 * c[3] * dx + c[4] * dy, c[2] + c[4] * dx + 2 * c[5] * dy]
        diff = self.xy[None, :, :] - q_m[:, None, :]  # d k / d q = k (x_i - q) / l^2
        gp_grad = np.einsum("mn,mnj,n->mj", k, diff, self._alpha) / self.length_m**2
        v = np.linalg.solve(self._chol, k.T)
        design = self._design(q_m)
        trend_var = np.einsum("ij,jk,ik->i", design, self.trend_cov, design)
        var = np.maximum(self.signal_var - np.sum(v * v, axis=0), 1e-12) + trend_var
        return mean, trend_grad + gp_grad, var

    def variance_with(
        self, q_m: FloatArray, extra_m: FloatArray, extra_noise_var: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """The variance of ``u`` at ``q_m`` now, and once readings at ``extra_m`` are taken too.

        A Gaussian process's variance depends on where it was read, not on
        what: a look's readings can be priced before it is flown. With
        ``C`` the posterior covariance given the readings so far and ``F``
        the new places (noise ``extra_noise_var``),
        ``var'(q) = var(q) - C(q, F) (C(F, F) + diag(noise))^-1 C(F, q)``
        for the process; the trend's, ``a(q)^T Cov'(trend) a(q)``, takes the
        new places' rows into its information ``A^T W A`` (where the loop read
        nothing, the quadratic's extrapolation is most of the variance).
        Returns (now (M,), after (M,)).
        """
        _, _, now = self.predict(q_m)
        v_q = np.linalg.solve(self._chol, self._kernel(self.xy, q_m))  # (N, M)
        v_f = np.linalg.solve(self._chol, self._kernel(self.xy, extra_m))  # (N, K)
        c_qf = self._kernel(q_m, extra_m) - v_q.T @ v_f
        c_ff = self._kernel(extra_m, extra_m) - v_f.T @ v_f + np.diag(extra_noise_var)
        process_gain = np.einsum("mk,km->m", c_qf, np.linalg.solve(c_ff, c_qf.T))
        design, extra = self._design(q_m), self._design(extra_m)
        information = self._trend_information + extra.T @ (extra / extra_noise_var[:, None])
        trend_cov = np.linalg.pinv(information) * self._chi2
        trend_gain = np.einsum("ij,jk,ik->i", design, self.trend_cov - trend_cov, design)
        return now, np.maximum(now - process_gain - trend_gain, 1e-12)

    def across(self, q_m: FloatArray, sigmas: float) -> tuple[FloatArray, FloatArray]:
        """At points ``q_m`` of a level set: the unit normal into the region, and the band.

        The band's half-width is ``sigmas * sqrt(var(q)) / abs(grad mu(q))``:
        the value's error over its slope, as for each placed point of the
        follower's fit. Returns (inward (M, 2), half-width (M,) [m]).
        """
        _, grad, var = self.predict(q_m)
        g = np.maximum(np.hypot(*grad.T), self.min_gradient_per_m)
        return grad / g[:, None], sigmas * np.sqrt(var) / g  # ln z rises into the region

    def band(self, ring_m: FloatArray, sigmas: float) -> tuple[FloatArray, FloatArray]:
        """Rings ``sigmas`` standard deviations inside and outside ``ring_m`` (:meth:`across`).

        ``ring_m`` is a closed level set of the mean (first point repeated
        last). Returns (inner, outer), closed.
        """
        inward, half = self.across(ring_m[:-1], sigmas)
        inner = ring_m[:-1] + half[:, None] * inward
        outer = ring_m[:-1] - half[:, None] * inward
        return np.vstack([inner, inner[:1]]), np.vstack([outer, outer[:1]])

    def mean(self, q_m: FloatArray, chunk: int | None = None) -> FloatArray:
        """Mean ``mu`` (M,) of ``u`` at ``q_m``, without :meth:`predict`'s gradient and variance.

        In chunks of ``chunk`` points: by default as many as keep the kernel's
        differences (chunk, N, 2) near 32 MB (4,096 points against 1,500
        readings took 100 MB at once).
        """
        if chunk is None:
            chunk = max(256, MEAN_CHUNK_ELEMENTS // max(len(self.xy), 1))
        out = np.empty(len(q_m))
        for start in range(0, len(q_m), chunk):
            q = q_m[start : start + chunk]
            out[start : start + chunk] = (
                self._design(q) @ self.trend + self._kernel(q, self.xy) @ self._alpha
            )
        return out

    def level_set(
        self,
        level: float,
        path_m: FloatArray,
        *,
        margin_m: float,
        spacing_m: float = GRID_SPACING_M,
        closed_at_edge: bool = False,
        near_m: tuple[float, float] | None = None,
    ) -> FloatArray | None:
        """The closed line ``{mu = level}`` round the flown path: the one enclosing most area.

        ``mu`` is traced on a grid of ``spacing_m`` over the path's bounding
        box, widened by ``margin_m`` (coarser on a box over ``GRID_CELLS``
        cells across, so a big survey costs no more). Where the path left a
        gap (a stretch it never flew), the line follows the model's own trend
        across it, as the fit would. Returns the ring (K, 2) [m], first point
        repeated last, or None when no line closes within the grid.
        ``closed_at_edge`` puts a border under the level round the grid, so a
        line that runs off it closes along its edge; ``near_m`` keeps to the
        lines passing near that point, if any (:func:`largest_closed_ring`).
        """
        low, high = path_m.min(axis=0) - margin_m, path_m.max(axis=0) + margin_m
        spacing_m = max(spacing_m, float(np.max(high - low)) / GRID_CELLS)
        xs = np.arange(low[0], high[0] + spacing_m, spacing_m)
        ys = np.arange(low[1], high[1] + spacing_m, spacing_m)
        grid = np.stack(np.meshgrid(xs, ys), axis=-1).reshape(-1, 2)
        values = self.mean(grid).reshape(len(ys), len(xs))
        if closed_at_edge:  # a border under the level: a line that runs off the grid follows it
            values = np.pad(values, 1, constant_values=level - 1.0)
            xs = np.r_[xs[0] - spacing_m, xs, xs[-1] + spacing_m]
            ys = np.r_[ys[0] - spacing_m, ys, ys[-1] + spacing_m]
        return largest_closed_ring(xs, ys, values, level, near_m=near_m)

    def level_points(
        self, seeds_m: FloatArray, level: float, *, max_shift_m: float, iterations: int = 8
    ) -> tuple[FloatArray, FloatArray, NDArray[np.intp]]:
        """Newton steps from each seed onto ``{mu = level}``.

        ``q <- q - (mu(q) - level) grad mu / abs(grad mu)^2``, each step at most
        0.25 m at the paper's 0.9 m length (and in proportion to it). Returns
        the points (K, 2) [m] that converged within ``max_shift_m`` of their
        seed, each one's standard deviation across the level set,
        ``sqrt(var(q)) / abs(grad mu(q))`` [m], and the indices of their seeds.
        """
        q = seeds_m.copy()
        for _ in range(iterations):
            mean, grad, _ = self.predict(q)
            g2 = np.maximum(np.sum(grad**2, axis=1), 1e-12)
            step = -((mean - level) / g2)[:, None] * grad
            norm = np.hypot(*step.T)
            cap_m = 0.25 * self._scale
            q += step * np.minimum(1.0, cap_m / np.maximum(norm, 1e-12))[:, None]
        mean, grad, var = self.predict(q)
        g = np.hypot(*grad.T)
        ok = (
            (np.hypot(*(q - seeds_m).T) <= max_shift_m)
            & (g >= self.min_gradient_per_m)
            & (np.abs(mean - level) < 0.02)
        )
        return q[ok], np.sqrt(var[ok]) / g[ok], np.flatnonzero(ok)


def level_set_near_path(
    model: LogFieldModel,
    level: float,
    *,
    margin_m: float,
    near_m: tuple[float, float] | None = None,
) -> FloatArray | None:
    """:meth:`LogFieldModel.level_set` round the model's readings, with room to close.

    Within ``margin_m`` of the path the line closes wherever the path went
    round the region outside it. Where it did not (a second look flown
    inside a lobe, not along its edge), the model's mean stays over the
    level to the grid's edge and the line does not close there: then it is
    traced again over ``LEVEL_SET_WIDER`` times the margin, where the
    model's trend brings it down. With ``near_m``, of two lines that close
    (two regions side by side, the path round both), the one that passes
    near it.
    """
    line = model.level_set(level, model.xy, margin_m=margin_m, near_m=near_m)
    if line is None:
        line = model.level_set(level, model.xy, margin_m=LEVEL_SET_WIDER * margin_m, near_m=near_m)
    return line
