"""Why the contour follower's search along the gradient ends without a region (pure).

Where the start's reading is off the threshold, the follower climbs (or
descends) the gradient until a reading crosses it. The search ends, status
``no_region``, on the first of:

- its path: ``search_max_m`` flown;
- its time: :data:`SEEK_TIME_FACTOR` times that at cruise (a vehicle held
  back, by a speed limit or a target held at the fence, flies no path);
- the geofence: the look-ahead, planned inside the fence
  (:mod:`companion.tracking.fence_plan`), has come to the vehicle: the
  fenced area is exhausted that way, and no target beyond it is planned;
- a turn: the heading has turned half round since the search began, so the
  gradient reversed under it (over the field's top, climbing, or a hollow,
  descending) before any reading crossed the threshold: a threshold over
  the field's peak.

>>> search_end(Search(beta=120.0, flown_m=40.0, search_max_m=1000.0, elapsed_s=9.0,
...                   speed_m_s=5.0, turned_rad=3.2, at_fence=False)).split(", ")[0]
'no crossing of beta=120 along the gradient: the search turned back after 40 m'
>>> search_end(Search(120.0, 40.0, 1000.0, 9.0, 5.0, 0.3, False)) is None
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["SEEK_TIME_FACTOR", "Search", "search_end"]

SEEK_TIME_FACTOR = 3.0  # the search along the gradient ends after this x its length at cruise


@dataclass(frozen=True)
class Search:
    """Where a search along the gradient stands, at one reading."""

    beta: float  # the threshold [the sensor's units]
    flown_m: float  # path since it began [m]
    search_max_m: float  # its length [m] (``contour.search_max_m``)
    elapsed_s: float  # time since it began [s]
    speed_m_s: float  # cruise [m/s]
    turned_rad: float  # the heading's net turn since it began [rad]
    at_fence: bool  # the look-ahead, planned inside the geofence, has come to the vehicle


def search_end(s: Search) -> str | None:
    """Why the search ends now (the ``no_region`` message), or None to go on."""
    if s.flown_m > s.search_max_m:
        return f"no crossing of beta={s.beta:g} within {s.search_max_m:g} m along the gradient"
    search_s = SEEK_TIME_FACTOR * s.search_max_m / s.speed_m_s
    if s.elapsed_s > search_s:
        return (
            f"no crossing of beta={s.beta:g} in {search_s:.0f} s of search along the gradient "
            f"({s.flown_m:.1f} m flown of {s.search_max_m:g} m: held back, by the geofence or "
            "a speed limit?)"
        )
    if s.at_fence:
        return (
            f"no crossing of beta={s.beta:g} along the gradient inside the geofence: the "
            f"search reached the fence after {s.flown_m:.0f} m, and the fenced area holds no "
            "region this way"
        )
    if abs(s.turned_rad) >= math.pi:
        return (
            f"no crossing of beta={s.beta:g} along the gradient: the search turned back after "
            f"{s.flown_m:.0f} m, the gradient reversed under it (over the field's top "
            "climbing, a hollow descending) before a reading reached the threshold"
        )
    return None
