"""What a mission's flight costs, priced from its file before anything flies (pure).

``companion check`` prints these: take-off, transit, the loop and its second
looks, return and landing, from the file's speeds, its vehicle's and, where it
has a ``sim.field``, the length of the simulated boundary at the follower's
measured rate. Nothing here starts a process, opens a link or reads a clock;
the field is built once per mission (:func:`field_of`) and the loop is flown
offline only for step trackers or when asked (``simulate_loop``).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from companion.config import MissionFile
from companion.tracking.base import ground_view, make_tracker
from companion.tracking.contour_looks import SECOND_LOOK_TAIL_M
from companion.tracking.ground_survey import SurveyPlan
from companion.tracking.ground_survey import describe as describe_survey

__all__ = [
    "CONTOUR_TIME_RATIO",
    "LOOP_RATE_TABLE",
    "Overheads",
    "coarse_m",
    "field_of",
    "flown_speed_m_s",
    "loop_estimate",
    "loop_ratio",
    "narrow_mouths",
    "overheads",
    "return_estimate",
    "simulated_boundary",
    "simulated_home_m",
    "survey_estimate",
]

FloatArray = NDArray[np.float64]

# Step mode: a multicopter's position loop needs about this long to come to
# rest at a target (the runner measures only once it has) [s]; measured on the
# fake autopilot, whose position gain is PX4's and ArduPilot's order (1.5 /s).
_SETTLE_ALLOWANCE_S = 1.0
# Continuous mode: through MAVLink each of the tracker's answers takes effect
# about this long after its reading (docs/contour.md, "The link's delay") [s].
_LINK_DELAY_S = 0.1
SURVEY_JOIN_FACTOR = 1.06
"""The ground survey flies its rings' length and the ways between them: 1.02-1.06x the rings
offline on the field missions (their ``ground_survey.flown_path_m`` over ``planned_path_m``)."""
# The contour follower's tracking time over perimeter / cruise through MAVLink,
# rounded up from its 5x runs (1.6-2.3x, second looks and all), to plan on where
# no perimeter is known (no sim.field) ...
CONTOUR_TIME_RATIO = 2.0
# ... and, where the perimeter is known, the loop's time to its first closure x cruise
# over the perimeter check prices, by the readings in one scale length (s / (cruise /
# sensor rate)): measured offline with the link's 0.1 s delay on the bundled missions by
# benchmarks/loop_rate.py (issue 33). The paper's scenes, 5-10 readings a scale length,
# fly 1.10-1.78x (median 1.71, of demo, scene-background, -elongated, -lobes, -neck,
# -notch, -small); the field missions, 15-20, fly 1.23x (field-plume) and 1.25x
# (field-hotspot; through MAVLink 1.22x). The ratio does not follow s / perimeter
# (0.04-0.35 on both: demo's 0.099 flies 1.71x, field-hotspot's 0.108 1.25x): a loop
# read more finely across a scale weaves less. field-eanr (its readings cannot hold
# the boundary: 11.6x, suspect) is left out. Between the two measured regimes the
# ratio is interpolated, outside them held.
LOOP_RATE_TABLE = ((10.0, 1.71), (15.0, 1.24))  # (readings per s, loop ratio)
# A mouth narrower than the follower's look-ahead is cut across, and the bay
# behind it re-flown in a second look: its way there and the bay at half
# cruise, measured at 1.2-1.3x the bay's length over cruise (the neck's and
# the lobes' looks, docs/results/first_day.md); priced at this x the bay's
# boundary over cruise.
_SECOND_LOOK_RATIO = 1.5
# A mouth: two points of the boundary at least this many times their distance
# apart along it (a bay at least about as deep as it is wide).
_MOUTH_DEPTH_RATIO = 3.0


@dataclass(frozen=True)
class Overheads:
    """What a mission's flight costs besides its loop [s], as ``check`` prices it."""

    climb_s: float  # take-off to the mission's altitude
    transit_s: float  # from over home to the start, at cruise
    back_s: float  # from the loop's end to disarmed on the ground: return and landing


