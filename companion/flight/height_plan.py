"""How high to fly for the ground's line: the footprint's offset, the band, the counts (pure).

From ``h`` metres a detector reads the ground through a footprint whose full
width at half maximum is about ``2 h`` (:func:`footprint_fwhm_m`), so the
line its readings can see lies off the ground's line, and the lower it
flies the closer the two and the more counts a reading holds.
``companion check`` prints, for the mission's height (:func:`height_figures`):

- **the footprint's offset**: the Hausdorff and mean distance between the
  isoline the detector sees at ``h`` (the file's ``sim.field`` smoothed by
  the kernel at ``h``, at the threshold's count rate there) and the ground
  map's own isoline at the threshold. Without a ``sim.field`` there is no
  ground to measure on, and the figure is half the footprint's FWHM: a
  rough bound for a boundary that changes within a footprint, said as such;
- **the ground band it expects**, an estimate from the counts alone: one
  reading places the line seen to ``sigma_1 = 1 / (sqrt(N) g)`` (``N`` its
  counts at the threshold, ``g`` the log-gradient of the readings across the
  line: :func:`~companion.flight.field_checks.reading_resolution`), and the
  ``n`` readings taken while flying one footprint's FWHM see the same
  ground, so the band is ``2 sigma_1 / sqrt(n)``. On field-hotspot (30 m)
  that is +/- 5.2 m where the follower flew a field band of +/- 6.5 m: the
  noise's share. A ground model's band is wider where the footprint hides
  the ground (a lobe narrower than the FWHM) and the loop leaves the inside
  unread; it is measured in flight, this is not;
- **whether the counts can hold the boundary** (:func:`counts_hold`): the
  threshold told from 10 % either side (1 sigma of the ground's share of
  the counts) takes ``t = beta / (S^2 0.1^2)`` seconds of readings (``S``
  the ground's share, ``beta`` the threshold [cps]); the footprint's FWHM
  flown at cruise must take at least that long, since the readings over one
  footprint are all the detector has of one stretch of ground. A 2x2-inch
  NaI (1,400 cps per uSv/h at 1 m) holds 0.23 uSv/h at 30 m and 5 m/s
  (1.7 s of readings; the footprint flown in 11 s); a RadiaCode-class probe
  (30-77 cps per uSv/h) does not (26-60 s).

With ``mission.ground_accuracy_m`` :func:`planned_height` finds the highest
height, not under ``mission.min_altitude_m`` (obstacle clearance), where the
line seen is within it: its offset plus its band, the line handed over when
the footprint is not modelled. A ground model that deconvolves the footprint
can do better (docs/results/ground_model.md); this plans on the line seen.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from companion.config import DoseThreshold, MissionFile
from companion.config.dose import count_rate_at_height
from companion.tracking.ground import DetectorKernel

__all__ = [
    "CONTRAST",
    "HeightFigures",
    "HeightPlan",
    "counts_hold",
    "footprint_fwhm_m",
    "height_figures",
    "planned_height",
]

CONTRAST = 0.1  # the threshold told from this fraction either side, 1 sigma (counts_hold)
_HEIGHTS = 8  # heights tried between min_altitude_m and altitude_limits.max_m
_BISECTIONS = 3  # then halvings of the bracket the height lies in


@dataclass(frozen=True)
class HeightFigures:
    """What the detector makes of the ground's line from one height.

    Attributes
    ----------
    height_m
        The height [m] above home (the ground taken as level with home).
    fwhm_m
        The footprint's full width at half maximum over a point source [m].
    beta_cps
        The threshold's count rate at this height [cps].
    ground_cps
        Its ground share, ``beta_cps`` less the background [cps].
    offset_hausdorff_m, offset_mean_m
        The line seen against the ground's [m]: measured on ``sim.field``,
        or (``from_field`` False) half the FWHM, both alike.
    band_m
        The band's expected half-width from the counts [m] (2 sigma); None
        without a ``sim.field`` (no gradient to read).
    reading_sigma_m
        One reading's placement of the line seen [m]; None without a field.
    source
        Where the offset comes from: ``sim.field`` (measured on it), ``no
        sim.field`` (the FWHM's half), or ``no line in sim.field`` (the file's
        field has no closed line at the threshold: the FWHM's half).
    """

    height_m: float
    fwhm_m: float
    beta_cps: float
    ground_cps: float
    offset_hausdorff_m: float
    offset_mean_m: float
    band_m: float | None
    reading_sigma_m: float | None
    source: str

    @property
    def from_field(self) -> bool:
        """Whether the offset was measured on the file's ``sim.field``."""
        return self.source == "sim.field"

    @property
    def seen_error_m(self) -> float:
        """How far off the ground's line the line seen may be: offset plus band [m]."""
        return self.offset_hausdorff_m + (self.band_m or 0.0)


def kernel_at(mission: MissionFile, height_m: float) -> DetectorKernel | None:
    """The companion's kernel of the mission's detector at ``height_m``; None uncalibrated."""
    cal = mission.sensor.calibration
    if cal is None:
        return None
    return DetectorKernel(
        cal.cps_per_uSv_h, cal.background_cps, cal.air_attenuation_per_m, height_m
    )


def footprint_fwhm_m(kernel: DetectorKernel) -> float:
    """The full width at half maximum of a point source's reading profile [m].

    The reading at ground distance ``r`` goes as ``exp(-mu d) / d^2`` with
    ``d = sqrt(h^2 + r^2)``: half its value under the detector at
    ``r = h`` without air, a little nearer with it; found by bisection.

    >>> round(footprint_fwhm_m(DetectorKernel(1400.0, 20.0, 0.00943, 30.0)), 1)
    54.1
    """
    under = float(kernel.weight(0.0))
    lo, hi = 0.0, 4.0 * max(kernel.height_m, 0.5)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if float(kernel.weight(mid)) > 0.5 * under:
            lo = mid
        else:
            hi = mid
    return 2.0 * lo


def _grid_m(the_field: object, height_m: float) -> float:
    """The truth grid for an offset at ``height_m``: a quarter of it, coarse enough to be quick."""
    from companion.flight.pricing import coarse_m

    return max(height_m / 4.0, coarse_m(the_field) / 10.0)


@functools.lru_cache(maxsize=64)
def height_figures(mission: MissionFile, height_m: float) -> HeightFigures | None:
    """What the mission's detector makes of the ground's line from ``height_m``.

    None unless the threshold is a dose rate read through ``sensor.calibration``.
    """
    from companion.evaluation import hausdorff_m, mean_distance_m
    from companion.flight.pricing import field_of, flown_speed_m_s

    m = mission.mission
    kernel = kernel_at(mission, height_m)
    if kernel is None or not isinstance(m.threshold, DoseThreshold):
        return None
    cal = mission.sensor.calibration
    assert cal is not None
    uSv_h = m.threshold.uSv_h
    beta = count_rate_at_height(uSv_h, height_m, cal)
    fwhm = footprint_fwhm_m(kernel)

    def plain(source: str) -> HeightFigures:
        half = 0.5 * fwhm
        return HeightFigures(
            height_m, fwhm, beta, beta - cal.background_cps, half, half, None, None, source
        )

    if "field" not in mission.sim.model_fields_set or mission.sim.detector.model != "aerial":
        return plain("no sim.field")
    the_field = field_of(mission)
    try:
        ground = the_field.ground_boundary(uSv_h, near_m=m.start_m)
        seen = the_field.truth_boundary(
            beta, near_m=m.start_m, spacing_m=_grid_m(the_field, height_m), height_m=height_m
        )
    except ValueError:  # no closed line there (a threshold over the peak: warned apart)
        return plain("no line in sim.field")
    dense_m = max(0.5, height_m / 40.0)  # the lines compared this finely [m]: to a few per cent
    sigma = _placement_m(the_field, seen, beta, height_m, mission.sensor.counts_per_unit)
    band = None
    if sigma is not None:
        spacing_m = flown_speed_m_s(mission) / mission.sensor.rate_hz  # between readings
        band = 2.0 * sigma / math.sqrt(max(1.0, fwhm / spacing_m))
    return HeightFigures(
        height_m,
        fwhm,
        beta,
        beta - cal.background_cps,
        hausdorff_m(seen, ground, spacing_m=dense_m),
        mean_distance_m(seen, ground, spacing_m=dense_m),
        band,
        sigma,
        "sim.field",
    )


def _placement_m(
    the_field: object, ring: np.ndarray, beta: float, height_m: float, counts_per_unit: float
) -> float | None:
    """One reading's placement of the line seen [m]: ``1 / (sqrt(N) g)``, the median round it."""
    step_m = 0.02 * height_m
    points = ring[:: max(1, len(ring) // 40)]
    expected = the_field.expected  # type: ignore[attr-defined]
    here = expected(points, height_m)
    east = expected(points + np.array([step_m, 0.0]), height_m)
    north = expected(points + np.array([0.0, step_m]), height_m)
    gradient = float(np.median(np.hypot(np.log(east / here), np.log(north / here)) / step_m))
    counts = beta * counts_per_unit
    if gradient <= 0.0 or counts <= 0.0:
        return None
    return 1.0 / (math.sqrt(counts) * gradient)


def counts_hold(figures: HeightFigures, speed_m_s: float) -> tuple[bool, float, float]:
    """Whether the counts over one footprint tell the threshold from :data:`CONTRAST` either side.

    Returns (they do, the seconds of readings it takes, the fastest speed
    [m/s] at which one footprint's FWHM is flown in that long). The time is
    independent of the reading rate: ``t`` seconds hold ``beta t`` counts,
    ``S t`` of them the ground's, known to ``sqrt(beta t) / (S t) <= c``.

    >>> nai = HeightFigures(30.0, 54.1, 94.6, 74.6, 0, 0, None, None, "no sim.field")
    >>> ok, t, v = counts_hold(nai, 5.0); ok, round(t, 1), round(v, 1)
    (True, 1.7, 31.8)
    >>> radiacode = HeightFigures(30.0, 54.1, 3.2, 2.7, 0, 0, None, None, "no sim.field")
    >>> counts_hold(radiacode, 5.0)[0]
    False
    """
    if figures.ground_cps <= 0.0:
        return False, math.inf, 0.0
    need_s = figures.beta_cps / (figures.ground_cps**2 * CONTRAST**2)
    fastest = figures.fwhm_m / need_s
    return speed_m_s <= fastest, need_s, fastest


@dataclass(frozen=True)
class HeightPlan:
    """The height that meets ``mission.ground_accuracy_m`` (:func:`planned_height`).

    ``height_m``: the highest height at which the line seen is within it
    (offset plus band), None where not even ``lowest_m`` is; ``lowest_m``
    the lowest allowed (``min_altitude_m``, else ``altitude_limits.min_m``),
    and ``at_lowest`` what the detector makes of the line from there.
    """

    accuracy_m: float
    lowest_m: float
    height_m: float | None
    at_lowest: HeightFigures


def planned_height(mission: MissionFile) -> HeightPlan | None:
    """The height that meets ``mission.ground_accuracy_m``; None where the file gives none.

    Heights from the lowest allowed to ``altitude_limits.max_m`` are tried
    (geometrically spaced), then the bracket of the highest that meets it is
    halved a few times: the offset and the band grow with the height, so the
    first height that fails bounds it.
    """
    m = mission.mission
    accuracy = m.ground_accuracy_m
    if accuracy is None:
        return None
    lowest = m.min_altitude_m if m.min_altitude_m is not None else m.altitude_limits.min_m
    at_lowest = height_figures(mission, lowest)
    if at_lowest is None:
        return None

    def meets(h: float) -> bool:
        f = height_figures(mission, round(h, 1))
        return f is not None and f.seen_error_m <= accuracy

    if not meets(lowest):
        return HeightPlan(accuracy, lowest, None, at_lowest)
    good = lowest
    for h in np.geomspace(lowest, m.altitude_limits.max_m, _HEIGHTS)[1:]:
        if not meets(float(h)):
            bad = float(h)
            break
        good = float(h)
    else:
        return HeightPlan(accuracy, lowest, round(good, 1), at_lowest)
    for _ in range(_BISECTIONS):
        mid = 0.5 * (good + bad)
        good, bad = (mid, bad) if meets(mid) else (good, mid)
    return HeightPlan(accuracy, lowest, round(good, 1), at_lowest)
