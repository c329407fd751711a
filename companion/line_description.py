"""What a boundary handed over is, in words a crew reads (pure).

A polygon is not self-explanatory: at survey height the detector sees the
ground through a footprint tens of metres wide, so the line a follower can
see ("as seen from 30 m") is not the ground's line ("ground, at 1 m"), and a
count threshold is not the dose rate the crew asked for. summary.json, the
GeoJSON's and the KML's properties and the flight's closing lines all say it
with the functions here, from what the estimate says about itself
(:class:`LineFacts`); a second polygon (the line seen, beside the ground's)
is described by the same function with its own facts.

>>> facts = LineFacts(estimate_from="ground model", reading_height_m=30.0,
...                   dose_threshold="0.23 uSv/h", aerial=True)
>>> line_description(facts)
'ground, at 1 m, from readings at 30 m, footprint modelled'
>>> seen = line_description(LineFacts("level set", 30.0, "0.23 uSv/h", aerial=True))
>>> seen.split(": ")[0], "(not modelled)" in seen
('as seen from 30 m', True)
>>> line_description(LineFacts("fit", 5.0, None, aerial=False))
'the isoline of the readings, as read'
>>> threshold_given(LineFacts("fit", 30.0, "0.23 uSv/h", aerial=True), 94.63, "cps")
'0.23 uSv/h at 1 m (94.63 cps at 30 m)'
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from companion.config.dose import REFERENCE_HEIGHT_M

__all__ = [
    "LineFacts",
    "band_description",
    "closing_lines",
    "line_description",
    "threshold_given",
]


@dataclass(frozen=True)
class LineFacts:
    """What an estimate says about itself: enough to name the line it is.

    Attributes
    ----------
    estimate_from
        How the tracker made it: ``fit``, ``level set`` (the contour
        follower), ``map`` (the lawnmower's kriged map), ``ground model``
        (the ground's dose rate modelled through the detector's kernel,
        :mod:`companion.tracking.ground`), or None (the paper's trackers).
    reading_height_m
        The height the readings were taken at, above home [m]
        (``mission.altitude_m``: each reading is corrected to it).
    dose_threshold
        The crew's threshold as they gave it (``0.23 uSv/h``), a dose rate
        1 m above ground; None for a threshold in the sensor's own units.
    aerial
        A calibrated detector (``sensor.calibration``): its readings are the
        ground seen through a footprint. False at the paper's scale (a disk
        0.25 m across), where the readings' line is the field's.
    """

    estimate_from: str | None
    reading_height_m: float
    dose_threshold: str | None
    aerial: bool


def _height(h_m: float) -> str:
    return f"{h_m:g} m"


def line_description(facts: LineFacts) -> str:
    """Which line the polygon is, one phrase (the GeoJSON's ``boundary_line``)."""
    at = _height(facts.reading_height_m)
    if facts.estimate_from == "ground model":
        return (
            f"ground, at {_height(REFERENCE_HEIGHT_M)}, from readings at {at}, footprint modelled"
        )
    if facts.aerial:
        ground = (
            f"the ground's own {facts.dose_threshold} line"
            if facts.dose_threshold
            else "the ground's own line"
        )
        return (
            f"as seen from {at}: the isoline of the readings, the ground smoothed by the "
            f"detector's footprint (not modelled); {ground} lies apart from it"
        )
    return "the isoline of the readings, as read"  # no footprint to speak of: the paper's disk


_BAND_MADE = {
    "ground model": (
        "the ground model's posterior: its standard deviation over the mean's slope across "
        "the line (companion/tracking/ground.py)"
    ),
    "level set": (
        "the field model's (a Gaussian process on ln z of the readings) standard deviation "
        "over its slope across the level set"
    ),
    "fit": (
        "each reading placed on the level set by the field model (a Gaussian process on "
        "ln z) with its placement's standard deviation, and a closed Fourier fit through them"
    ),
    "map": "the kriged map's standard deviation over its slope across the level set",
}


def band_description(
    estimate_from: str | None, band_sigmas: float, position_accuracy_m: float | None
) -> str:
    """How the band was made, one sentence (the GeoJSON's ``band_description``).

    >>> made, widened = band_description("map", 2.0, 1.0).split(", ")
    >>> made.startswith("+/- 2 sigma of the kriged map's"), widened
    (True, 'widened by 2 x the position accuracy 1.00 m (GPS_RAW_INT h_acc)')
    >>> band_description(None, 2.0, None)
    'no band: this tracker gives none'
    """
    made = _BAND_MADE.get(estimate_from or "")
    if made is None:
        return "no band: this tracker gives none"
    text = f"+/- {band_sigmas:g} sigma of {made}"
    if position_accuracy_m:
        text += (
            f", widened by {band_sigmas:g} x the position accuracy {position_accuracy_m:.2f} m "
            "(GPS_RAW_INT h_acc)"
        )
    return text


def threshold_given(facts: LineFacts, beta: float | None, units: str) -> str | None:
    """The threshold as the crew gave it, beside the count rate it became; None if unknown.

    A count threshold is itself (``191 counts``); ``start`` before the first
    reading (no ``beta`` yet) is None.
    """
    if beta is None:
        return None
    if facts.dose_threshold is None:
        return f"{beta:.4g} {units}"
    return (
        f"{facts.dose_threshold} at {_height(REFERENCE_HEIGHT_M)} "
        f"({beta:.4g} {units} at {_height(facts.reading_height_m)})"
    )


def closing_lines(summary: dict[str, Any]) -> list[str]:
    """What a flight's closing lines say of its boundary: the line, the threshold, the band.

    From the keys :func:`companion.outputs.describe` wrote; the line and its
    band only where a boundary (closed or partial) was drawn.

    >>> for line in closing_lines({"boundary_area_m2": 1e5,
    ...         "boundary_line": "ground, at 1 m, from readings at 30 m, "
    ...         "footprint modelled", "threshold_given": "0.23 uSv/h at 1 m (94.63 cps at 30 m)",
    ...         "band_description": "+/- 2 sigma of ..."}):
    ...     print(line)
    boundary: ground, at 1 m, from readings at 30 m, footprint modelled
    threshold: 0.23 uSv/h at 1 m (94.63 cps at 30 m)
    band made: +/- 2 sigma of ...
    """
    drawn = "boundary_area_m2" in summary or "partial_boundary_length_m" in summary
    lines = []
    if drawn and summary.get("boundary_line"):
        lines.append(f"boundary: {summary['boundary_line']}")
    if summary.get("threshold_given"):
        lines.append(f"threshold: {summary['threshold_given']}")
    if drawn and summary.get("band_description"):
        lines.append(f"band made: {summary['band_description']}")
    return lines