def overheads(mission: MissionFile) -> Overheads:
    """Take-off, transit, return and landing, from the file's speeds and its vehicle's.

    The vehicle is the file's ``sim.vehicle``: PX4's defaults unless it says otherwise.
    """
    m = mission.mission
    climb_s = m.altitude_m / mission.sim.vehicle.max_speed_up_m_s
    home = simulated_home_m(mission) or (0.0, 0.0)
    transit_s = math.dist(m.start_m, home) / flown_speed_m_s(mission)
    return Overheads(climb_s, transit_s, return_estimate(mission, transit_s))


def simulated_home_m(mission: MissionFile) -> tuple[float, float] | None:
    """Where the simulated vehicle takes off, if the file says; None for a real flight's."""
    if "vehicle" in mission.sim.model_fields_set:
        return tuple(mission.sim.vehicle.home_m)  # type: ignore[return-value]
    return None


def flown_speed_m_s(mission: MissionFile) -> float:
    """The speed the loop is flown at: cruise, held to the simulated vehicle's limit [m/s]."""
    return min(mission.mission.cruise_speed_m_s, mission.sim.vehicle.max_speed_horizontal_m_s)


def coarse_m(the_field: Any) -> float:
    """A grid spacing for ``check``: 150 cells across the field [m].

    The perimeter it prices comes out within about 1 % of the 3 cm truth's,
    in a tenth of the time (a field of seven components took 4 s at 3 cm).
    """
    x0, x1, y0, y1 = the_field.extent_m()
    return float(max(x1 - x0, y1 - y0) / 150.0)


@functools.lru_cache(maxsize=4)
def field_of(mission: MissionFile) -> Any:
    """The simulated field of a mission, built once for the checks that read it."""
    from companion.simulation import mission_field

    return mission_field(mission)


def simulated_boundary(mission: MissionFile) -> tuple[float, FloatArray] | None:
    """(beta, the simulated boundary through the start on a coarse grid), or None."""
    the_field = field_of(mission)
    m = mission.mission
    beta = mission.beta()
    if beta is None:
        beta = float(the_field.expected(np.asarray(m.start_m)))
    try:
        ring = the_field.truth_boundary(beta, near_m=m.start_m, spacing_m=coarse_m(the_field))
    except ValueError:
        return None
    return beta, np.asarray(ring, dtype=float)


def survey_estimate(
    mission: MissionFile,
) -> tuple[float, float, int, tuple[float, float]]:
    """A lawnmower's path from the start [m], its time [s], its lines and where it ends [m].

    Each line's end is a waypoint the vehicle comes to rest at: it loses
    about cruise / a_max there, braking and speeding up again.
    """
    from companion.evaluation import path_length_m
    from companion.tracking.lawnmower import survey_waypoints

    m = mission.mission
    waypoints = survey_waypoints(m.tracker.lawnmower, start_m=m.start_m)
    path_m = path_length_m([m.start_m, *waypoints])
    stop_s = m.cruise_speed_m_s / mission.sim.vehicle.max_accel_horizontal_m_s2
    seconds = path_m / m.cruise_speed_m_s + len(waypoints) * stop_s
    return path_m, seconds, len(waypoints) // 2, waypoints[-1]


