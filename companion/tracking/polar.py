"""The paper's boundary tracker (Algorithm 1): a PID on the polar radius.

The vehicle's place is ``x_t = (rho_t, theta_t)`` around a reference point
``O_ref`` inside the region. Each reading ``z(x_t)`` moves the radius by a
PID on the threshold error and the angle by ``delta_theta``; the loop ends
when ``theta`` has swept ``2 pi`` (Theorem 1). Three variants, as in the
paper's Table 1:

- ``deterministic``: ``delta_theta`` fixed at ``delta_theta0``;
- ``adaptive``: ``delta_theta`` from eq. (13);
- ``adaptive_ekf``: eq. (13), with the reading denoised by an EKF.

Where the paper's equations cannot be used as printed we say so next to the
line; ``docs/algorithm.md`` explains each choice.

The tracker is sans-IO: :meth:`PolarTracker.start` gives the first target,
:meth:`PolarTracker.step` takes one :class:`Measurement` and returns a
:class:`TrackerStatus` with the next target. It never reads a clock.

>>> from companion.config import AcquireConfig, TrackerConfig
>>> tracker = PolarTracker(TrackerConfig(), AcquireConfig(), start_m=(2.0, 0.0),
...                        reference_m=(0.0, 0.0))
>>> tracker.start().target.xy_m
(2.0, 0.0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from companion.config import AcquireConfig, EstimatorConfig, TrackerConfig
from companion.estimation import estimate_boundary
from companion.tracking.acquire import ReferenceFinder
from companion.tracking.base import BoundaryEstimate, PartialBoundary
from companion.tracking.ekf import ReadingFilter
from companion.tracking.records import (
    NO_LEVEL_AT_START,
    Measurement,
    PositionTarget,
    TrackerState,
    TrackerStatus,
)
from companion.tracking.verify import Check, loop_checks

__all__ = ["ExploredPoint", "PolarTracker"]

TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class ExploredPoint:
    """One tracking sample: where, what was read, what the filter made of it."""

    t: float
    xy_m: tuple[float, float]
    reading: float
    filtered: float
    rho_m: float
    theta_rad: float  # unwrapped, from theta0
    delta_theta_rad: float


class PolarTracker:
    """Algorithm 1 of the paper, in its three variants (a step-mode :class:`Tracker`).

    Parameters
    ----------
    cfg
        Tracker gains and method.
    acquire
        How to find O_ref when ``reference_m`` is not given.
    start_m
        The start x0 [m]; tracking begins there.
    beta
        The threshold [counts]; None for the paper's beta = z(x0).
    reference_m
        O_ref [m]; None to find it by climbing from the start.
    """

    def __init__(
        self,
        cfg: TrackerConfig,
        acquire: AcquireConfig,
        *,
        start_m: tuple[float, float],
        beta: float | None = None,
        reference_m: tuple[float, float] | None = None,
    ) -> None:
        self.mode: Literal["step", "continuous"] = "step"
        self.cfg = cfg
        self.acquire_cfg = acquire
        self.start_m = start_m
        self.beta = beta
        self.reference_m = reference_m
        self.state = TrackerState.ACQUIRING
        self.samples = 0
        self.explored: list[ExploredPoint] = []
        self.message = ""
        self._finder: ReferenceFinder | None = None
        self._start_reading: Measurement | None = None
        self._filter: ReadingFilter | None = None
        # polar state x_t = (rho_t, theta_t), eq. (8)
        self.rho_m = 0.0
        self.theta_rad = 0.0
        self.theta0_rad = 0.0
        self.delta_theta_rad = cfg.delta_theta0_rad
        self._integral = 0.0
        self._previous_error: float | None = None
        self._last_d_rho_m = 0.0
        self._last_xy_m: tuple[float, float] | None = None
        self._target: PositionTarget | None = None

    # -- protocol ------------------------------------------------------------

    def start(self) -> TrackerStatus:
        """The first target: the start x0, where the threshold is read."""
        self._target = PositionTarget(self.start_m)
        return self._status()

    def step(self, m: Measurement) -> TrackerStatus:
        """Consume one measurement taken at the last target; return what to do next."""
        if self.state.terminal:
            return self._status()
        self.samples += 1
        if self.state is TrackerState.ACQUIRING:
            self._acquire(m)
        else:
            self._track(m)
        if self.state is not TrackerState.CLOSED and self.samples >= self.cfg.max_steps:
            self._finish(TrackerState.BUDGET_EXHAUSTED, f"no loop closure in {self.samples} steps")
        return self._status()

    @property
    def swept_fraction(self) -> float:
        if self.state is TrackerState.ACQUIRING:
            return 0.0
        return min(1.0, (self.theta_rad - self.theta0_rad) / TWO_PI)

    def boundary_points(self) -> NDArray[np.float64]:
        """The explored tracking positions (N, 2) [m], in flight order."""
        return np.array([p.xy_m for p in self.explored], dtype=np.float64).reshape(-1, 2)

    def estimate(self, cfg: EstimatorConfig) -> BoundaryEstimate | None:
        """The estimation phase (section 5.2) on the explored points, once the loop closed."""
        points = self.boundary_points()
        if self.state is not TrackerState.CLOSED or len(points) < 5:
            return None
        return BoundaryEstimate(estimate_boundary(points, self.reference_m, cfg))

    def loop_checks(self, ring_m: NDArray[np.float64]) -> list[Check]:
        """The explored points wind once round the estimate.

        The estimate is fitted to the explored points themselves, so their
        coverage of it is not in question, and they step along the boundary by
        chords, so their path is a little shorter than its perimeter; their
        winding is: a sweep of 2 pi round O_ref that did not go round the
        region leaves a ring it does not wind round.
        """
        checks = loop_checks(
            ring_m,
            loop_m=self.boundary_points(),
            boundary_points_m=self.boundary_points(),
            gap_limit_m=math.inf,
            cover_m=math.inf,
        )
        return [c for c in checks if c.name == "winds_once"]

    def partial_boundary(self) -> PartialBoundary | None:
        """The explored points of a loop that did not close (no band); else None."""
        points = self.boundary_points()
        if self.state is TrackerState.CLOSED or len(points) < 2:
            return None
        return PartialBoundary(points)

    # -- acquisition -----------------------------------------------------------

    def _acquire(self, m: Measurement) -> None:
        if self._start_reading is None:
            self._start_reading = m
            if self.beta is None:
                self.beta = m.value  # the paper: beta = z(x0)
                if self.beta <= 0:
                    self._finish(TrackerState.NO_REGION, NO_LEVEL_AT_START)
                    return
            if self.reference_m is None:
                a = self.acquire_cfg
                self._finder = ReferenceFinder(
                    beta=self.beta,
                    start_m=self.start_m,
                    probe_radius_m=a.probe_radius_m,
                    probes=a.probes,
                    margin=a.margin,
                    max_climb_m=a.max_climb_m,
                    start_value=m.value,
                )
        else:
            assert self._finder is not None
            self._finder.observe(m.xy_m, m.value)
        if self._finder is not None and not self._finder.done:
            self._target = PositionTarget(self._finder.next_probe())
            return
        if self._finder is not None and self._finder.failed:
            self._finish(
                TrackerState.NO_REGION,
                f"no reading above beta={self.beta:g} within "
                f"{self.acquire_cfg.max_climb_m:g} m of the start",
            )
            return
        if self._finder is not None:
            self.reference_m = self._finder.reference_m
        self._begin_tracking()

    def _begin_tracking(self) -> None:
        assert self.reference_m is not None and self._start_reading is not None
        ox, oy = self.reference_m
        sx, sy = self.start_m
        self.rho_m = max(self.cfg.min_radius_m, math.hypot(sx - ox, sy - oy))
        self.theta0_rad = self.theta_rad = math.atan2(sy - oy, sx - ox)
        self.state = TrackerState.TRACKING
        # The start's reading is the first tracking sample: no need to fly back.
        self._track(self._start_reading)

    # -- tracking (Algorithm 1, lines 3-7) -------------------------------------

    def _track(self, m: Measurement) -> None:
        cfg = self.cfg
        assert self.beta is not None and self.reference_m is not None
        z = m.value
        moved_m = 0.0 if self._last_xy_m is None else math.dist(m.xy_m, self._last_xy_m)
        if cfg.method == "adaptive_ekf":
            if self._filter is None:
                e_cfg = cfg.ekf
                self._filter = ReadingFilter(
                    beta=self.beta,
                    first_reading=z,
                    initial_gradient_per_m=e_cfg.initial_gradient_per_m,
                    reading_var_per_count=e_cfg.reading_var_per_count,
                    process_std_per_m=e_cfg.process_std_per_m,
                    gradient_std_per_m=e_cfg.gradient_std_per_m,
                )
            else:
                z = self._filter.step(d_rho_m=self._last_d_rho_m, distance_m=moved_m, reading=z)
        self.explored.append(
            ExploredPoint(
                t=m.t,
                xy_m=m.xy_m,
                reading=m.value,
                filtered=z,
                rho_m=self.rho_m,
                theta_rad=self.theta_rad - self.theta0_rad,
                delta_theta_rad=self.delta_theta_rad,
            )
        )
        self._last_xy_m = m.xy_m

        # eq. (11) reads e = beta - z; with eq. (12)'s rho += k.e that drives the
        # vehicle outward when it is already outside. We use the normalised
        # e = (z - beta) / beta: positive inside, so rho grows, and gains in metres.
        error = (z - self.beta) / self.beta
        self._integral += error
        windup = cfg.max_radial_step_m / cfg.ki_m if cfg.ki_m > 0 else 0.0
        self._integral = min(max(self._integral, -windup), windup)
        derivative = 0.0 if self._previous_error is None else error - self._previous_error
        self._previous_error = error
        # eq. (10): delta_rho = kP e + kI sum(e) + kD de, clamped per step
        d_rho = cfg.kp_m * error + cfg.ki_m * self._integral + cfg.kd_m * derivative
        d_rho = min(max(d_rho, -cfg.max_radial_step_m), cfg.max_radial_step_m)
        rho_next = max(cfg.min_radius_m, self.rho_m + d_rho)

        if cfg.method != "deterministic":
            # eq. (13): delta_theta+ = |delta_theta - e atan(delta_theta^2 / rho+^2)|,
            # with the paper's sign e = (beta - z)/beta: outside the region the
            # step shrinks, inside it grows. The printed gain (1) makes the change
            # ~1e-4 rad per step, so we scale it by adapt_gain and clamp it.
            e_paper = -error
            shrink = e_paper * math.atan(self.delta_theta_rad**2 / rho_next**2)
            d_theta = abs(self.delta_theta_rad - cfg.adapt_gain * shrink)
            # The paper's intent, "a large rho returns a small delta_theta", which
            # the printed eq. (13) does not deliver: cap the arc step rho * delta_theta.
            d_theta = min(d_theta, cfg.max_arc_step_m / rho_next, cfg.delta_theta_max_rad)
            self.delta_theta_rad = max(d_theta, cfg.delta_theta_min_rad)

        self._last_d_rho_m = rho_next - self.rho_m
        self.rho_m = rho_next
        self.theta_rad += self.delta_theta_rad  # eq. (14): theta increases monotonically
        if self.theta_rad - self.theta0_rad >= TWO_PI:
            # Theorem 1: the loop is closed once theta reaches theta0 + 2 pi
            self._finish(TrackerState.CLOSED, "")
            return
        ox, oy = self.reference_m
        self._target = PositionTarget(
            (ox + self.rho_m * math.cos(self.theta_rad), oy + self.rho_m * math.sin(self.theta_rad))
        )

    # -- status ----------------------------------------------------------------

    def _finish(self, state: TrackerState, message: str) -> None:
        self.state = state
        self.message = message
        self._target = None

    def _status(self) -> TrackerStatus:
        return TrackerStatus(
            state=self.state,
            target=self._target,
            beta=self.beta,
            reference_m=self.reference_m,
            swept_fraction=self.swept_fraction,
            delta_theta_rad=self.delta_theta_rad,
            samples=self.samples,
            message=self.message,
        )
