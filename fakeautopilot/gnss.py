"""The error of the autopilot's horizontal position: what GNSS leaves in its estimate.

An autopilot controls the position it estimates, so a vehicle is where its
estimate says less that estimate's error. Over a survey of minutes the
error of an uncorrected or RTK receiver is a slowly wandering offset, not
noise from fix to fix; each axis is a first-order Gauss-Markov process:

    e(t + dt) = e(t) exp(-dt / tau) + sigma sqrt(1 - exp(-2 dt / tau)) w,   w ~ N(0, 1)

stationary with standard deviation ``sigma`` [m] and correlation time ``tau``
[s], started from its stationary distribution. The autopilot reports
``sigma`` as GPS_RAW_INT's ``h_acc``.

>>> error = PositionError(0.5, 60.0, seed=1)
>>> e0 = error.at(0.0)
>>> error.at(0.0) == e0, error.at(0.02) != e0
(True, True)
>>> PositionError(0.0, 60.0, seed=1).at(10.0)
(0.0, 0.0)
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["PositionError"]


class PositionError:
    """The estimate's horizontal error (east, north) [m] at sim time ``t``, seeded."""

    def __init__(self, sigma_m: float, correlation_s: float, *, seed: int) -> None:
        self.sigma_m = sigma_m
        self.correlation_s = correlation_s
        self._rng = np.random.default_rng(seed)
        self._t: float | None = None
        self._e = (0.0, 0.0)

    def at(self, t: float) -> tuple[float, float]:
        """The error at ``t`` [s]; times must not go backwards (a repeat returns the same)."""
        if self.sigma_m == 0.0:
            return (0.0, 0.0)
        if self._t is None:
            east, north = self._rng.normal(0.0, self.sigma_m, 2)
        elif t > self._t:
            keep = math.exp(-(t - self._t) / self.correlation_s)
            east, north = np.asarray(self._e) * keep + self.sigma_m * math.sqrt(
                1.0 - keep * keep
            ) * self._rng.normal(0.0, 1.0, 2)
        else:
            return self._e
        self._t, self._e = t, (float(east), float(north))
        return self._e
