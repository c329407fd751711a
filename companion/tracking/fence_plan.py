"""Look-ahead targets planned inside the geofence (pure).

A follower's target is its look-ahead, tens of metres ahead at field scale
(``lookahead_m`` is the mission's scale ``s``): near the fence it lands
outside, and the runner, which never sends a target outside the fence, moves
it to the fence's nearest point (``geofence_clamps``: 574 on field-eanr in
one flight through MAVLink). Planned here instead, the target stays inside:

- following (``steer``): the direction nearest the heading, within a
  quarter turn either way (steps of :data:`STEER_STEP_RAD`), whose point at
  the look-ahead, and the way there, are inside; the vehicle slides along
  the fence at its speed rather than into it;
- searching along the gradient (no ``steer``: the climb's direction is the
  search), or where no direction will do: the look-ahead shortened along
  the heading to the fence, :data:`MARGIN_FRACTION` of it inside. A search
  whose target comes within :data:`STOP_FRACTION` of the look-ahead has
  reached the fence: the fenced area is exhausted that way
  (:func:`at_fence`).

>>> from companion.config import CircleFence
>>> fence = CircleFence(center_m=(0.0, 0.0), radius_m=100.0)
>>> xy, moved = planned_target(fence, (90.0, 0.0), 0.0, 30.0, steer=False)
>>> moved, round(xy[0], 1), xy[1]
(True, 98.5, 0.0)
>>> xy, moved = planned_target(fence, (90.0, 0.0), 0.5, 30.0, steer=True)
>>> moved, fence.contains(xy), round(math.dist(xy, (90.0, 0.0)), 1), xy[1] > 0
(True, True, 30.0, True)
>>> planned_target(fence, (0.0, 0.0), 0.0, 30.0, steer=True)
((30.0, 0.0), False)
"""

from __future__ import annotations

import math
from typing import Protocol

__all__ = ["MARGIN_FRACTION", "STOP_FRACTION", "Fence", "at_fence", "planned_target"]

STEER_STEP_RAD = math.radians(5.0)  # directions tried either side of the heading
_STEER_MAX_RAD = 0.5 * math.pi  # at most a quarter turn off it
MARGIN_FRACTION = 0.05  # a shortened target lies this much of the look-ahead inside the fence
STOP_FRACTION = 0.1  # a search's target this near (of the look-ahead): it has reached the fence
_BISECTIONS = 30


class Fence(Protocol):
    """What the planning needs of a geofence (``CircleFence``, ``PolygonFence``)."""

    def contains(self, xy_m: tuple[float, float]) -> bool: ...


def _point(here: tuple[float, float], angle_rad: float, length_m: float) -> tuple[float, float]:
    return (here[0] + length_m * math.cos(angle_rad), here[1] + length_m * math.sin(angle_rad))


def _clear(fence: Fence, here: tuple[float, float], angle_rad: float, length_m: float) -> bool:
    """Whether the straight way to the point ``length_m`` along ``angle_rad`` is inside."""
    return all(fence.contains(_point(here, angle_rad, f * length_m)) for f in (0.5, 1.0))


def _shortened(
    fence: Fence, here: tuple[float, float], heading_rad: float, look_m: float
) -> tuple[float, float]:
    """The look-ahead along the heading cut at the fence, a margin inside it [m]."""
    inside, outside = 0.0, look_m
    for _ in range(_BISECTIONS):
        mid = 0.5 * (inside + outside)
        if fence.contains(_point(here, heading_rad, mid)):
            inside = mid
        else:
            outside = mid
    return _point(here, heading_rad, max(0.0, inside - MARGIN_FRACTION * look_m))


def planned_target(
    fence: Fence | None,
    here: tuple[float, float],
    heading_rad: float,
    look_m: float,
    *,
    steer: bool,
    prefer: float = 1.0,
) -> tuple[tuple[float, float], bool]:
    """The look-ahead target from ``here`` [m] along ``heading_rad``, inside the fence.

    Returns the target and whether the fence moved it. With no fence, or
    from outside it (the runner's clamp brings such a vehicle back), the
    target is straight ahead. ``prefer``'s sign is the side tried first
    where both are as near the heading (+1 left: the way the heading turns).
    """
    ahead = _point(here, heading_rad, look_m)
    if fence is None or fence.contains(ahead) or not fence.contains(here):
        return ahead, False
    if steer:
        steps = int(_STEER_MAX_RAD / STEER_STEP_RAD)
        for k in range(1, steps + 1):
            first = 1.0 if prefer >= 0.0 else -1.0
            for side in (first, -first):
                angle = heading_rad + side * k * STEER_STEP_RAD
                if _clear(fence, here, angle, look_m):
                    return _point(here, angle, look_m), True
    return _shortened(fence, here, heading_rad, look_m), True


def at_fence(here: tuple[float, float], target: tuple[float, float], look_m: float) -> bool:
    """Whether a shortened target lies so near that the vehicle has reached the fence."""
    return math.dist(here, target) < STOP_FRACTION * look_m
