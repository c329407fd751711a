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

A raster map (``sim.field.raster``, :mod:`fakeautopilot.raster`) adds its
value at ``x`` to the expected reading (the map read as counts of this
sensor); with no components the field is the map alone. The aerial detector
(``sim.detector.model: aerial``) is :class:`AerialField`;
:func:`build_field` builds whichever a mission says.

>>> from companion.config import FieldConfig
>>> field = RadiationField.from_config(FieldConfig())
>>> round(float(field.expected([1.5, 2.0])), 1)
560.1
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from companion.config import FieldConfig, Origin
from companion.config.dose import MIN_HEIGHT_M, to_uSv_h
from fakeautopilot.detector import AerialDetector, DoseComponent, GroundMap
from fakeautopilot.raster import RasterMap
from fakeautopilot.truth import (
    FieldTooLargeError,
    check_cells,
    closed_contours,
    grid_peak_m,
    pick_ring,
    polygon_area,
    windowed_boundary,
)

__all__ = [
    "AerialField",
    "FieldTooLargeError",
    "GaussianComponent",
    "RadiationField",
    "build_field",
    "polygon_area",
]

FloatArray = NDArray[np.float64]

# Quadrature on the unit disk: Gauss-Legendre in r (with the r dr Jacobian),
# the trapezoid rule in angle (spectrally accurate for periodic integrands).
_RADIAL_NODES = 5
_ANGULAR_NODES = 10
GRID_SPACING_M = 0.03  # the ground truth's finest grid [m] ...
GRID_CELLS_ACROSS = 800  # ... or this many cells across the field's span, if coarser
GRID_CHUNK_POINTS = 20000  # the grid is computed this many points at a time (50 nodes each)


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
        raster: RasterMap | None = None,
    ) -> None:
        if not components and raster is None:
            raise ValueError("a field needs at least one component")
        total = sum(c.weight for c in components)
        self.components = tuple(
            GaussianComponent(c.weight / total, c.mean_m, c.cov_m2) for c in components
        )
        self.raster = raster
        self.particles = particles
        self.sensing_radius_m = sensing_radius_m
        self.background_per_m2 = background_per_m2
        self.noise = noise
        self.noise_std = noise_std
        self.seed = seed
        self._tree: cKDTree | None = None
        self._grids: dict[float, tuple[FloatArray, FloatArray, FloatArray]] = {}
        if noise == "particles" and self.components:
            self._tree = cKDTree(self._draw_particles(np.random.default_rng(seed)))

    @classmethod
    def from_config(
        cls, cfg: FieldConfig, *, seed: int | None = None, origin: Origin | None = None
    ) -> RadiationField:
        """Build the field of a mission file's ``sim.field`` (``seed`` overrides its seed).

        ``origin`` places a GeoTIFF raster with a CRS (the mission's ``origin``).
        """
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
            raster=_raster(cfg, origin),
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
        if not self.components:
            return np.zeros(xy.shape[:-1])
        return np.asarray(sum(c.weight * c.density(xy) for c in self.components))

    def expected(self, xy_m: ArrayLike) -> FloatArray:
        """Noise-free reading [counts] at points of shape (..., 2).

        ``N`` times the mixture's mass in the sensing disk plus background.
        """
        xy = np.asarray(xy_m, dtype=np.float64)
        r = self.sensing_radius_m
        nodes = xy[..., None, :] + r * _DISK_NODES  # (..., K, 2)
        mass = np.tensordot(self.density(nodes), _DISK_WEIGHTS, axes=([-1], [0])) * r * r
        out = np.asarray(
            self.particles * mass + self.background_per_m2 * np.pi * r * r, dtype=np.float64
        )
        if self.raster is not None:
            out = out + self.raster.value(xy)
        return out

    def reading(self, xy_m: ArrayLike, rng: np.random.Generator) -> float:
        """One sensor reading [counts] at ``xy_m`` (2,), drawn with ``rng``."""
        xy = np.asarray(xy_m, dtype=np.float64)
        background = self.background_per_m2 * np.pi * self.sensing_radius_m**2
        if self.raster is not None:
            background += float(self.raster.value(xy))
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
        if self.raster is not None:
            x0, x1, y0, y1 = self.raster.extent_m()
            lows.append(np.array([x0, y0]))
            highs.append(np.array([x1, y1]))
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
            check_cells(len(xs), len(ys), spacing_m, "sim.field")
            z = np.empty((len(ys), len(xs)))
            rows = max(1, GRID_CHUNK_POINTS // len(xs))  # the quadrature's nodes, bounded
            for i in range(0, len(ys), rows):
                xx, yy = np.meshgrid(xs, ys[i : i + rows])
                z[i : i + rows] = self.expected(np.stack([xx, yy], axis=-1))
            self._grids[spacing_m] = (xs, ys, z)
        return self._grids[spacing_m]

    def peak_m(self) -> FloatArray:
        """Position (2,) [m] of the highest expected reading, to grid precision."""
        return grid_peak_m(*self.grid())

    def closed_contours(self, beta: float, spacing_m: float | None = None) -> list[FloatArray]:
        """Every closed level-set ring ``{E[z] = beta}`` (M, 2) [m], counter-clockwise."""
        xs, ys, z = self.grid(spacing_m)
        return closed_contours(xs, ys, z, beta)[0]

    def covers(self, box_m: tuple[float, float, float, float]) -> bool:
        """Whether the field is defined over the box (x_min, x_max, y_min, y_max) [m].

        Always, but for a raster map over its cells: outside it reads its edge.
        """
        return self.raster is None or self.raster.covers(box_m)

    def ground_boundary(
        self,
        value: float,
        interior_m: ArrayLike | None = None,
        *,
        near_m: ArrayLike | None = None,
        spacing_m: float | None = None,
    ) -> FloatArray:
        """The disk sensor's ground truth is its reading's: :meth:`truth_boundary`."""
        return self.truth_boundary(value, interior_m, near_m=near_m, spacing_m=spacing_m)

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
        else:
            point = self.peak_m() if interior_m is None else np.asarray(interior_m, dtype=float)
        ring = pick_ring(rings, point, near=near_m is not None)
        if ring is not None:
            return ring
        raise ValueError(
            f"no closed contour at beta={beta:g} around ({point[0]:.2f}, {point[1]:.2f})"
        )


def _raster(cfg: FieldConfig, origin: Origin | None) -> RasterMap | None:
    return None if cfg.raster is None else RasterMap.from_config(cfg.raster, origin)


class _SimMission(Protocol):
    """What :func:`build_field` reads of a mission (``SimMissionFile`` or ``MissionFile``)."""

    @property
    def origin(self) -> Origin: ...
    @property
    def sensor(self) -> Any: ...
    @property
    def sim(self) -> Any: ...


def build_field(
    mission: _SimMission, *, altitude_m: float | None = None, seed: int | None = None
) -> RadiationField | AerialField:
    """The simulated field of a mission: its ``sim.field`` read by its ``sim.detector``.

    ``altitude_m`` is the flight height the aerial field's ground truth and
    its height-less readings are at (the mission's ``mission.altitude_m``);
    without it, 30 m.
    """
    cfg = mission.sim.field
    if mission.sim.detector.model == "disk":
        return RadiationField.from_config(cfg, seed=seed, origin=mission.origin)
    calibration = mission.sensor.calibration
    if calibration is None:
        raise ValueError("sensor.calibration: the aerial detector needs the sensor's calibration")
    to_u = to_uSv_h(1.0, cfg.map_units)
    ground = GroundMap(
        raster=_raster(cfg, mission.origin),
        raster_to_uSv_h=to_u,
        uniform_uSv_h=cfg.uniform_level * to_u,
        components=[
            DoseComponent(
                float(c.peak) * to_u,
                np.asarray(c.mean_m, dtype=float),
                np.asarray(c.cov_m2, dtype=float),
            )
            for c in cfg.components
        ],
    )
    detector = AerialDetector(ground, calibration, dead_time_s=mission.sim.detector.dead_time_s)
    return AerialField(
        detector,
        height_m=DEFAULT_ALTITUDE_M if altitude_m is None else altitude_m,
        integrate=mission.sim.detector.integrate,
        truth_spacing_m=cfg.truth_spacing_m,
        seed=cfg.seed if seed is None else seed,
    )


DEFAULT_ALTITUDE_M = 30.0  # an aerial field's flight height when none is given [m]
DEFAULT_PERIOD_S = 1.0  # a reading's counting time when none is given [s]


class AerialField:
    """A dose-rate map on the ground read by an :class:`AerialDetector` from the air.

    The same surface as :class:`RadiationField` (``expected``, ``reading``,
    ``grid``, ``truth_boundary``, ``peak_m``, ``extent_m``, ``covers``), in
    counts per second at the flight height ``height_m``, plus the ground
    map's own isoline (:meth:`ground_boundary`) and what the sensor needs to
    integrate a reading over its period (:meth:`rate_cps`, :meth:`counts_cps`).

    Parameters
    ----------
    detector
        The detector and its ground map.
    height_m
        The flight height [m] of the ground truth at flight height and of
        readings that give no height.
    integrate
        The sensor averages the rate over a reading's period (else: the rate at its end).
    truth_spacing_m
        The truth grids' spacing [m]; None: from the field's scale.
    seed
        Seed of nothing yet (the counts are drawn with the sensor's generator); kept for
        the mission's ``sim.field.seed``.
    """

    def __init__(
        self,
        detector: AerialDetector,
        *,
        height_m: float = DEFAULT_ALTITUDE_M,
        integrate: bool = True,
        truth_spacing_m: float | None = None,
        seed: int = 0,
    ) -> None:
        self.detector = detector
        self.ground = detector.ground
        self.height_m = max(float(height_m), MIN_HEIGHT_M)
        self.integrate = integrate
        self.truth_spacing_m = truth_spacing_m
        self.seed = seed
        self._grids: dict[tuple[float, float], tuple[FloatArray, FloatArray, FloatArray]] = {}

    # -- readings ----------------------------------------------------------

    def expected(self, xy_m: ArrayLike, height_m: float | None = None) -> FloatArray:
        """Mean reading [cps] at points (..., 2) from ``height_m`` (default: the flight height)."""
        return self.detector.expected_cps(xy_m, self.height_m if height_m is None else height_m)

    def rate_cps(self, xy_m: ArrayLike, height_m: float | None = None) -> float:
        """The mean count rate [cps] at one point (2,): what a reading integrates."""
        return float(self.expected(np.asarray(xy_m, dtype=np.float64), height_m))

    def counts_cps(self, mean_cps: float, period_s: float, rng: np.random.Generator) -> float:
        """One reading [cps]: Poisson counts over ``period_s`` at ``mean_cps``."""
        return self.detector.counts_cps(mean_cps, period_s, rng)

    def reading(
        self,
        xy_m: ArrayLike,
        rng: np.random.Generator,
        height_m: float | None = None,
        period_s: float = DEFAULT_PERIOD_S,
    ) -> float:
        """One reading [cps] held still at ``xy_m`` for ``period_s`` (no motion in it)."""
        return self.counts_cps(self.rate_cps(xy_m, height_m), period_s, rng)

    def ground_dose(self, xy_m: ArrayLike) -> FloatArray:
        """The ground map [uSv/h] at points (..., 2): the dose rate 1 m above ground."""
        return self.ground.dose(xy_m)

    # -- geometry ----------------------------------------------------------

    def extent_m(self, sigmas: float = 4.0) -> tuple[float, float, float, float]:
        """Box [m] holding the ground map (raster, components to ``sigmas``) and a footprint."""
        box = self.ground.extent_m(sigmas)
        pad = self.detector.radius_m(self.height_m) * 0.25
        if box is None:
            return (-pad, pad, -pad, pad)
        return (box[0] - pad, box[1] + pad, box[2] - pad, box[3] + pad)

    def covers(self, box_m: tuple[float, float, float, float]) -> bool:
        """Whether the ground map is defined over the box: inside the raster's cells, if any."""
        return self.ground.raster is None or self.ground.raster.covers(box_m)

    def ground_spacing_m(self) -> float:
        """The ground isoline's grid [m]: a raster's cells, a quarter of the narrowest sigma."""
        if self.truth_spacing_m is not None:
            return self.truth_spacing_m
        raster = self.ground.raster
        sigmas = [c.sigma_min_m / 4.0 for c in self.ground.components]
        cells = [raster.cell_m] if raster is not None else []
        return min(sigmas + cells) if sigmas + cells else self.height_m / 4.0

    def grid_spacing_m(self, height_m: float | None = None) -> float:
        """The reading's grid at height [m]: a quarter of the height or of the wide features."""
        if self.truth_spacing_m is not None:
            return self.truth_spacing_m
        h = self.height_m if height_m is None else max(height_m, MIN_HEIGHT_M)
        wide = [c.sigma_min_m / 4.0 for c in self.ground.components if c.sigma_max_m > 0.5 * h]
        if self.ground.raster is not None:
            wide.append(self.ground.raster.cell_m / 4.0)
        return min([h / 4.0, *wide])

    def _blurred(self, xs: FloatArray, ys: FloatArray, height_m: float) -> FloatArray:
        step = float(xs[1] - xs[0])
        pad = 2 * math.ceil(self.detector.radius_m(height_m) / step)
        check_cells(len(xs) + pad, len(ys) + pad, step, "sim.field")
        return self.detector.blurred_grid(xs, ys, height_m)

    def grid(self, spacing_m: float | None = None) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Expected reading [cps] at the flight height on a grid over :meth:`extent_m`.

        Computed (by FFT) at :meth:`grid_spacing_m` or coarser, never over the
        grid cap, then sampled at ``spacing_m``; cached per spacing.
        """
        fine = self.grid_spacing_m()
        x0, x1, y0, y1 = self.extent_m()
        span = max(x1 - x0, y1 - y0)
        step = max(fine, span / 1500.0)  # a picture and a peak, not a truth
        if spacing_m is not None:
            step = max(step, min(spacing_m, span / 4.0))
        key = (step, self.height_m)
        if key not in self._grids:
            xs = np.arange(x0, x1 + step, step)
            ys = np.arange(y0, y1 + step, step)
            self._grids[key] = (xs, ys, self._blurred(xs, ys, self.height_m))
        return self._grids[key]

    def peak_m(self) -> FloatArray:
        """Position (2,) [m] of the highest expected reading at flight height, to grid precision."""
        return grid_peak_m(*self.grid())

    def closed_contours(self, beta: float, spacing_m: float | None = None) -> list[FloatArray]:
        """Every closed ring of the expected reading at ``beta`` [cps] on :meth:`grid`."""
        xs, ys, z = self.grid(spacing_m)
        return closed_contours(xs, ys, z, beta)[0]

    def truth_boundary(
        self,
        beta: float,
        interior_m: ArrayLike | None = None,
        *,
        near_m: ArrayLike | None = None,
        spacing_m: float | None = None,
        height_m: float | None = None,
    ) -> FloatArray:
        """The closed isoline of the expected reading at ``beta`` [cps], at flight height.

        What the detector can see at ``height_m`` (default the flight height):
        the ground map blurred by the footprint. Chosen as
        :meth:`RadiationField.truth_boundary` chooses; its grid is a window
        round the point (:func:`fakeautopilot.truth.windowed_boundary`).
        """
        h = self.height_m if height_m is None else max(height_m, MIN_HEIGHT_M)
        point = self._point(interior_m, near_m)
        return windowed_boundary(
            lambda xs, ys: self._blurred(xs, ys, h),
            beta,
            interior_m=None if near_m is not None else point,
            near_m=near_m,
            spacing_m=spacing_m or self.grid_spacing_m(h),
            extent_m=self.extent_m(),
            key="sim.field",
        )

    def ground_boundary(
        self,
        value: float,
        interior_m: ArrayLike | None = None,
        *,
        near_m: ArrayLike | None = None,
        spacing_m: float | None = None,
        units: str = "uSv/h",
    ) -> FloatArray:
        """The ground map's own closed isoline at ``value`` [``units``], as contourpy draws it.

        The truth of a dose-rate threshold. On a raster alone, the grid is the
        raster's own cells (marching squares on the map itself).
        """
        level = to_uSv_h(value, units)
        point = self._point(interior_m, near_m)
        raster = self.ground.raster
        if raster is not None and not self.ground.components and spacing_m is None:
            z = self.ground.dose(np.stack(np.meshgrid(raster.xs_m, raster.ys_m), axis=-1))
            rings, _ = closed_contours(raster.xs_m, raster.ys_m, z, level)
            ring = pick_ring(rings, point, near=near_m is not None)
            if ring is None:
                raise ValueError(
                    f"no closed contour at {value:g} {units} around "
                    f"({point[0]:.2f}, {point[1]:.2f})"
                )
            return ring
        return windowed_boundary(
            lambda xs, ys: self.ground.dose(np.stack(np.meshgrid(xs, ys), axis=-1)),
            level,
            interior_m=None if near_m is not None else point,
            near_m=near_m,
            spacing_m=spacing_m or self.ground_spacing_m(),
            extent_m=self.extent_m(),
            key="sim.field",
        )

    def _point(self, interior_m: ArrayLike | None, near_m: ArrayLike | None) -> FloatArray:
        if near_m is not None:
            return np.asarray(near_m, dtype=np.float64)
        if interior_m is not None:
            return np.asarray(interior_m, dtype=np.float64)
        return self.peak_m()
