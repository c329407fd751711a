"""The aerial detector: a dose-rate map on the ground read from the vehicle's height.

The ground map ``D(y)`` [uSv/h] is the dose rate at 1 m above ground: a
raster, a uniform level and Gaussian components ``peak * exp(-q/2)`` summed.
A detector at ``x`` and height ``h`` sees each patch of ground at slant
distance ``d = sqrt(h^2 + |x - y|^2)`` through air (uncollided photons)::

    n(x, h) = c / (2 pi E1(mu)) * integral D(y) exp(-mu d) / d^2 dy + b

with ``c`` = ``cps_per_uSv_h`` and ``b`` = ``background_cps``, normalised so
that a uniform plane reads ``c D`` at 1 m (``companion.config.dose``). With
``r dr = d dd`` and ``s = E1(mu d)`` (``ds = -exp(-mu d) / d dd``) the radial
integral is uniform in ``s`` on [0, E1(mu h)]: Gauss-Legendre in ``s`` times
the trapezoid rule in angle integrates the kernel exactly over a plane. The
far tail (the last ``TAIL_FRACTION`` of the kernel's weight, hundreds of
metres out) is taken at the map's value under the detector.

A Gaussian component narrower than the footprint is integrated over its own
Gaussian instead (Gauss-Hermite), where the kernel is smooth: a point-like
source reads right at any height.

>>> from companion.config.dose import DetectorCalibration
>>> flat = GroundMap(uniform_uSv_h=0.1)
>>> det = AerialDetector(flat, DetectorCalibration(1000.0, 0.0))
>>> round(float(det.expected_cps([0.0, 0.0], 1.0)), 6)
100.0
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.signal import fftconvolve
from scipy.special import exp1

from companion.config.dose import MIN_HEIGHT_M, REFERENCE_HEIGHT_M, Calibration
from fakeautopilot.raster import RasterMap

__all__ = ["TAIL_FRACTION", "AerialDetector", "DoseComponent", "GroundMap", "inverse_exp1"]

FloatArray = NDArray[np.float64]

TAIL_FRACTION = 0.02  # of the kernel's weight, beyond the integrated disc: read as the map below
_RADIAL_NODES = 24  # Gauss-Legendre in s = E1(mu d)
_ANGULAR_NODES = 32  # trapezoid in angle, every other ring turned half a step
_HERMITE_NODES = 8  # per narrow axis of a component
_CHUNK = 2048  # points evaluated at once (memory: chunk x nodes x 2 floats)

# E1 on a log grid, for its inverse by interpolation (relative error < 1e-6)
_X = np.logspace(-10, np.log10(80.0), 6000)
_LOG_E1 = np.log(exp1(_X))


def inverse_exp1(s: ArrayLike) -> FloatArray:
    """``x`` with ``E1(x) = s`` for ``s`` > 0 (E1 the exponential integral).

    >>> round(float(inverse_exp1(exp1(0.3))), 6)
    0.3
    """
    log_s = np.log(np.asarray(s, dtype=np.float64))
    return np.exp(np.interp(-log_s, -_LOG_E1, np.log(_X)))


@dataclass(frozen=True)
class DoseComponent:
    """``peak_uSv_h * exp(-0.5 (y - mean)^T cov^-1 (y - mean))`` on the ground."""

    peak_uSv_h: float
    mean_m: FloatArray  # (2,) [m]
    cov_m2: FloatArray  # (2, 2) [m^2]

    def dose(self, xy_m: FloatArray) -> FloatArray:
        """The component's dose rate [uSv/h] at points (..., 2) [m]."""
        d = xy_m - self.mean_m
        q = np.einsum("...i,ij,...j->...", d, np.linalg.inv(self.cov_m2), d)
        return np.asarray(self.peak_uSv_h * np.exp(-0.5 * q), dtype=np.float64)

    def axes(self) -> tuple[FloatArray, FloatArray]:
        """Standard deviations (2,) [m] along the principal axes and those axes (2, 2)."""
        var, vec = np.linalg.eigh(self.cov_m2)
        return np.sqrt(var), vec

    @property
    def sigma_min_m(self) -> float:
        return float(np.sqrt(np.min(np.linalg.eigvalsh(self.cov_m2))))

    @property
    def sigma_max_m(self) -> float:
        return float(np.sqrt(np.max(np.linalg.eigvalsh(self.cov_m2))))


