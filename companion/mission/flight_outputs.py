"""A flight's files: the estimate as written (widened, cleaned), scored where there is a truth.

The same files as ``companion simulate`` (:mod:`companion.outputs` writes
them), from a :class:`~companion.mission.outcome.MissionOutcome`, for
``companion fly``, ``demo`` and ``replay``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from companion.config import DoseThreshold, MissionFile
from companion.estimation import region_measures, signed_area
from companion.evaluation import path_length_m
from companion.line_description import LineFacts
from companion.mission.geofence import fence_ring_m
from companion.mission.outcome import MissionOutcome
from companion.tracking.base import BoundaryEstimate, PartialBoundary, Tracker
from companion.tracking.verify import written_band

__all__ = [
    "EstimateOutputs",
    "estimate_details",
    "estimate_outputs",
    "position_band_m",
    "write_flight_outputs",
]

FloatArray = NDArray[np.float64]


def estimate_details(tracker: Tracker) -> dict[str, Any]:
    """The contour follower's second looks, where its boundary came from and the look-ahead
    targets its geofence moved (``targets_planned_at_fence``), for a summary.

    Other trackers have none: an empty record, None and "".
    """
    details = {
        "second_look": dict(getattr(tracker, "second_look", {})),
        "ground_survey": dict(getattr(tracker, "ground_survey", {})),
        "estimate_from": getattr(tracker, "estimate_from", None),
        "estimate_note": getattr(tracker, "estimate_note", ""),
    }
    if getattr(tracker, "fence", None) is not None:  # the follower plans inside its fence
        details["targets_planned_at_fence"] = getattr(tracker, "fence_planned", 0)
    return details


def position_band_m(mission: MissionFile, accuracy_m: float | None) -> float:
    """What the vehicle's position accuracy adds to a band's half-width [m].

    ``band_sigmas`` times the autopilot's reported horizontal accuracy
    (``accuracy_m``: the median GPS_RAW_INT ``h_acc`` over the readings), for
    the trackers whose estimate has a band; 0 where either is missing.
    """
    tracker = mission.mission.tracker
    sigmas = {"contour": tracker.contour.band_sigmas, "lawnmower": tracker.lawnmower.band_sigmas}
    if not accuracy_m or tracker.method not in sigmas:
        return 0.0
    return float(sigmas[tracker.method] * accuracy_m)


@dataclass(frozen=True)
class EstimateOutputs:
    """What a flight's files show of its boundary (:func:`estimate_outputs`)."""

    ring_m: FloatArray | None
    band_m: tuple[FloatArray | None, FloatArray] | None  # (inner, outer); no inner: see clean_band
    partial: PartialBoundary | None
    title: str


def estimate_outputs(
    mission: MissionFile,
    estimate: BoundaryEstimate | None,
    partial: PartialBoundary | None,
    summary: dict[str, Any],
    title: str,
) -> EstimateOutputs:
    """An estimate's ring and band, or the partial line, and the plot's title, as written.

    The title says where the boundary came from (the field model's level set,
    second looks) as ``summary`` records it. Where the summary has the
    autopilot's position accuracy, the band (and the partial line's) is
    widened by it (:meth:`BoundaryEstimate.widened`), and the field's part
    alone is added to ``summary`` as ``band_field_half_width_mean_m``; the
    band's mean half-width as ``band_half_width_mean_m``. The band's rings are
    then made simple and nested (:func:`~companion.tracking.verify.written_band`),
    as :func:`~companion.tracking.verify.judge_estimate` judged them. The
    region's area and perimeter, and the areas of the band's rings as
    written, go in ``summary`` too (:func:`~companion.estimation.region_measures`).
    """
    if summary.get("estimate_from") == "level set":
        title += " + field model's level set"
    if summary.get("estimate_from") == "ground model":
        title += " + the ground model's line"
    looks = summary.get("second_look", {}).get("looks", 0)
    if looks:
        title += f" after {looks} second look{'s' if looks > 1 else ''}"
    widen_by_m = position_band_m(mission, summary.get("position_accuracy_m"))
    if partial is not None:
        partial = partial.widened(widen_by_m)
    if estimate is None:
        return EstimateOutputs(None, None, partial, title)
    field_half_width = estimate.half_width_m()
    if field_half_width is not None and widen_by_m > 0.0:
        summary["band_field_half_width_mean_m"] = float(field_half_width.mean())
        estimate = estimate.widened(widen_by_m)
    half_width = estimate.half_width_m()
    if half_width is not None:
        summary["band_half_width_mean_m"] = float(half_width.mean())
    written = written_band(estimate)
    summary.update(region_measures(written.ring_m, written.inner_m, written.outer_m))
    band = None if written.outer_m is None else (written.inner_m, written.outer_m)
    return EstimateOutputs(written.ring_m, band, partial, title)


