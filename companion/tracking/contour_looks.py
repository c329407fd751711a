"""The contour follower's second looks: back to the stretch of a closed loop least sure.

Once the loop closes, where the budget allows, the vehicle flies back to the
stretch of the estimate whose band is widest (:meth:`SecondLooks._plan_second_look`),
if it is over ``second_look_min_band_ratio`` times the median (where the loop
cut across a neck or a bay), or over ``second_look_check_ratio`` times it
where the estimate passes every check (a simple loop across a bay's mouth or
a saddle passes them all), follows the boundary there at a fraction of cruise
speed, and the estimate is made again with those readings too. A part of
:class:`~companion.tracking.contour.ContourTracker`, which owns the state.
"""

from __future__ import annotations

import math
from collections import deque
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from companion.config import EstimatorConfig
from companion.estimation import ring_crossings
from companion.tracking.base import BoundaryEstimate
from companion.tracking.contour_boundary import LoopBoundary
from companion.tracking.records import Measurement, PositionTarget

__all__ = ["PLANNED_AT_EDGE", "SECOND_LOOK_TAIL_M", "SecondLooks"]

FloatArray = NDArray[np.float64]
SECOND_LOOK_JOIN_M = 0.25  # a second look's transit ends this near its entry ...
SECOND_LOOK_TAIL_M = 0.6  # ... and the look this far past its stretch ...
SECOND_LOOK_REJOIN_M = 0.3  # ... once the vehicle is this near the estimate there
MAX_PRICED_READINGS = 500  # a look is priced with at most this many readings along it
PLANNED_AT_EDGE = "level set closed along the grid's edge"  # a planned_on: _plan_second_look


def _nearest(points: FloatArray, ring: FloatArray) -> tuple[NDArray[np.intp], FloatArray]:
    """For each of ``points``, the index of the nearest point of ``ring``, and its distance."""
    squared = np.sum((points[:, None] - ring[None]) ** 2, axis=2)
    nearest = np.argmin(squared, axis=1)
    return nearest, np.sqrt(squared[np.arange(len(points)), nearest])


def _arc_apart(a: Any, b: Any, perimeter_m: float) -> Any:
    """How far apart arc lengths ``a`` and ``b`` are round a closed curve [m]."""
    return np.abs((a - b + perimeter_m / 2) % perimeter_m - perimeter_m / 2)