@dataclass
class GroundMap:
    """The dose rate at 1 m above ground [uSv/h]: raster + uniform level + components."""

    raster: RasterMap | None = None
    raster_to_uSv_h: float = 1.0  # the raster's units -> uSv/h
    uniform_uSv_h: float = 0.0
    components: Sequence[DoseComponent] = ()

    def dose(self, xy_m: ArrayLike, skip: Sequence[int] = ()) -> FloatArray:
        """``D`` [uSv/h] at points (..., 2) [m], leaving out the components numbered in ``skip``."""
        xy = np.asarray(xy_m, dtype=np.float64)
        out = np.full(xy.shape[:-1], self.uniform_uSv_h, dtype=np.float64)
        if self.raster is not None:
            out += self.raster_to_uSv_h * self.raster.value(xy)
        for k, c in enumerate(self.components):
            if k not in skip:
                out += c.dose(xy)
        return out

    def feature_m(self) -> float:
        """The smallest length the map varies over [m]: a raster cell or a component's sigma."""
        lengths = [c.sigma_min_m for c in self.components]
        if self.raster is not None:
            lengths.append(self.raster.cell_m)
        return min(lengths) if lengths else float("inf")

    def extent_m(self, sigmas: float = 4.0) -> tuple[float, float, float, float] | None:
        """Box holding the raster and each component to ``sigmas``; None for a uniform map."""
        boxes = []
        if self.raster is not None:
            boxes.append(self.raster.extent_m())
        for c in self.components:
            spread = sigmas * np.sqrt(np.diag(c.cov_m2))
            lo, hi = c.mean_m - spread, c.mean_m + spread
            boxes.append((float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1])))
        if not boxes:
            return None
        b = np.asarray(boxes)
        lo, hi = b.min(axis=0), b.max(axis=0)
        return float(lo[0]), float(hi[1]), float(lo[2]), float(hi[3])


