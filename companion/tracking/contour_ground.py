"""The contour follower at field scale: the ground survey, and the ground's line it hands over.

Where the threshold is a dose rate on the ground read through a calibrated
detector (`companion.tracking.base.ground_view`), the loop the follower
closes is the isoline the detector sees from its height. Once it is closed
and verified (and its second looks flown), the vehicle flies the ground
survey (:mod:`companion.tracking.ground_survey`: offset rings outside and
inside the line seen), and the boundary handed over is the ground model's
line at the crew's threshold, made from every reading, with the model's
2-sigma band. The line seen is kept (``visible_estimate``) for comparison
with maps drawn from the air.

With ``tracker.contour.ground_survey: false`` no survey is flown and the
boundary handed over is the line seen, said so (``estimate_from`` stays the
loop's). The ground model is not handed over from the loop alone: its band
is not honest there (docs/results/ground_model.md). A part of
:class:`~companion.tracking.contour.ContourTracker`, which owns the state.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from companion.config import EstimatorConfig
from companion.tracking.base import BoundaryEstimate
from companion.tracking.contour_looks import SecondLooks
from companion.tracking.ground import GroundView
from companion.tracking.ground_survey import SurveyFlight, SurveyPlan, describe
from companion.tracking.records import Measurement, PositionTarget, TrackerState
from companion.tracking.verify import Check

__all__ = ["GroundSurveys"]

READ_WITHIN_SPACINGS = 1.0
"""The ground's line handed over must have been read within this x the rings' spacing all round."""


class GroundSurveys(SecondLooks):
    """The ground survey and the ground's line (a part of the tracker)."""

    ground: GroundView | None
    visible_estimate: BoundaryEstimate | None
    ground_survey: dict[str, Any]  # what the survey planned and flew, for the record
    state: TrackerState

    if TYPE_CHECKING:  # the tracker's own, which the survey ends in

        def _finish(self, state: TrackerState, message: str) -> None: ...

    def _init_ground(self, ground: GroundView | None) -> None:
        self.ground = ground
        self.visible_estimate = None
        self.ground_survey = {}
        self._survey: SurveyFlight | None = None
        self._survey_start_path_m = 0.0
        self._survey_first_reading: int | None = None  # the loop's boundary ends before it
        self._ground_cache: tuple[tuple[int, float], BoundaryEstimate | None] | None = None

    @property
    def survey_progress(self) -> tuple[int, int, float]:
        """The ring being flown (from 1), of how many, and the fraction of the survey flown."""
        if self._survey is None:
            return 0, 0, 0.0
        rings = len(self._survey.plan.rings_m)
        return min(self._survey.ring + 1, rings), rings, self._survey.progress

    def _boundary_readings(self) -> int:
        if self._survey_first_reading is not None:
            return self._survey_first_reading
        return super()._boundary_readings()

    def _closed(self) -> None:
        """The loop is closed and verified: fly the ground survey first where there is one."""
        if self._survey is None and self._begin_ground_survey():
            return
        self._finish(TrackerState.CLOSED, "")

    def _begin_ground_survey(self) -> bool:
        if self.ground is None or not self.cfg.ground_survey:
            return False
        seen = super().estimate(EstimatorConfig())
        if seen is None:
            return False
        plan = SurveyPlan.round(seen.ring_m[:-1], self.ground.kernel)
        if not plan.rings_m:
            return False
        self._survey = SurveyFlight(plan)
        self._survey_start_path_m = self.path_m
        self._survey_first_reading = len(self.readings)
        self.ground_survey = {
            "planned": describe(plan),
            "offsets_m": list(plan.offsets_m),
            "planned_path_m": plan.path_m,
        }
        self.phase = "ground_survey"
        self._fly_survey(self.readings[-1])
        return True

    def _fly_survey(self, m: Measurement) -> None:
        """The next target round the survey's rings; closed once the last is flown."""
        assert self._survey is not None
        target = self._survey.target(m.xy_m)
        if target is None:
            self.ground_survey["flown_path_m"] = self.path_m - self._survey_start_path_m
            self._finish(TrackerState.CLOSED, "")
            return
        self._target = PositionTarget(target, True)

    def _end_survey_early(self) -> None:
        """The budget ended the survey: hand over what its readings make, and say so."""
        assert self._survey is not None
        flown = self._survey.progress
        self.ground_survey["flown_path_m"] = self.path_m - self._survey_start_path_m
        self.ground_survey["cut_short"] = f"at {flown:.0%} of it, by the tracker's budget"
        self._finish(TrackerState.CLOSED, f"the ground survey was cut short at {flown:.0%}")

    def estimate(self, cfg: EstimatorConfig) -> BoundaryEstimate | None:
        """The boundary handed over: the ground's line once the survey is flown, else the loop's.

        The ground model's fit takes seconds: it is made once for a given set
        of readings and band.
        """
        seen = super().estimate(cfg)
        if seen is None or self.ground is None or self._survey is None:
            return seen
        if self.state is not TrackerState.CLOSED:
            return seen  # the survey is still flying: the loop's, for the checks and the console
        self.visible_estimate = seen
        key = (len(self.readings), float(self.cfg.band_sigmas))
        if self._ground_cache is None or self._ground_cache[0] != key:
            self._ground_cache = (key, self._ground_estimate(seen))
        found = self._ground_cache[1]
        if found is None:
            return seen
        self.estimate_from = "ground model"
        return found

    def _ground_estimate(self, seen: BoundaryEstimate) -> BoundaryEstimate | None:
        assert self.ground is not None
        xy = np.array([r.xy_m for r in self.readings], dtype=np.float64)
        values = np.array([r.value for r in self.readings], dtype=np.float64)
        on_ground = self.ground.estimate(
            xy, values, self.counts_per_unit, near_m=seen.ring_m, sigmas=self.cfg.band_sigmas
        )
        if on_ground is None:
            self.estimate_note = (
                f"the ground model's line of {self.ground.threshold_uSv_h:g} uSv/h does not "
                "close near the loop's: the boundary is the line the detector sees"
            )
            return None
        ring, inner, outer = on_ground
        return BoundaryEstimate(ring, inner, outer)

    def loop_checks(self, ring_m: NDArray[np.float64]) -> list[Check]:
        """The loop's checks of the line it was flown round; for the ground's, that it was read.

        The loop verifies the line seen (its closure, its winding, its
        readings along it), whichever line is handed over: the ground's line
        lies off the loop by the footprint's offset, and the loop's checks of
        it would fail where it is right. The ground's line is judged instead
        by the survey's readings: every point of it read within the rings'
        spacing (`READ_WITHIN_SPACINGS`), so that no part of it is the prior's.
        """
        seen = self.visible_estimate
        if seen is None or self._survey is None or self.state is not TrackerState.CLOSED:
            return super().loop_checks(ring_m)
        checks = super().loop_checks(seen.ring_m)
        xy = np.array([r.xy_m for r in self.readings], dtype=np.float64)
        gap, _ = cKDTree(xy).query(np.asarray(ring_m, dtype=np.float64))
        limit = READ_WITHIN_SPACINGS * self._survey.plan.spacing_m
        checks.append(
            Check(
                "ground_line_read",
                bool(np.max(gap) <= limit),
                f"the ground's line lies at most {np.max(gap):.0f} m from a reading "
                f"(limit {limit:.0f} m)",
            )
        )
        return checks
