"""The ground survey: offset loops round the line the detector sees, for the ground's line.

From 20-40 m the follower's loop reads the isoline the detector sees, and
only that: every reading sits on the level set of the ground smoothed by the
footprint. The ground's own line lies off it by a good part of the
footprint, and the readings of one loop cannot say where (the region's
inside is unread, and the model of the ground fills it with the prior:
docs/results/ground_model.md). So once the loop closes, a field-scale
contour flight flies on round offset copies of its estimate, outside and
inside it, and the ground model (`companion.tracking.ground`) is made from
every reading:

- one ring ``a`` outside the line seen and one ``a`` inside, with ``a`` three
  quarters of the radius holding half the kernel's weight (40 m at 30 m up):
  both sides of the ground's line are read within the footprint;
- rings every ``2 a`` further in, down to the radius holding 90 % of the
  kernel's weight: the region's inside, which every reading at the edge sees
  through the kernel's tail, is read, not guessed.

Measured offline on the field missions (docs/results/ground_model.md): from
the loop alone the ground model's 2-sigma band held the ground's line on
29 % (hotspot) and 16-38 % (plume) of it; with these rings on 96 % and 98 %.
The price is the rings' length, 1.6-2.3x the loop's more.

`SurveyPlan` draws the rings; `SurveyFlight` flies them, ring by ring, each
from where the vehicle joins it, once round. Both are pure: positions in,
targets out.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from shapely.geometry import MultiPolygon, Polygon
from shapely.geometry.polygon import orient

from companion.estimation import signed_area
from companion.evaluation import path_length_m
from companion.tracking.ground import DetectorKernel

__all__ = ["SurveyFlight", "SurveyPlan", "describe"]

FloatArray = NDArray[np.float64]
OFFSET_OF_HALF_RADIUS = 0.75
"""The rings' spacing ``a``, in units of the radius holding half the kernel's weight."""
INNERMOST_FRACTION = 0.9
"""Rings go in down to the radius holding this fraction of the kernel's weight."""
MIN_RING_AREA_FRACTION = 0.05
"""An inner ring smaller than this fraction of the line seen's area is not flown."""
JOIN_FRACTION = 0.5
"""A ring counts as joined (its lap begins) once the vehicle is this x ``a`` from it."""
LOOKAHEAD_FRACTION = 0.25
"""The target leads the vehicle's place on the ring by this x ``a`` along it."""


@dataclass(frozen=True)
class SurveyPlan:
    """The rings to fly round a closed line, in the order flown, each counter-clockwise."""

    offsets_m: tuple[float, ...]  # outward positive
    rings_m: tuple[FloatArray, ...]
    spacing_m: float

    @classmethod
    def round(cls, ring_m: FloatArray, kernel: DetectorKernel) -> SurveyPlan:
        """The rings round ``ring_m`` (the follower's closed estimate), for ``kernel``'s view."""
        a = OFFSET_OF_HALF_RADIUS * kernel.radius_m(0.5)
        deepest = kernel.radius_m(INNERMOST_FRACTION)
        offsets = [a, -a]
        depth = 3.0 * a
        while depth <= deepest:
            offsets.append(-depth)
            depth += 2.0 * a
        seen = Polygon(ring_m)
        if not seen.is_valid:
            seen = seen.buffer(0.0)
        kept_offsets, rings = [], []
        for offset in offsets:
            ring = _offset_ring(seen, offset, MIN_RING_AREA_FRACTION * seen.area)
            if ring is None:
                break  # the inner rings only get smaller
            kept_offsets.append(offset)
            rings.append(ring)
        return cls(tuple(kept_offsets), tuple(rings), a)

    @property
    def path_m(self) -> float:
        """The rings' length, once round each [m] (the transits between them not counted)."""
        return float(sum(path_length_m(r) for r in self.rings_m))


def _offset_ring(seen: Polygon, offset_m: float, min_area_m2: float) -> FloatArray | None:
    """The exterior of ``seen`` grown by ``offset_m`` (shrunk where negative), CCW; or None."""
    grown = seen.buffer(offset_m, join_style="round", quad_segs=8)
    if isinstance(grown, MultiPolygon):  # a neck pinched off: the largest part
        grown = max(grown.geoms, key=lambda g: g.area)
    if grown.is_empty or not isinstance(grown, Polygon) or grown.area < min_area_m2:
        return None
    ring = np.asarray(orient(grown, sign=1.0).exterior.coords, dtype=np.float64)
    assert signed_area(ring) > 0.0
    return ring


@dataclass
class SurveyFlight:
    """Flies a `SurveyPlan`: to each ring, once round it from where it is joined, then the next.

    `target` takes the vehicle's place and returns where to fly, or None once
    every ring is flown. A ring's lap is counted by the vehicle's place
    projected on it (the nearest of its points), so a vehicle pushed off it
    by wind or a fence does not count what it did not fly.
    """

    plan: SurveyPlan
    ring: int = 0  # the ring being flown
    joined: bool = False  # the vehicle is on it: its lap is counting
    along_m: float = 0.0  # how far round it the vehicle has come since joining
    _last_s: float = 0.0
    _arcs: list[FloatArray] = field(default_factory=list)

    def __post_init__(self) -> None:
        for ring in self.plan.rings_m:
            steps = np.hypot(*np.diff(ring, axis=0).T)
            self._arcs.append(np.r_[0.0, np.cumsum(steps)])

    @property
    def done(self) -> bool:
        return self.ring >= len(self.plan.rings_m)

    def target(self, xy_m: tuple[float, float]) -> tuple[float, float] | None:
        """Where to fly from ``xy_m``; None once the last ring is flown."""
        if self.done:
            return None
        ring, arc = self.plan.rings_m[self.ring], self._arcs[self.ring]
        perimeter = float(arc[-1])
        here = np.asarray(xy_m, dtype=np.float64)
        distance = np.hypot(*(ring - here).T)
        nearest = int(np.argmin(distance))
        s = float(arc[nearest])
        if not self.joined:
            if distance[nearest] <= JOIN_FRACTION * self.plan.spacing_m:
                self.joined, self._last_s = True, s
        else:
            step = (s - self._last_s) % perimeter
            if step < 0.5 * perimeter:  # forward round the ring, never back
                self.along_m += step
                self._last_s = s
            if self.along_m >= perimeter:
                self.ring += 1
                self.joined, self.along_m = False, 0.0
                return self.target(xy_m)
        ahead = (s + LOOKAHEAD_FRACTION * self.plan.spacing_m) % perimeter
        x = float(np.interp(ahead, arc, ring[:, 0]))
        y = float(np.interp(ahead, arc, ring[:, 1]))
        return (x, y)

    @property
    def progress(self) -> float:
        """The fraction of the plan's length flown (0-1)."""
        total = self.plan.path_m
        if total <= 0.0:
            return 1.0
        flown = sum(path_length_m(r) for r in self.plan.rings_m[: self.ring]) + self.along_m
        return min(flown / total, 1.0)


def describe(plan: SurveyPlan) -> str:
    """The plan in a line: its rings' offsets and length."""
    offsets = ", ".join(f"{o:+.0f}" for o in plan.offsets_m)
    return f"{len(plan.rings_m)} rings at {offsets} m from the line seen, {plan.path_m:,.0f} m"
