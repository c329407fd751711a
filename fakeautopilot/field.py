"""Radiation field emulator: the paper's Gaussian-mixture sensor model (section 5).

The field is a mixture of bivariate Gaussians, eq. (19), scaled to ``N``
particles. A sensor at ``x`` with sensing radius ``r`` reads the number of
particles inside the disk ``D(x, r)``; its *expected* reading is

    E[z(x)] = N * sum_i pi_i * integral_{D(x, r)} N(y; mu_i, Sigma_i) dy + b * pi r^2

with ``b`` the uniform background density [1/m^2]. The integral is computed
by polar Gauss-Legendre quadrature on the disk, accurate to far better than
0.1 %: with 5 x 10 nodes the relative error is below 1e-5 even where a
component is as narrow as the sensing radius (measured against a 24 x 48 rule).

Three noise models give one reading:

- ``particles``: ``N`` points drawn once from the mixture (seeded); a reading
  counts those inside the disk (a k-d tree query), plus a Poisson draw of the
  background. This is the paper's model, and the same place always reads the
  same particle count.
- ``poisson``: a fresh Poisson draw around the expectation.
- ``gaussian``: the expectation plus N(0, std), the paper's ``w_t`` of eq. (4).

The ground truth is the closed level set ``{E[z] = beta}`` around an interior
point, traced on a fine grid by contourpy.

>>> from companion.config import FieldConfig
>>> field = RadiationField.from_config(FieldConfig())
>>> round(float(field.expected([1.5, 2.0])), 1)
560.1
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import contourpy
import numpy as np
from matplotlib.path import Path as PolygonPath
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from companion.config import FieldConfig

__all__ = ["GaussianComponent", "RadiationField", "polygon_area"]

FloatArray = NDArray[np.float64]

# Quadrature on the unit disk: Gauss-Legendre in r (with the r dr Jacobian),
# the trapezoid rule in angle (spectrally accurate for periodic integrands).
_RADIAL_NODES = 5
_ANGULAR_NODES = 10
GRID_SPACING_M = 0.03  # the ground truth's finest grid [m] ...
GRID_CELLS_ACROSS = 800  # ... or this many cells across the field's span, if coarser


def _unit_disk_rule() -> tuple[FloatArray, FloatArray]:
    """Nodes (K, 2) and weights (K,) that integrate over the unit disk."""
    t, w = np.polynomial.legendre.leggauss(_RADIAL_NODES)
    r = 0.5 * (t + 1.0)  # [0, 1]
    w_r = 0.5 * w * r  # includes the Jacobian r
    phi = 2.0 * np.pi * np.arange(_ANGULAR_NODES) / _ANGULAR_NODES
    w_phi = 2.0 * np.pi / _ANGULAR_NODES
    rr, pp = np.meshgrid(r, phi, indexing="ij")
    nodes = np.stack([(rr * np.cos(pp)).ravel(), (rr * np.sin(pp)).ravel()], axis=1)
    weights = (np.repeat(w_r, _ANGULAR_NODES) * w_phi).astype(np.float64)
    return nodes, weights


_DISK_NODES, _DISK_WEIGHTS = _unit_disk_rule()


@dataclass(frozen=True)
class GaussianComponent:
    """One mixture component with its normalised weight ``pi_i`` in [0, 1]."""

    weight: float
    mean_m: FloatArray  # (2,) [m]
    cov_m2: FloatArray  # (2, 2) [m^2]

    def density(self, xy_m: FloatArray) -> FloatArray:
        """Probability density [1/m^2] at points ``xy_m`` of shape (..., 2)."""
        d = xy_m - self.mean_m
        inv = np.linalg.inv(self.cov_m2)
        mahalanobis = np.einsum("...i,ij,...j->...", d, inv, d)
        norm = 1.0 / (2.0 * np.pi * np.sqrt(np.linalg.det(self.cov_m2)))
        return np.asarray(norm * np.exp(-0.5 * mahalanobis), dtype=np.float64)


class RadiationField:
    """A Gaussian-mixture radiation field read by a disk-shaped sensor.

    Parameters
    ----------
    components
        The mixture, weights normalised to sum to 1.
    particles
        ``N``, the number of particles the mixture stands for.
    sensing_radius_m
        Radius ``r`` of the sensor's disk [m].
    background_per_m2
        Uniform background density ``b`` [1/m^2].
    noise, noise_std
        ``particles``, ``poisson`` or ``gaussian`` (with ``noise_std`` counts).
    seed
        Seed of the particle draw.
    """

    def __init__(
        self,
        components: Sequence[GaussianComponent],
        *,
        particles: int,
        sensing_radius_m: float,
        background_per_m2: float = 0.0,
        noise: str = "particles",
        noise_std: float = 0.0,
        seed: int = 0,
    ) -> None:
        if not components:
            raise ValueError("a field needs at least one component")
        total = sum(c.weight for c in components)
        self.components = tuple(
            GaussianComponent(c.weight / total, c.mean_m, c.cov_m2) for c in components
        )
        self.particles = particles
        self.sensing_radius_m = sensing_radius_m
        self.background_per_m2 = background_per_m2
        self.noise = noise
        self.noise_std = noise_std
        self.seed = seed
        self._tree: cKDTree | None = None
        self._grids: dict[float, tuple[FloatArray, FloatArray, FloatArray]] = {}
        if noise == "particles":
            self._tree = cKDTree(self._draw_particles(np.random.default_rng(seed)))

    @classmethod
    def from_config(cls, cfg: FieldConfig, *, seed: int | None = None) -> RadiationField:
        """Build the field of a mission file's ``sim.field`` (``seed`` overrides its seed)."""
        components = [
            GaussianComponent(
                c.weight, np.asarray(c.mean_m, dtype=float), np.asarray(c.cov_m2, dtype=float)
            )
            for c in cfg.components
        ]
        return cls(
            components,
            particles=cfg.particles,
            sensing_radius_m=cfg.sensing_radius_m,
            background_per_m2=cfg.background_per_m2,
            noise=cfg.noise.kind,
            noise_std=cfg.noise.std,
            seed=cfg.seed if seed is None else seed,
        )

    # -- the model ---------------------------------------------------------

    def _draw_particles(self, rng: np.random.Generator) -> FloatArray:
        counts = rng.multinomial(self.particles, [c.weight for c in self.components])
        parts = [
            rng.multivariate_normal(c.mean_m, c.cov_m2, size=n)
            for c, n in zip(self.components, counts, strict=True)
        ]
        return np.concatenate(parts, axis=0)

    def density(self, xy_m: ArrayLike) -> FloatArray:
        """Mixture density [1/m^2] at points of shape (..., 2)."""
        xy = np.asarray(xy_m, dtype=np.float64)
        return np.asarray(sum(c.weight * c.density(xy) for c in self.components))

    def expected(self, xy_m: ArrayLike) -> FloatArray:
        """Noise-free reading [counts] at points of shape (..., 2).

        ``N`` times the mixture's mass in the sensing disk plus background.
        """
        xy = np.asarray(xy_m, dtype=np.float64)
        r = self.sensing_radius_m
        nodes = xy[..., None, :] + r * _DISK_NODES  # (..., K, 2)
        mass = np.tensordot(self.density(nodes), _DISK_WEIGHTS, axes=([-1], [0])) * r * r
        return np.asarray(
            self.particles * mass + self.background_per_m2 * np.pi * r * r, dtype=np.float64
        )

    def reading(self, xy_m: ArrayLike, rng: np.random.Generator) -> float:
        """One sensor reading [counts] at ``xy_m`` (2,), drawn with ``rng``."""
        xy = np.asarray(xy_m, dtype=np.float64)
        background = self.background_per_m2 * np.pi * self.sensing_radius_m**2
        if self._tree is not None:
            count = self._tree.query_ball_point(xy, self.sensing_radius_m, return_length=True)
            extra = rng.poisson(background) if background > 0 else 0
            return float(count + extra)
        mean = float(self.expected(xy))
        if self.noise == "poisson":
            return float(rng.poisson(mean))
        return mean + float(rng.normal(0.0, self.noise_std))

    # -- geometry ----------------------------------------------------------

    def extent_m(self, sigmas: float = 4.0) -> tuple[float, float, float, float]:
        """Box (x_min, x_max, y_min, y_max) [m] holding the mixture to ``sigmas``."""
        lows, highs = [], []
        for c in self.components:
            spread = sigmas * np.sqrt(np.diag(c.cov_m2)) + self.sensing_radius_m
            lows.append(c.mean_m - spread)
            highs.append(c.mean_m + spread)
        low, high = np.min(lows, axis=0), np.max(highs, axis=0)
        return float(low[0]), float(high[0]), float(low[1]), float(high[1])

    def grid_spacing_m(self) -> float:
        """The ground truth's grid spacing [m]: 3 cm, or 1/800 of the field's span if coarser.

        3 cm is the paper's scenes' (a few metres across, 1 % of their
        boundaries' radius); a field tens of metres across gets the same
        number of cells, not the same spacing (a hotspot 40 m across at 3 cm
        took minutes and gigabytes, at 10 cm a second).
        """
        x0, x1, y0, y1 = self.extent_m()
        return max(GRID_SPACING_M, max(x1 - x0, y1 - y0) / GRID_CELLS_ACROSS)

    def grid(self, spacing_m: float | None = None) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Expected reading on a regular grid: x (nx,), y (ny,), z (ny, nx).

        ``spacing_m`` defaults to :meth:`grid_spacing_m`. Computed once per
        spacing and kept: every ground truth of this field (one per
        threshold) reuses it.
        """
        if spacing_m is None:
            spacing_m = self.grid_spacing_m()
        if spacing_m not in self._grids:
            x0, x1, y0, y1 = self.extent_m()
            xs = np.arange(x0, x1 + spacing_m, spacing_m)
            ys = np.arange(y0, y1 + spacing_m, spacing_m)
            xx, yy = np.meshgrid(xs, ys)
            z = self.expected(np.stack([xx, yy], axis=-1))
            self._grids[spacing_m] = (xs, ys, z)
        return self._grids[spacing_m]

    def peak_m(self) -> FloatArray:
        """Position (2,) [m] of the highest expected reading, to grid precision."""
        xs, ys, z = self.grid()
        iy, ix = np.unravel_index(int(np.argmax(z)), z.shape)
        return np.array([xs[ix], ys[iy]])

    def closed_contours(self, beta: float, spacing_m: float | None = None) -> list[FloatArray]:
        """Every closed level-set ring ``{E[z] = beta}`` (M, 2) [m], counter-clockwise."""
        xs, ys, z = self.grid(spacing_m)
        rings = []
        for raw in contourpy.contour_generator(xs, ys, z).lines(beta):
            line = np.asarray(raw, dtype=np.float64)
            if len(line) >= 4 and np.allclose(line[0], line[-1]):
                rings.append(line if polygon_area(line) > 0 else line[::-1].copy())
        return rings

    def truth_boundary(
        self,
        beta: float,
        interior_m: ArrayLike | None = None,
        *,
        near_m: ArrayLike | None = None,
        spacing_m: float | None = None,
    ) -> FloatArray:
        """The closed level set ``{E[z] = beta}`` that holds ``interior_m``.

        Of all closed contours at ``beta`` that enclose the interior point it
        is the smallest: the outer boundary of the region above ``beta`` that
        holds the point. With ``near_m`` instead, it is the contour that
        passes closest to that point (a start on the boundary). With neither,
        the interior point is the field's peak.

        Returns an (M, 2) ring [m], first point repeated last, counter-clockwise.

        Raises
        ------
        ValueError
            If no closed contour at ``beta`` qualifies.
        """
        rings = self.closed_contours(beta, spacing_m)
        if near_m is not None:
            point = np.asarray(near_m, dtype=float)
            if rings:
                return min(rings, key=lambda r: float(np.min(np.hypot(*(r - point).T))))
        else:
            point = self.peak_m() if interior_m is None else np.asarray(interior_m, dtype=float)
            holding = [
                r
                for r in rings
                if PolygonPath(r).contains_point((float(point[0]), float(point[1])))
            ]
            if holding:
                return min(holding, key=polygon_area)
        raise ValueError(
            f"no closed contour at beta={beta:g} around ({point[0]:.2f}, {point[1]:.2f})"
        )


def polygon_area(ring: FloatArray) -> float:
    """Signed area [m^2] of a polyline ring by the shoelace formula (> 0 counter-clockwise)."""
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))