class AerialDetector:
    """Expected count rate [cps] of a detector at ``(x, h)`` over a :class:`GroundMap`.

    Parameters
    ----------
    ground
        The ground map.
    calibration
        ``cps_per_uSv_h``, ``background_cps`` and ``air_attenuation_per_m``
        (``sensor.calibration``).
    dead_time_s
        Non-paralysable dead time ``tau`` [s]: a true rate ``n`` is counted
        at ``n / (1 + n tau)``.
    """

    def __init__(
        self, ground: GroundMap, calibration: Calibration, *, dead_time_s: float = 0.0
    ) -> None:
        self.ground = ground
        self.cps_per_uSv_h = float(calibration.cps_per_uSv_h)
        self.background_cps = float(calibration.background_cps)
        self.mu_per_m = float(calibration.air_attenuation_per_m)
        self.dead_time_s = float(dead_time_s)
        # a uniform plane at 1 m integrates to 2 pi E1(mu): that reads cps_per_uSv_h * D
        self._norm = 1.0 / (2.0 * np.pi * float(exp1(self.mu_per_m * REFERENCE_HEIGHT_M)))
        self._rules: dict[float, tuple[FloatArray, FloatArray, float]] = {}

    # -- the kernel ----------------------------------------------------------

    def kernel(self, r_m: ArrayLike, height_m: float) -> FloatArray:
        """``exp(-mu d) / d^2`` [1/m^2] at ground distance ``r_m`` from below the detector."""
        d2 = np.asarray(r_m, dtype=np.float64) ** 2 + height_m**2
        d = np.sqrt(d2)
        return np.asarray(np.exp(-self.mu_per_m * d) / d2, dtype=np.float64)

    def radius_m(self, height_m: float) -> float:
        """Ground radius [m] holding all but :data:`TAIL_FRACTION` of the kernel's weight."""
        h = max(height_m, MIN_HEIGHT_M)
        s_h = float(exp1(self.mu_per_m * h))
        d_r = float(inverse_exp1(TAIL_FRACTION * s_h)) / self.mu_per_m
        return float(np.sqrt(max(d_r * d_r - h * h, 0.0)))

    def _rule(self, height_m: float) -> tuple[FloatArray, FloatArray, float]:
        """Offsets (K, 2) [m], weights (K,) in ``s`` and the tail's ``s`` for one height."""
        if height_m not in self._rules:
            s_h = float(exp1(self.mu_per_m * height_m))
            s_tail = TAIL_FRACTION * s_h
            t, w = np.polynomial.legendre.leggauss(_RADIAL_NODES)
            s = s_tail + 0.5 * (t + 1.0) * (s_h - s_tail)
            w_s = 0.5 * w * (s_h - s_tail)
            d = inverse_exp1(s) / self.mu_per_m
            r = np.sqrt(np.maximum(d * d - height_m**2, 0.0))
            k = np.arange(_RADIAL_NODES)[:, None]
            turn = np.arange(_ANGULAR_NODES)[None, :] + 0.5 * (k % 2)
            phi = 2.0 * np.pi * turn / _ANGULAR_NODES
            offsets = np.stack([r[:, None] * np.cos(phi), r[:, None] * np.sin(phi)], axis=-1)
            weights = np.repeat(w_s, _ANGULAR_NODES) * (2.0 * np.pi / _ANGULAR_NODES)
            if len(self._rules) > 256:
                self._rules.clear()
            self._rules[height_m] = (offsets.reshape(-1, 2), weights, s_tail)
        return self._rules[height_m]

    def _narrow(self, height_m: float) -> list[int]:
        """Components narrower than the footprint on both axes (sigma <= h / 2)."""
        return [k for k, c in enumerate(self.ground.components) if c.sigma_max_m <= 0.5 * height_m]

    # -- the reading ---------------------------------------------------------

    def true_cps(self, xy_m: ArrayLike, height_m: float) -> FloatArray:
        """The rate ``n`` [cps] photons arrive at (before dead time), at points (..., 2)."""
        h = max(float(height_m), MIN_HEIGHT_M)
        xy = np.asarray(xy_m, dtype=np.float64)
        flat = xy.reshape(-1, 2)
        out = np.empty(len(flat))
        narrow = self._narrow(h)
        offsets, weights, s_tail = self._rule(h)
        for a in range(0, len(flat), _CHUNK):
            p = flat[a : a + _CHUNK]
            nodes = p[:, None, :] + offsets[None, :, :]
            smooth = self.ground.dose(nodes, skip=narrow) @ weights
            smooth += 2.0 * np.pi * s_tail * self.ground.dose(p, skip=narrow)  # the far tail
            for k in narrow:
                smooth += self._component_integral(self.ground.components[k], p, h)
            out[a : a + _CHUNK] = smooth
        n = self.cps_per_uSv_h * self._norm * out + self.background_cps
        return n.reshape(xy.shape[:-1])

    def expected_cps(self, xy_m: ArrayLike, height_m: float) -> FloatArray:
        """Mean reading [cps] at points (..., 2) and height [m], dead time included."""
        n = self.true_cps(xy_m, height_m)
        return np.asarray(n / (1.0 + n * self.dead_time_s), dtype=np.float64)

    def _component_integral(self, c: DoseComponent, p: FloatArray, h: float) -> FloatArray:
        """``integral peak exp(-q/2) K(p - y) dy`` for a narrow component, by Gauss-Hermite."""
        z, w = np.polynomial.hermite_e.hermegauss(_HERMITE_NODES)  # weight exp(-z^2/2)
        sig, vec = c.axes()
        zz = np.stack(np.meshgrid(z, z, indexing="ij"), axis=-1).reshape(-1, 2)
        ww = np.outer(w, w).ravel()  # sums to 2 pi
        ys = c.mean_m + (zz * sig) @ vec.T  # (M, 2)
        r = np.hypot(*(p[:, None, :] - ys[None, :, :]).transpose(2, 0, 1))
        # peak * integral exp(-q/2) f dy = peak * sig1 sig2 * sum w_m f(y_m)
        return np.asarray(c.peak_uSv_h * sig[0] * sig[1] * (self.kernel(r, h) @ ww))

    def counts_cps(self, mean_cps: float, period_s: float, rng: np.random.Generator) -> float:
        """One reading [cps]: Poisson counts over ``period_s`` at ``mean_cps``, over the period."""
        return float(rng.poisson(max(mean_cps, 0.0) * period_s)) / period_s

    # -- the reading on a grid (ground truth at flight height) ---------------

    def blurred_grid(self, xs: FloatArray, ys: FloatArray, height_m: float) -> FloatArray:
        """:meth:`expected_cps` on the regular grid ``xs`` (nx,) x ``ys`` (ny,), by FFT.

        The ground map is sampled on the same spacing with a margin of
        :meth:`radius_m` and convolved with the kernel sampled there,
        rescaled to the kernel's exact weight on the disc; the far tail and
        the narrow components are added as :meth:`true_cps` does.
        """
        h = max(float(height_m), MIN_HEIGHT_M)
        step = float(xs[1] - xs[0])
        radius = self.radius_m(h)
        pad = int(np.ceil(radius / step))
        narrow = self._narrow(h)
        px = xs[0] + step * np.arange(-pad, len(xs) + pad)
        py = ys[0] + step * np.arange(-pad, len(ys) + pad)
        ground = self.ground.dose(np.stack(np.meshgrid(px, py), axis=-1), skip=narrow)
        k = step * np.arange(-pad, pad + 1)
        kr = np.hypot(*np.meshgrid(k, k))
        kern = np.where(kr <= radius, self.kernel(kr, h), 0.0)
        s_h = float(exp1(self.mu_per_m * h))
        s_tail = TAIL_FRACTION * s_h
        kern *= 2.0 * np.pi * (s_h - s_tail) / (kern.sum() * step * step)  # exact disc weight
        blurred = fftconvolve(ground, kern, mode="valid") * step * step
        inner = ground[pad : pad + len(ys), pad : pad + len(xs)]
        total = blurred + 2.0 * np.pi * s_tail * inner
        if narrow:
            grid = np.stack(np.meshgrid(xs, ys), axis=-1).reshape(-1, 2)
            extra = np.zeros(len(grid))
            for a in range(0, len(grid), _CHUNK):
                for j in narrow:
                    c = self.ground.components[j]
                    extra[a : a + _CHUNK] += self._component_integral(c, grid[a : a + _CHUNK], h)
            total = total + extra.reshape(total.shape)
        n = self.cps_per_uSv_h * self._norm * total + self.background_cps
        return np.asarray(n / (1.0 + n * self.dead_time_s), dtype=np.float64)