def loop_estimate(
    mission: MissionFile, *, simulate_loop: bool = False
) -> tuple[float, float, str, float] | None:
    """The loop's boundary length [m], its time [s], how it was found, and the share of it
    [s] that checking second looks may take (0 if none is priced); None if unknown.

    Step mode is flown offline (cheap: the polar trackers do little per
    step); the contour follower's loop at its measured rate, :func:`loop_ratio`
    times the perimeter over the speed, unless
    ``simulate_loop`` flies it offline (second looks and all: exact for the
    offline follower, but seconds to a minute of compute).
    """
    from companion.evaluation import path_length_m
    from companion.simulation import SensorTiming, simulate

    m = mission.mission
    if "field" not in mission.sim.model_fields_set:
        return None  # the default field is not this site's
    the_field = field_of(mission)
    beta = mission.beta()
    if beta is None:
        beta = float(the_field.expected(np.asarray(m.start_m)))
    try:  # a coarse grid: the perimeter to a per cent, in a fraction of a second
        truth = the_field.truth_boundary(beta, near_m=m.start_m, spacing_m=coarse_m(the_field))
    except ValueError:
        return None
    perimeter = path_length_m(truth)
    speed_m_s = flown_speed_m_s(mission)
    if make_tracker(mission).mode == "step":
        # every target costs its leg, coming to rest there and the dwell: count
        # them by flying the mission offline (the legs are short: settling rules)
        flown = simulate(mission, score=False)
        legs = [(x, y) for x, y, _ in flown.path]
        loop_s = path_length_m(legs) / speed_m_s + len(legs) * (
            _SETTLE_ALLOWANCE_S + m.sample_dwell_s
        )
        return perimeter, loop_s, f"{m.tracker.method}, flown offline point to point", 0.0
    if simulate_loop:
        # fly it offline with the link's delay, second looks and all
        flown = simulate(mission, score=False, timing=SensorTiming(command_delay_s=_LINK_DELAY_S))
        return perimeter, flown.flight_time_s, f"{m.tracker.method}, flown offline", 0.0
    readings = (m.scale_m or 1.0) / (speed_m_s / mission.sensor.rate_hz)  # in one scale
    loop_s = loop_ratio(readings) * perimeter / speed_m_s
    how = f"the contour follower's measured rate at {readings:.3g} readings a scale length"
    contour = m.tracker.contour
    checking_s = 0.0
    if m.tracker.method == "contour" and contour.second_look and contour.second_look_count:
        mending_s, checking_s, said = _second_looks(mission, truth, perimeter)
        loop_s += mending_s + checking_s
        how += said
    survey = ground_survey_plan(mission, truth)
    if survey is not None:
        loop_s += SURVEY_JOIN_FACTOR * survey.path_m / speed_m_s
        how += f"; then the ground survey, {describe_survey(survey)}"
    return perimeter, loop_s, how + "; --simulate flies it offline", checking_s


def ground_survey_plan(mission: MissionFile, seen_m: FloatArray) -> SurveyPlan | None:
    """The ground survey a contour mission at field scale flies round ``seen_m``, the line
    the detector sees (companion/tracking/ground_survey.py); None where it flies none."""
    m = mission.mission
    view = ground_view(mission)
    if m.tracker.method != "contour" or not m.tracker.contour.ground_survey or view is None:
        return None
    plan = SurveyPlan.round(np.asarray(seen_m, dtype=np.float64), view.kernel)
    return plan if plan.rings_m else None


def loop_ratio(readings_per_scale: float) -> float:
    """The follower's loop time x cruise over the perimeter, by the readings a scale length.

    From :data:`LOOP_RATE_TABLE` (measured: benchmarks/loop_rate.py),
    interpolated between its regimes and held outside them.

    >>> loop_ratio(5.0), loop_ratio(20.0), round(loop_ratio(12.5), 3)
    (1.71, 1.24, 1.475)
    """
    xs, ratios = zip(*LOOP_RATE_TABLE, strict=True)
    return float(np.interp(readings_per_scale, xs, ratios))