class SecondLooks(LoopBoundary):
    """Planning, flying and weighing the second looks (a part of the tracker)."""

    # the tracker's state this reads and steers (ContourTracker.__init__ sets it)
    phase: str
    path_m: float
    heading_rad: float
    gradients: list[FloatArray]
    first_estimate: BoundaryEstimate | None
    second_look: dict[str, Any]
    _looked_at: list[FloatArray]
    _look_ring: tuple[FloatArray, FloatArray, float, int, float, float] | None
    _look_start_path_m: float
    _look_band: FloatArray | None
    _loop_along: list[float]
    _gradient: FloatArray
    _boundary_behind: deque[tuple[float, FloatArray]]
    _target: PositionTarget | None

    if TYPE_CHECKING:  # the tracker's own, which a look ends in or steers by

        def _close(self, *, last_chance: bool = False) -> None: ...

        def _ahead(self, m: Measurement) -> PositionTarget: ...

    def _plan_second_look(self, passed: bool | None = None) -> None:
        """After closing (or a second look): fly to the stretch with the widest band, or end.

        The stretch is the ``second_look_length_m`` of the estimate (fit or
        level set, whichever the crew would get now) with the widest mean
        band, anywhere on the loop, not yet looked at. It is worth a look only
        where its band is at least ``second_look_min_band_ratio`` times the
        estimate's median: a stretch that much less certain than the rest is
        where the vehicle cut across the region (a neck or a bay it could not
        turn into at cruise) rather than where the noise happened to be worse.
        An estimate that passes every check is looked at from the lower
        ``second_look_check_ratio`` (for its first ``second_look_check_count``
        looks, then from the higher ratio again): a simple closed loop that cut across a
        bay's mouth or a saddle where the field stays near beta passes them
        all, and its widest stretch is only 1.2-2.5x the median (issue 19);
        one that fails them is flown on round instead (:meth:`_close`),
        unless its band says it cut something off. The vehicle flies
        straight to the estimate ``second_look_lead_m`` before the stretch,
        then follows the boundary from there at ``second_look_speed_fraction``
        of cruise until it is back on the estimate past the stretch
        (:meth:`_follow`).
        """
        if self.first_pass is None:
            self.first_pass = self.banded_estimate(EstimatorConfig(), first_pass=True)
        estimate = self.estimate(EstimatorConfig())
        if not self.second_looks:
            self.first_estimate = estimate
        wanted = self.cfg.second_look_min_band_ratio
        if passed is None:  # the closure judged this estimate already, and says so
            passed = estimate is not None and self._judge(estimate).passed
        checking = passed and len(self.second_looks) < self.cfg.second_look_check_count
        if checking:
            wanted = min(wanted, self.cfg.second_look_check_ratio)
        # the band that says where a look would buy most is the level set's, the
        # estimate a look leads to: where the loop cut something off, it runs where
        # no reading was, and its band there widens with the model's variance
        level_set = self._level_set(EstimatorConfig())
        planned_on = "level set"
        if level_set is None:
            # the model stays over beta to the grid's edge: the loop left part of the
            # region unflown. Closed along that edge, the line runs where no reading
            # was, and its band there is the widest (the crew still gets the fit)
            level_set = self._level_set(EstimatorConfig(), closed_at_edge=True)
            planned_on = PLANNED_AT_EDGE
        if level_set is not None and ring_crossings(level_set.ring_m) == 0:
            estimate = level_set
        else:
            planned_on = "fit"
        band = None if estimate is None else estimate.half_width_m()
        if estimate is None or band is None:
            self._close()
            return
        ring, half = estimate.ring_m[:-1], band[:-1]
        s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(estimate.ring_m, axis=0).T))])
        perimeter_m, s = float(s[-1]), s[:-1]
        window_m = self.cfg.second_look_length_m
        # the mean band over the window centred on each point (arc length, periodic)
        inside = _arc_apart(s[None, :], s[:, None], perimeter_m) <= window_m / 2
        windowed = (inside * half[None, :]).sum(axis=1) / inside.sum(axis=1)
        for seen in self._looked_at:
            windowed[np.hypot(*(ring - seen).T) < window_m] = -1.0
        worst = int(np.argmax(windowed))
        median = float(np.median(half))
        look: dict[str, Any] = {
            "stretch_band_before_m": float(windowed[worst]),
            "band_ratio": float(windowed[worst] / median) if median > 0 else math.inf,
            "planned_on": planned_on,
            "checking": checking,
        }
        if not self.second_looks:
            self.second_look = {
                "enabled": self.cfg.second_look,
                "planned_on": planned_on,
                "first_pass_band_mean_m": float(half.mean()),
                "first_pass_band_max_m": float(half.max()),
                "first_pass_band_median_m": median,
                "stretch_band_before_m": look["stretch_band_before_m"],
            }
        entry_s = s[worst] - window_m / 2 - self.cfg.second_look_lead_m
        entry = int(np.argmin(_arc_apart(s, entry_s, perimeter_m)))
        span_m = self.cfg.second_look_lead_m + window_m + self.scale * SECOND_LOOK_TAIL_M
        transit_m = math.dist(self.readings[-1].xy_m, tuple(ring[entry]))
        loop_m = self._loop_along[-1]  # the path from the loop's first reading to its last
        cap_m = max(self.cfg.second_look_max_fraction * loop_m, span_m)
        slow_m_s = self.cfg.second_look_speed_fraction * self.speed_m_s
        elapsed_s = self.readings[-1].t - self.readings[0].t
        narrowing = self.cfg.second_look_max_narrowing
        skipped = None
        if not self.cfg.second_look or len(self.second_looks) >= self.cfg.second_look_count:
            skipped = "" if self.second_looks else "second_look is off"
        elif windowed[worst] < wanted * median:
            skipped = (
                f"the worst stretch's band ({windowed[worst]:.3f} m) is under "
                f"{wanted:g}x the estimate's median ({median:.3f} m)"
            )
        else:
            predicted = self._predicted_band_m(
                ring, s, perimeter_m, entry, span_m, inside[worst], half
            )
            look["predicted_band_after_m"] = predicted
            if not checking and predicted > narrowing * windowed[worst]:
                skipped = (
                    f"a look would leave the worst stretch's band at {predicted:.3f} of "
                    f"{windowed[worst]:.3f} m, over {narrowing:g}x: the field is flat there"
                )
            elif (
                self.path_m + transit_m + cap_m > self.cfg.max_path_m
                or elapsed_s + transit_m / self.speed_m_s + cap_m / slow_m_s > self.cfg.max_time_s
            ):
                skipped = "not within the tracker's path and time budget"
        if skipped is not None:
            if skipped:  # why the first look was not flown, or why no more were
                self.second_look["skipped" if not self.second_looks else "no_more"] = skipped
            self._close()
            return
        self._looked_at.append(ring[worst].copy())
        look.update(
            stretch_m=ring[inside[worst]].tolist(),
            centre_m=ring[worst].tolist(),
            transit_m=transit_m,
            first_reading=len(self.readings),  # its transit's first, as the flight's path counts
        )
        self.second_looks.append(look)
        self._look_ring = (ring, s, perimeter_m, entry, span_m, cap_m)
        self._look_band = half
        self._look_start_path_m = self.path_m
        self.phase = "transit"
        self._target = PositionTarget((float(ring[entry][0]), float(ring[entry][1])), False)

    def _predicted_band_m(
        self,
        ring: FloatArray,
        s: FloatArray,
        perimeter_m: float,
        entry: int,
        span_m: float,
        stretch: NDArray[np.bool_],
        half: FloatArray,
    ) -> float:
        """The stretch's mean band as the field model expects it after the look is flown.

        The look's readings are placed along the estimate from ``entry`` for
        ``span_m``, as far apart as the loop's were at the look's slower
        speed, each as noisy as the loop's reading nearest it; the band
        narrows with the model's variance there (:meth:`LogFieldModel.variance_with`),
        its slope taken as it is. Where the loop cut across a lobe the level set
        runs where no reading was, and a look there narrows its band many
        times; where the band is wide because the field is flat there, the
        loop's readings are already on it and a look narrows it little.
        """
        model = self._field_model(self.loop_start, len(self.readings))
        end = len(self.readings) if self.loop_end is None else self.loop_end + 1
        loop = np.array([r.xy_m for r in self.readings[self.loop_start : end]])
        spacing_m = float(np.median(np.hypot(*np.diff(loop, axis=0).T)))
        spacing_m = spacing_m * self.cfg.second_look_speed_fraction
        # at most MAX_PRICED_READINGS: readings piled in one place (a hover, a sensor far
        # faster than the vehicle moves, a flood of forged ones) would price millions
        spacing_m = max(spacing_m, span_m / MAX_PRICED_READINGS, 1e-6)
        along = np.arange(0.0, span_m, spacing_m)
        if len(along) == 0:
            return float(half[stretch].mean())
        closed_s = np.append(s, perimeter_m)
        closed = np.vstack([ring, ring[:1]])
        at = (s[entry] + along) % perimeter_m
        places = np.c_[np.interp(at, closed_s, closed[:, 0]), np.interp(at, closed_s, closed[:, 1])]
        nearest, _ = _nearest(places, model.xy)
        now, after = model.variance_with(ring[stretch], places, model.noise_var[nearest])
        return float((half[stretch] * np.sqrt(after / now)).mean())

    def _transit(self, m: Measurement) -> None:
        """Straight to the second look's entry; there, start following along the estimate."""
        assert self._look_ring is not None
        ring, _, _, entry, _, _ = self._look_ring
        here = ring[entry]
        if math.dist(m.xy_m, here) > self.scale * SECOND_LOOK_JOIN_M:
            self._target = PositionTarget((float(here[0]), float(here[1])), False)
            return
        ahead = ring[(entry + 2) % len(ring)]
        self.heading_rad = math.atan2(ahead[1] - here[1], ahead[0] - here[0])
        # the estimate says where the boundary runs here: the gradient points into
        # the region (left of the way on), as steep as it was along the loop; the
        # boundary points behind the vehicle are the transit's and say nothing of it
        steepness = float(np.median(np.hypot(*np.array(self.gradients[self.loop_start :]).T)))
        self._gradient = steepness * np.array(
            [-math.sin(self.heading_rad), math.cos(self.heading_rad)]
        )
        self._boundary_behind.clear()
        self.second_looks[-1]["transit_m"] = self.path_m - self._look_start_path_m  # as flown
        self._look_start_path_m = self.path_m
        self.phase = "second_look"
        self._target = self._ahead(m)

    def _second_look_done(self, m: Measurement) -> bool:
        """Back on the estimate past the stretch, or flown as far as allowed."""
        assert self._look_ring is not None
        ring, s, perimeter_m, entry, span_m, cap_m = self._look_ring
        flown_m = self.path_m - self._look_start_path_m
        distance = np.hypot(*(ring - np.asarray(m.xy_m)).T)
        nearest = int(np.argmin(distance))
        on_m = (s[nearest] - s[entry]) % perimeter_m
        rejoined = (
            distance[nearest] <= self.scale * SECOND_LOOK_REJOIN_M
            and span_m <= on_m < perimeter_m / 2 + span_m
            and flown_m >= 0.8 * span_m
        )
        return rejoined or flown_m >= cap_m

    def _moved_beyond_band_m(self, ring: FloatArray) -> float:
        """How far ``ring`` (the estimate after a look) strays outside the band before it.

        0 where the look confirmed the estimate it was planned on: every point of
        the new ring lies within the old one's band. More where it found the
        boundary elsewhere (a lobe the loop had cut off).
        """
        assert self._look_ring is not None and self._look_band is not None
        nearest, distance = _nearest(ring, self._look_ring[0])
        return float(max((distance - self._look_band[nearest]).max(), 0.0))

    def _end_second_look(self) -> None:
        """Note what the look flew and bought, then look again or end."""
        look = self.second_looks[-1]
        look["flown_path_m"] = self.path_m - self._look_start_path_m + look["transit_m"]
        self.second_look["flown_path_m"] = sum(x["flown_path_m"] for x in self.second_looks)
        self.second_look["looks"] = len(self.second_looks)
        final = self.estimate(EstimatorConfig())
        band = None if final is None else final.half_width_m()
        if final is not None and band is not None:
            ring, half = final.ring_m[:-1], band[:-1]
            for x in self.second_looks:
                stretch = np.asarray(x["stretch_m"])
                nearest, _ = _nearest(stretch, ring)
                x["stretch_band_after_m"] = float(half[nearest].mean())
            self.second_look["stretch_band_after_m"] = self.second_looks[0]["stretch_band_after_m"]
            look["moved_m"] = self._moved_beyond_band_m(ring)
            self.second_look["final_band_mean_m"] = float(half.mean())
        self.second_look["stretches"] = [
            {k: v for k, v in x.items() if k != "stretch_m"} for x in self.second_looks
        ]
        self.phase = "follow"  # between looks
        self._plan_second_look()
