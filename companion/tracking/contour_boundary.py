"""What the contour follower's readings say of the boundary: placed points, fit, level set.

The loop's readings become the crew's boundary here (:meth:`LoopBoundary.estimate`):
seeds along the flown path are moved onto the level set ``ln beta`` of a field
model of the readings (:class:`~companion.tracking.contour_estimate.LogFieldModel`),
and a closed Fourier curve with a band is fitted to them; a fit that crosses
itself, and every estimate after a second look, gives way to the model's own
level set. The closure's checks of a loop against its estimate
(:meth:`LoopBoundary.loop_checks`) are here too. A part of
:class:`~companion.tracking.contour.ContourTracker`, which owns the state it
reads (the readings, the loop's first and last, the second looks flown); the
pieces of the fit are in :mod:`companion.tracking.contour_estimate`.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, cast

import numpy as np
from numpy.typing import NDArray

from companion.config import ContourConfig, EstimatorConfig
from companion.estimation import resample_ring, ring_crossings
from companion.tracking.base import BoundaryEstimate, PartialBoundary
from companion.tracking.contour_estimate import (
    LEVEL_SET_WIDER,
    BandedFit,
    LogFieldModel,
    fit_with_band,
    level_set_near_path,
    nearest_parameter,
    stretch_gap_m,
)
from companion.tracking.records import Measurement
from companion.tracking.verify import Check, Verdict, judge_estimate, loop_checks

if TYPE_CHECKING:
    from companion.tracking.base import Tracker

__all__ = ["LoopBoundary"]

FloatArray = NDArray[np.float64]
SEED_SPACING_M = 0.05  # the level set is sought from a seed this often along the path
MAX_STRETCH_GAP_M = 1.0  # a placed point nearer a stretch of path this far from its own is dropped
# closure is believed once the estimate rests on readings all the way round: no stretch
# of it longer than GAP_WINDOWS fit windows (fit_window_s at cruise) is further than
# COVER_WINDOWS of one from a placed reading (companion.tracking.verify, "coverage")
GAP_WINDOWS = 3.0
COVER_WINDOWS = 0.5
# the field models kept (the fit, the level set and a look's price of one set of readings
# share one); a loop that closes again and again builds one each time
MODELS_KEPT = 4


class LoopBoundary:
    """The estimate of a contour follower's loop, and its checks (a part of the tracker)."""

    # the tracker's state this reads (ContourTracker.__init__ sets it)
    cfg: ContourConfig
    scale: float
    speed_m_s: float
    counts_per_unit: float
    beta: float | None
    readings: list[Measurement]
    loop_start: int
    loop_end: int | None
    anchor_index: int
    first_boundary_m: tuple[float, float] | None
    first_pass: BandedFit | None
    second_looks: list[dict[str, Any]]

    def _init_boundary(self) -> None:
        """The estimate's own state: how it was made, and the computations kept."""
        self.estimate_from = "fit"  # or "level set": see estimate()
        self.estimate_note = ""  # what the crew should know of how the estimate was made
        self.looks_dropped = ""  # why the looks' readings were left out of the estimate
        self._fits: dict[tuple[int, EstimatorConfig], BandedFit | None] = {}  # (stop, cfg) -> fit
        self._level_sets: dict[tuple[int, EstimatorConfig, bool], BoundaryEstimate | None] = {}
        self._models: dict[tuple[int, int], LogFieldModel] = {}  # (start, stop) -> field model
        # (start, stop, loop_end) -> the placed points, their std and path (_placed)
        self._placed_kept: dict[
            tuple[int, int, int | None], tuple[FloatArray, FloatArray, FloatArray]
        ] = {}

    def boundary_points(self) -> FloatArray:
        """The loop's path placed on the level set (N, 2) [m], in flight order."""
        return self._placed_points(self.loop_start, self._boundary_readings())

    def partial_boundary(self) -> PartialBoundary | None:
        """The loop's readings placed on the level set, with their band, if it never closed.

        What a flight cut short (a failsafe, the budget, a lost boundary) knew
        of the stretch it followed: the same placed points and per-point
        standard deviation as the closed fit's, ``band_sigmas`` of them on
        each side. The field model of a part of a loop sees the region from
        one side only, so this band is less sure than a closed loop's.
        None once the loop closed (:meth:`estimate` is the answer) or before
        it began (the probe and the climb follow no boundary).
        """
        if self.loop_end is not None or self.first_boundary_m is None:
            return None
        points, std, _ = self._placed(self.loop_start, self._boundary_readings())
        if len(points) < 2:
            return None
        return PartialBoundary(points, self.cfg.band_sigmas * std)

    def estimate(self, cfg: EstimatorConfig) -> BoundaryEstimate | None:
        """The closed curve through the placed points, with its band; None unless closed.

        A boundary the follower went round is a simple closed curve, but the
        fit through the placed points can cross itself: where the path wove
        wide in a bay, or passed the same stretch twice, the flight order of
        the points is not their order along the boundary. The field model
        has no order: then the estimate is its level set near the path
        instead (:meth:`_level_set_estimate`), and ``estimate_from`` says so.
        After a second look the flight order is not the boundary's either
        (the look may have found a lobe the loop cut off), so the estimate is
        the level set of every reading, the transits' included.
        """
        looked = self._looks_counted()
        banded = self.banded_estimate(cfg, first_pass=looked > 0)
        if banded is None:
            return None
        crossings = ring_crossings(banded.ring_m)
        if crossings == 0 and not looked:
            self.estimate_from, self.estimate_note = "fit", self.looks_dropped
            return BoundaryEstimate(banded.ring_m, banded.inner_m, banded.outer_m)
        level_set = self._level_set(cfg, stop=self._loop_stop())
        why = (
            f"after {looked} second look{'s' if looked > 1 else ''}"
            if looked
            else f"the closed fit crossed itself ({crossings}x)"
        )
        if level_set is None or ring_crossings(level_set.ring_m) > 0:
            self.estimate_from = "fit"
            self.estimate_note = (
                f"{why}, the field model's level set did not close: the estimate is the "
                "fit at closure; re-fly the loop"
            )
            return BoundaryEstimate(banded.ring_m, banded.inner_m, banded.outer_m)
        self.estimate_from = "level set"
        self.estimate_note = f"{why}: the estimate is the field model's level set near the path"
        if self.looks_dropped:
            self.estimate_note += f"; {self.looks_dropped}"
        return level_set

    def _boundary_readings(self) -> int:
        """One past the last reading the loop's boundary is made of: all of them, here
        (the ground survey's rings are not the loop's: `GroundSurveys` stops before them)."""
        return len(self.readings)

    def _looks_counted(self) -> int:
        """The second looks flown whose readings the estimate takes (none once dropped)."""
        if self.looks_dropped:
            return 0
        return sum("flown_path_m" in look for look in self.second_looks)

    def _loop_stop(self) -> int:
        """One past the last reading the estimate takes: the loop's end once looks are dropped."""
        if self.looks_dropped and self.loop_end is not None:
            return self.loop_end + 1
        return self._boundary_readings()

    def _level_set(
        self, cfg: EstimatorConfig, *, closed_at_edge: bool = False, stop: int | None = None
    ) -> BoundaryEstimate | None:
        """:meth:`_level_set_estimate` of the readings before ``stop`` (all so far), kept."""
        stop = self._boundary_readings() if stop is None else stop
        key = (stop, cfg, closed_at_edge)
        if key not in self._level_sets:
            self._level_sets[key] = self._level_set_estimate(
                cfg, closed_at_edge=closed_at_edge, stop=stop
            )
        return self._level_sets[key]

    def _level_set_estimate(
        self, cfg: EstimatorConfig, *, closed_at_edge: bool, stop: int
    ) -> BoundaryEstimate | None:
        """The level set ``{mu = ln beta}`` of the loop's readings before ``stop``, with a band.

        The band's half-width at each point is ``band_sigmas`` standard
        deviations across the level set, ``sqrt(var(q)) / abs(grad mu(q))``,
        as for each placed point of the fit.
        """
        assert self.beta is not None
        model = self._field_model(self.loop_start, stop)
        level, near_m = math.log(self.beta), self.first_boundary_m  # the loop's own region
        if closed_at_edge:  # asked once the plain traces closed no line: only the last grid
            wider_m = LEVEL_SET_WIDER * self.cfg.max_shift_m
            line = model.level_set(
                level, model.xy, margin_m=wider_m, closed_at_edge=True, near_m=near_m
            )
        else:
            line = level_set_near_path(model, level, margin_m=self.cfg.max_shift_m, near_m=near_m)
        if line is None:
            return None
        ring = resample_ring(line, cfg.resample_points)
        return BoundaryEstimate(ring, *model.band(ring, self.cfg.band_sigmas))

    def banded_estimate(
        self, cfg: EstimatorConfig, *, first_pass: bool = False
    ) -> BandedFit | None:
        """:meth:`estimate` with the band's detail; ``first_pass`` ignores the second look.

        Each fit is kept: without a second look, the estimate is the fit made
        at closure (about 0.7 s of compute, not done twice).
        """
        if self.loop_end is None:
            return None
        stop = self.loop_end + 1 if first_pass else self._boundary_readings()
        key = (stop, cfg)
        if key not in self._fits:
            self._fits[key] = self._banded_fit(stop, cfg)
        return self._fits[key]

    def _banded_fit(self, stop: int, cfg: EstimatorConfig) -> BandedFit | None:
        """The closed fit of the loop's readings before ``stop``, with its band."""
        assert self.loop_end is not None
        points, std, flown = self._placed(self.loop_start, stop)
        if len(points) < 8:
            return None
        # the parameter: path flown along the first loop, normalised, s = 0 at the
        # anchor and 1 back at it (what was flown before the anchor wraps to s ~ 1);
        # later points (a second look) take their nearest place on the first pass's curve
        xy = np.array([r.xy_m for r in self.readings[self.loop_start : stop]])
        along = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
        anchor = along[self.anchor_index - self.loop_start]
        end = along[self.loop_end - self.loop_start]
        loop = flown <= end + 1e-9
        s = (flown - anchor) / max(float(end - anchor), 1e-9)
        if not loop.all() and self.first_pass is not None:
            s[~loop] = nearest_parameter(self.first_pass.fit, points[~loop])
        return fit_with_band(
            points,
            point_std_m=std,
            band_sigmas=self.cfg.band_sigmas,
            max_harmonics=cfg.max_harmonics,
            samples=cfg.resample_points,
            s=s,
        )

    def _placed_points(self, start: int, stop: int) -> FloatArray:
        """The path along readings start..stop-1 moved onto the level set."""
        return self._placed(start, stop)[0]

    def _placed(self, start: int, stop: int) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Seeds along the flown path, moved onto the level set (see :class:`LogFieldModel`).

        The seeds are the path between readings start..stop-1, every
        ``SEED_SPACING_M``; returns the placed points (K, 2) [m], their standard
        deviation across the level set [m] and the path flown to each seed [m].

        A placed point is dropped if the stretch of path nearest it lies more
        than ``MAX_STRETCH_GAP_M`` of path from its own seed (:func:`stretch_gap_m`).
        Where the vehicle cut into the region, its seeds there descend onto
        the boundary the path follows later, and the flight order would put
        those points in the wrong place of the closed fit (which then spikes
        across the region); the later pass has them in its own place.

        Kept: the estimate, the band and the closure's checks each ask for the
        same readings' points (seconds of compute on a long loop).
        """
        key = (start, stop, self.loop_end)
        if key not in self._placed_kept:
            self._placed_kept[key] = self._place(start, stop)
        return self._placed_kept[key]

    def _place(self, start: int, stop: int) -> tuple[FloatArray, FloatArray, FloatArray]:
        """:meth:`_placed`, computed."""
        assert self.beta is not None
        window = self.readings[start:stop]
        if len(window) < 3:
            return np.zeros((0, 2)), np.zeros(0), np.zeros(0)
        model = self._field_model(start, stop)
        xy = np.array([r.xy_m for r in window])  # the path flown (the model's may be run means)
        along = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
        flown = np.arange(0.0, along[-1] + 1e-9, self.scale * SEED_SPACING_M)
        seeds = np.c_[np.interp(flown, along, xy[:, 0]), np.interp(flown, along, xy[:, 1])]
        points, std, kept = model.level_points(
            seeds, math.log(self.beta), max_shift_m=self.cfg.max_shift_m
        )
        end = self.loop_end
        loop_length_m = (
            float(along[end - start]) if end is not None and start <= end < stop else math.inf
        )
        gap = stretch_gap_m(points, flown[kept], seeds, flown, loop_length_m)
        own = gap <= self.scale * MAX_STRETCH_GAP_M
        return points[own], std[own], flown[kept][own]

    def _field_model(self, start: int, stop: int) -> LogFieldModel:
        """The field model of readings start..stop-1, kept: the fit's placed points, the
        explored points and the level set of the same readings share one."""
        key = (start, stop)
        if key not in self._models:
            while len(self._models) >= MODELS_KEPT:  # each is up to 60 MB: the oldest goes
                del self._models[next(iter(self._models))]
            window = self.readings[start:stop]
            xy = np.array([r.xy_m for r in window], dtype=np.float64)
            z = np.array([r.value for r in window], dtype=np.float64)
            self._models[key] = LogFieldModel(
                xy, z, length_m=self.cfg.gp_length_m, counts_per_unit=self.counts_per_unit
            )
        return self._models[key]

    def loop_checks(self, ring_m: FloatArray) -> list[Check]:
        """The loop flown against ``ring_m``: it winds round it, is no shorter, covers it,
        and runs along it.

        The loop is the readings from its first to the one that closed it, or
        to the last once a second look flew. A look runs over part of the
        loop again and goes round a lobe the loop cut off, so the track then
        winds round some of the region twice and some once: ``winds_once`` is
        judged only without one. ``coverage`` counts the readings
        placed on the level set (:meth:`boundary_points`), within half a fit
        window (``fit_window_s`` at cruise) of the ring, and allows a stretch
        of three fit windows without one. ``follows_loop`` asks the converse of the
        loop's own readings (its first to the one that closed it, the looks'
        left out): half of them within half a fit window of the ring.
        """
        if self.loop_end is None:
            return [Check("closed", False, "the loop has not closed")]
        looked = self._looks_counted() > 0
        stop = self._boundary_readings() if looked else self.loop_end + 1
        window_m = self.cfg.fit_window_s * self.speed_m_s
        checks = loop_checks(
            ring_m,
            loop_m=np.array([r.xy_m for r in self.readings[self.loop_start : stop]]),
            boundary_points_m=self._placed_points(self.loop_start, stop),
            gap_limit_m=GAP_WINDOWS * window_m,
            cover_m=COVER_WINDOWS * window_m,
            closing_loop_m=np.array(
                [r.xy_m for r in self.readings[self.loop_start : self.loop_end + 1]]
            ),
        )
        if looked:  # a look re-flies part of the loop and goes where it did not
            checks = [c for c in checks if c.name != "winds_once"]
        return checks

    def _judge(self, estimate: BoundaryEstimate | None) -> Verdict:
        """:func:`~companion.tracking.verify.judge_estimate` of ``estimate``; failed if None."""
        if estimate is None:
            return Verdict((Check("estimate", False, "no closed curve could be made of it"),))
        tracker = cast("Tracker", self)  # a LoopBoundary is always a ContourTracker's
        return judge_estimate(tracker, estimate)[1]