def _second_looks(
    mission: MissionFile, truth: FloatArray, perimeter_m: float
) -> tuple[float, float, str]:
    """The contour follower's second looks: the time [s] of those at mouths (which mend a
    cut) and of the others (which check a loop), and what the estimate says of them.

    It flies one at each mouth, up to ``second_look_count``, and on nearly
    every loop longer than two looks ``second_look_check_count`` in all (on a
    loop that passes its checks, a stretch ``second_look_check_ratio`` times
    the median band is found on almost any; the first look goes to the
    widest, a mouth's cut where there is one). Each is priced as a transit across the region
    (its boundary over pi, a circle's diameter) at cruise and the look's
    stretch at ``second_look_speed_fraction`` of it; a look at a mouth narrower than
    the look-ahead re-flies the bay behind it (``_SECOND_LOOK_RATIO`` x the
    bay over cruise), if that is longer.
    """
    m = mission.mission
    contour = m.tracker.contour
    speed_m_s = flown_speed_m_s(mission)
    stretch_m = (
        contour.second_look_lead_m
        + contour.second_look_length_m
        + (m.scale_m or 1.0) * SECOND_LOOK_TAIL_M
    )
    plain_s = perimeter_m / math.pi / speed_m_s
    plain_s += stretch_m / (contour.second_look_speed_fraction * speed_m_s)
    # a boundary shorter than two looks' spans is flown round evenly: no stretch's band
    # stands out (scene-small, 2.8 m round: its widest 1.14x the median; no look flew)
    room = min(contour.second_look_count, int(perimeter_m // (2.0 * stretch_m)))
    mouths = narrow_mouths(truth, contour.lookahead_m, room)
    mending_s = sum(max(plain_s, _SECOND_LOOK_RATIO * bay_m / speed_m_s) for _, bay_m in mouths)
    # the first looks check the loop (the widest stretch: a mouth's cut, where there is one)
    checking = max(0, min(contour.second_look_check_count, room) - len(mouths))
    checking_s = plain_s * checking
    count = len(mouths) + checking
    if not count:
        return 0.0, 0.0, ""
    said = f", and {count} second look{'s' if count > 1 else ''}"
    if mouths:
        widths = " and ".join(f"{w:.2g} m" for w, _ in mouths)
        bays = " and ".join(f"{b:.1f} m" for _, b in mouths)
        said += (
            f", {len(mouths)} of them at {'mouths' if len(mouths) > 1 else 'a mouth'} "
            f"{widths} wide, narrower than the {contour.lookahead_m:g} m look-ahead (the loop "
            f"cuts across; the {bays} of boundary behind re-flown)"
        )
    return mending_s, checking_s, said


def narrow_mouths(
    boundary: FloatArray, narrower_than_m: float, most: int
) -> list[tuple[float, float]]:
    """The narrowest mouths of a closed boundary: (width, the bay's length behind it) [m].

    A mouth is two of the boundary's points closer than ``narrower_than_m``
    whose shorter way round between them is at least ``_MOUTH_DEPTH_RATIO``
    times that: a neck between two lobes, or the entrance to a bay. At most
    ``most`` of them, narrowest first, each with a bay apart from the others'.
    """
    along = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(boundary, axis=0).T))])
    length = float(along[-1])
    if length <= 0.0:
        return []
    s = np.linspace(0.0, length, 400, endpoint=False)
    pts = np.column_stack([np.interp(s, along, boundary[:, i]) for i in (0, 1)])
    width = np.hypot(*(pts[:, None, :] - pts[None, :, :]).transpose(2, 0, 1))
    apart = np.abs(s[:, None] - s[None, :])
    bay = np.minimum(apart, length - apart)
    width[(bay <= 0.0) | (bay < _MOUTH_DEPTH_RATIO * width) | (width >= narrower_than_m)] = np.inf
    found: list[tuple[float, float]] = []
    while len(found) < most and np.isfinite(width).any():
        i, j = np.unravel_index(int(np.argmin(width)), width.shape)
        found.append((float(width[i, j]), float(bay[i, j])))
        # the same bay's other mouths, and pairs astride this one, are the same look
        lo, hi = sorted((int(i), int(j)))
        inside = np.zeros(len(s), dtype=bool)
        if hi - lo <= len(s) // 2:
            inside[lo : hi + 1] = True
        else:
            inside[hi:] = inside[: lo + 1] = True
        for end in (s[i], s[j]):
            gap = np.abs(s - end)
            inside |= np.minimum(gap, length - gap) < _MOUTH_DEPTH_RATIO * narrower_than_m
        width[inside, :] = np.inf
        width[:, inside] = np.inf
    return found


def return_estimate(mission: MissionFile, transit_s: float) -> float:
    """Seconds from the loop's end (near the start) to disarmed on the ground.

    ``rtl``: climb to the return altitude if below it, fly home (the transit,
    ``transit_s``, the other way), descend at the landing speed; ``land``:
    descend where the loop ended. Then the autopilot's wait before it disarms.
    """
    m, vehicle = mission.mission, mission.sim.vehicle
    height_m = m.altitude_m
    seconds = vehicle.disarm_landed_s
    if m.return_action == "rtl":
        seconds += max(vehicle.return_alt_m - height_m, 0.0) / vehicle.max_speed_up_m_s
        height_m = max(height_m, vehicle.return_alt_m)
        seconds += transit_s
    return seconds + height_m / vehicle.land_speed_m_s
