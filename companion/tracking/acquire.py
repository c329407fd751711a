"""Finding O_ref: a point inside the region, reached by climbing from the start.

The paper assumes the vehicle knows a point ``O_ref`` "inside the boundary,
near the start, where z(O_ref) > beta" (section 3.2) but never says how it
gets one. We find it honestly, with the vehicle's own readings: from the
current centre, probe ``P`` points on a circle of radius ``r``; move the
centre to the best probe while that improves the reading; stop when a probe
reads at least ``beta * (1 + margin)``. Every probe is a flight and a
measurement, and it is counted in the mission's path and samples.

The search is a small state machine fed one measurement at a time, like the
tracker it serves:

>>> finder = ReferenceFinder(beta=10.0, start_m=(0.0, 0.0), probe_radius_m=1.0,
...                          probes=4, margin=0.2, max_climb_m=10.0)
>>> finder.next_probe()
(1.0, 0.0)
>>> finder.observe((1.0, 0.0), 13.0)   # first probe already reads 1.3 beta
>>> finder.reference_m
(1.0, 0.0)
"""

from __future__ import annotations

import math

__all__ = ["ReferenceFinder"]


class ReferenceFinder:
    """Hill-climbing search for a reference point above ``beta * (1 + margin)``.

    Parameters
    ----------
    beta
        The threshold [counts].
    start_m
        The start x0 [m], where the first reading was taken.
    probe_radius_m
        Radius of the probe circle around the current centre [m].
    probes
        Probes per circle.
    margin
        Required excess over beta, as a fraction of beta.
    max_climb_m
        Longest distance from the start to search [m] before giving up.
    start_value
        The reading at the start [counts] (defaults to ``beta``).
    """

    def __init__(
        self,
        *,
        beta: float,
        start_m: tuple[float, float],
        probe_radius_m: float,
        probes: int,
        margin: float,
        max_climb_m: float,
        start_value: float | None = None,
    ) -> None:
        self.beta = beta
        self.start_m = start_m
        self.probe_radius_m = probe_radius_m
        self.probes = probes
        self.goal = beta * (1.0 + margin)
        self.max_climb_m = max_climb_m
        self.centre_m = start_m
        self.centre_value = beta if start_value is None else start_value
        self._ring: list[tuple[tuple[float, float], float]] = []
        self._ring_angle0 = 0.0
        self.reference_m: tuple[float, float] | None = None
        self.failed = False

    @property
    def done(self) -> bool:
        return self.reference_m is not None or self.failed

    def next_probe(self) -> tuple[float, float]:
        """The next point to measure [m]."""
        k = len(self._ring)
        angle = self._ring_angle0 + 2.0 * math.pi * k / self.probes
        cx, cy = self.centre_m
        return (
            cx + self.probe_radius_m * math.cos(angle),
            cy + self.probe_radius_m * math.sin(angle),
        )

    def observe(self, xy_m: tuple[float, float], value: float) -> None:
        """Take the reading at a probe and decide what comes next."""
        if self.done:
            return
        if value >= self.goal:
            self.reference_m = xy_m
            return
        self._ring.append((xy_m, value))
        if len(self._ring) < self.probes:
            return
        best_xy, best_value = max(self._ring, key=lambda item: item[1])
        self._ring = []
        too_far = math.dist(best_xy, self.start_m) > self.max_climb_m
        if best_value > self.centre_value and not too_far:
            # Climb: the next ring is centred on the best probe and starts
            # pointing onward, away from where we came from.
            heading = math.atan2(best_xy[1] - self.centre_m[1], best_xy[0] - self.centre_m[0])
            self.centre_m, self.centre_value = best_xy, best_value
            self._ring_angle0 = heading
            return
        # A local maximum (or the edge of the search): settle for the best
        # point seen above beta, if any.
        if self.centre_value > self.beta and self.centre_m != self.start_m:
            self.reference_m = self.centre_m
        elif best_value > self.beta:
            self.reference_m = best_xy
        else:
            self.failed = True