def mission_output_args(mission: MissionFile) -> dict[str, Any]:
    """What every writer of a mission's files passes ``write_outputs`` from the mission itself.

    The frame (``origin``), the start, the geofence's ring, the sensor's
    units, the band's width in sigmas, what the line is (its height and threshold,
    :class:`~companion.line_description.LineFacts`) and the cruise speed
    (``boundary.plan``'s): a flight, a replay and a simulation write them alike.
    """
    m = mission.mission
    dose = m.threshold if isinstance(m.threshold, DoseThreshold) else None
    facts = LineFacts(
        estimate_from=None,  # the summary's, when written
        reading_height_m=m.altitude_m,
        dose_threshold=None if dose is None else str(dose),
        aerial=mission.sensor.calibration is not None,
    )
    return {
        "line_facts": facts,
        "origin": mission.origin,
        "start_m": m.start_m,
        "fence_m": fence_ring_m(m.geofence),
        "units": mission.sensor.units,
        "band_sigmas": m.band_sigmas,
        "cruise_speed_m_s": m.cruise_speed_m_s,
    }


def write_flight_outputs(
    out_dir: Path,
    mission: MissionFile,
    outcome: MissionOutcome,
    *,
    truth_m: FloatArray | None = None,
    field_grid: tuple[FloatArray, FloatArray, FloatArray] | None = None,
    field_label: str = "",
    title: str = "Isoline flight",
) -> tuple[dict[str, Any], list[Path]]:
    """The same files as ``companion simulate``, from a flight's outcome."""
    from companion.evaluation import hausdorff_m, mean_distance_m
    from companion.outputs import write_outputs

    summary = {"mission_name": mission.name, **outcome.summary()}
    summary["method"] = mission.mission.tracker.method
    if mission.mission.tracker.method == "contour":
        summary["steering"] = mission.mission.tracker.contour.steering
    summary["estimator"] = mission.mission.estimator.method
    shown = estimate_outputs(mission, outcome.estimate, outcome.partial, summary, title)
    ring = shown.ring_m
    if truth_m is not None:
        perimeter = path_length_m(truth_m)
        summary["true_perimeter_m"] = perimeter
        summary["true_area_m2"] = abs(signed_area(truth_m))
        summary["perimeter_ratio"] = summary["tracked_path_length_m"] / perimeter
        if ring is not None:
            summary["hausdorff_m"] = hausdorff_m(ring, truth_m)
            summary["mean_distance_m"] = mean_distance_m(ring, truth_m)
    written = write_outputs(
        out_dir,
        **mission_output_args(mission),
        summary=summary,
        path=outcome.path,
        estimate_m=ring,
        truth_m=truth_m,
        field_grid=field_grid,
        field_label=field_label,
        reference_m=outcome.reference_m,
        band_m=shown.band_m,
        partial=shown.partial,
        title=shown.title,
        home_m=None if summary.get("home_m") is None else tuple(summary["home_m"]),
        path_rows=outcome.path_rows,
        track_m=_tracks_drawn(outcome),
        visible_m=outcome.visible_m,
    )
    return summary, written


def _tracks_drawn(outcome: MissionOutcome) -> list[tuple[float, float]]:
    """The vehicle's track of every part of the mission, a gap (NaN) between parts."""
    drawn: list[tuple[float, float]] = []
    for track in [*outcome.earlier_tracks_m, outcome.track_m]:
        if drawn and track:
            drawn.append((math.nan, math.nan))  # the line breaks: no flight joins the parts
        drawn += track
    return drawn
