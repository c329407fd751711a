"""``companion check``: what a mission will do and cost, and what looks wrong in it, as text.

The figures come from :mod:`companion.flight.pricing` and
:mod:`companion.flight.field_checks`; this module only words them.
"""

from __future__ import annotations

import math

import yaml

from companion.config import DoseThreshold, MissionFile
from companion.flight.field_checks import (
    UNRESOLVED_SCALES,
    beta_text,
    mission_warnings,
    reading_resolution,
)
from companion.flight.height_plan import (
    CONTRAST,
    HeightFigures,
    HeightPlan,
    counts_hold,
    height_figures,
    planned_height,
)
from companion.flight.pricing import (
    CONTOUR_TIME_RATIO,
    flown_speed_m_s,
    loop_estimate,
    overheads,
    return_estimate,
    simulated_home_m,
    survey_estimate,
)
from companion.flight.region_scale import scale_warning

__all__ = ["check"]


def check(mission: MissionFile, *, resolved: bool = False, simulate_loop: bool = False) -> str:
    """What the mission will do and cost, and what looks wrong in it, as text.

    ``resolved`` puts the whole mission, every default filled in, first.
    The loop is priced from its boundary's length in the file's ``sim.field``
    at the follower's measured rate, or with ``simulate_loop`` flown offline
    (slower: seconds on the paper's scenes, a minute on a field 100 m across).
    """
    m = mission.mission
    lines = []
    if resolved:
        lines.append("# resolved mission (every default filled in)")
        lines.append(yaml.safe_dump(mission.model_dump(mode="json"), sort_keys=False).rstrip())
        lines.append("")
    lines.append(f"mission {mission.name or '(unnamed)'}: {m.tracker.label}, {_threshold(mission)}")
    lines.extend(_scale_lines(mission))
    if m.geofence is None:
        lines.append("geofence: none (targets are not limited)")
    elif m.geofence.kind == "circle":
        lines.append(
            f"geofence: circle of {m.geofence.radius_m:g} m around {tuple(m.geofence.center_m)}"
        )
    else:
        lines.append(f"geofence: polygon of {len(m.geofence.vertices_m)} vertices")
    vehicle = mission.sim.vehicle  # PX4's defaults unless the file's sim section says otherwise
    speed_m_s = flown_speed_m_s(mission)
    cost = overheads(mission)
    transit_s, back_s = cost.transit_s, cost.back_s
    lines.append(
        f"take-off: about {cost.climb_s:.0f} s to {m.altitude_m:g} m "
        "(the budget's clock starts after it)"
    )
    home = simulated_home_m(mission)
    lines.append(
        f"transit to the start: about {transit_s:.0f} s, "
        + (
            f"from the simulated vehicle's home {home}"
            if home is not None
            else "from the origin (for a real flight: from wherever the vehicle takes off)"
        )
    )
    loop_s: float | None = None
    checking_s = 0.0  # the checking second looks' share of loop_s [s]
    perimeter = math.nan
    if m.tracker.method == "lawnmower":
        # the survey's length is the box's and the spacing's, whatever the field
        survey_m, loop_s, rows, end_m = survey_estimate(mission)
        # it ends at the box's far corner, not back at the start: home is from there
        back_s = return_estimate(mission, math.dist(end_m, home or (0.0, 0.0)) / speed_m_s)
        lines.append(
            f"survey: {rows} lines {m.tracker.lawnmower.line_spacing_m:g} m apart, "
            f"{survey_m:.0f} m from the start, about {loop_s:.0f} s to fly (cruise, slowing "
            "at each end of a line)"
        )
    elif (loop := loop_estimate(mission, simulate_loop=simulate_loop)) is None:
        line = (
            "loop: its length is unknown until flown (the file's sim.field has no closed "
            "boundary at the threshold near the start: see the warnings)"
            if "field" in mission.sim.model_fields_set
            else "loop: its length is unknown until flown (the file has no sim.field to fly it on)"
        )
        if m.tracker.method == "contour":
            line += (
                f"; plan on about {CONTOUR_TIME_RATIO / speed_m_s:.1f} s per metre of "
                f"boundary at {speed_m_s:g} m/s (the contour follower through MAVLink: "
                "docs/results/contour_mavlink.md)"
            )
        lines.append(line)
    else:
        perimeter, loop_s, how, checking_s = loop
        lines.append(
            f"loop: simulated boundary {perimeter:.1f} m long, about {loop_s:.0f} s to fly "
            f"({how}, {loop_s / (perimeter / speed_m_s):.1f}x perimeter / speed)"
        )
    default = "" if "vehicle" in mission.sim.model_fields_set else " (PX4's default)"
    lines.append(
        f"return and landing ({m.return_action}): about {back_s:.0f} s, descending at "
        f"{vehicle.land_speed_m_s:g} m/s{default}"
    )
    if loop_s is not None:
        total = transit_s + loop_s + back_s
        verdict = "fits in" if total <= m.time_budget_s else "EXCEEDS"
        lines.append(
            f"estimated flight: {total:.0f} s, {verdict} the budget of {m.time_budget_s:g} s"
        )
        if checking_s > 0:
            lines.append(
                f"  of it, second looks to check the loop: about {checking_s:.0f} s (flown where "
                f"a stretch's band is {m.tracker.contour.second_look_check_ratio:g}x the "
                f"median, as on most loops; a loop measured evenly all round flies none: "
                f"{total - checking_s:.0f} s)"
            )
        contour = m.tracker.contour
        if (
            m.tracker.method == "contour"
            and contour.second_look
            and contour.second_look_count
            and math.isfinite(perimeter)
        ):
            # each look: a transit of at most half the loop, then at most
            # second_look_max_fraction of it at second_look_speed_fraction of cruise
            slow_m_s = contour.second_look_speed_fraction * speed_m_s
            look_s = 0.5 * perimeter / speed_m_s
            look_s += contour.second_look_max_fraction * perimeter / slow_m_s
            most = total + contour.second_look_count * look_s
            verdict = "fits in" if most <= m.time_budget_s else "EXCEEDS"
            lines.append(
                f"second looks: up to {contour.second_look_count}, where the loop may have cut "
                f"something off; with all of them at their longest {most:.0f} s, {verdict} "
                "the budget"
            )
    resolution = reading_resolution(mission)
    if resolution is not None:
        sigma_m, counts, gradient = resolution
        lines.append(
            f"readings: each places the boundary to +/- {sigma_m:.3g} m (the median round it: "
            f"{counts:.3g} counts a reading, and the field's log changes {gradient:.3g} a metre "
            f"across it, {100 * gradient:.3g} %/m)"
        )
        scale_m = m.scale_m or 1.0
        if sigma_m > UNRESOLVED_SCALES * scale_m:
            lines.append(
                f"warning: the readings cannot hold this boundary: +/- {sigma_m:.3g} m each is "
                f"over {UNRESOLVED_SCALES:g} x the mission's scale ({scale_m:g} m); the follower "
                "will wander and end suspect. Fly lower or slower, read less often, or carry a "
                "larger detector (the counts a reading), or choose a level where the field is "
                "steeper"
            )
    lines.extend(_height_lines(mission))
    lines.extend(f"warning: {w}" for w in mission_warnings(mission))
    if (far := scale_warning(mission)) is not None:
        lines.append(f"warning: {far}")
    return "\n".join(lines)


def _height_lines(mission: MissionFile) -> list[str]:
    """The footprint's offset, the band expected, the counts, and the height that meets
    ``mission.ground_accuracy_m``, for a dose-rate threshold read through a calibration."""
    m = mission.mission
    here = height_figures(mission, m.altitude_m)
    if here is None:
        return []
    dose = f"{m.threshold} line"
    lines = [f"footprint at {m.altitude_m:g} m: {here.fwhm_m:.0f} m wide (FWHM)"]
    if here.from_field:
        lines[0] += (
            f"; the line seen lies off the ground's {dose} by {here.offset_hausdorff_m:.1f} m "
            f"at most, {here.offset_mean_m:.1f} m on average (measured: the file's sim.field "
            f"seen through the detector's kernel at {m.altitude_m:g} m, against its ground)"
        )
    else:
        why = (
            "the file has no sim.field"
            if here.source == "no sim.field"
            else "the file's sim.field has no closed line at the threshold"
        )
        lines[0] += (
            f"; {why} to measure the offset on: the line seen may lie up to about half of "
            f"it, {here.offset_hausdorff_m:.0f} m, off the ground's {dose} where the ground "
            "changes within a footprint (a figure from the kernel alone)"
        )
    if here.band_m is not None and here.reading_sigma_m is not None:
        readings = here.fwhm_m / (flown_speed_m_s(mission) / mission.sensor.rate_hz)
        lines.append(
            f"band expected: +/- {here.band_m:.1f} m, an estimate from the counts alone (one "
            f"reading places the line to +/- {here.reading_sigma_m:.3g} m, and the "
            f"{readings:.0f} readings over one footprint's width see the same ground: "
            "2 sigma / sqrt of them); the band flown is wider where the footprint hides the "
            "ground (a lobe narrower than it) and is measured in flight, this is not"
        )
    lines.extend(_counts_lines(mission, here))
    plan = planned_height(mission)
    if plan is not None:
        lines.extend(_plan_lines(mission, plan))
    return lines


def _counts_lines(mission: MissionFile, here: HeightFigures) -> list[str]:
    """What the counts at the threshold tell, and a warning where they cannot hold it."""
    speed_m_s = flown_speed_m_s(mission)
    ok, need_s, fastest_m_s = counts_hold(here, speed_m_s)
    over_s = here.fwhm_m / speed_m_s
    said = (
        f"counts: {here.beta_cps:.3g} cps at the threshold, {here.ground_cps:.3g} of them the "
        f"ground's: {need_s:.3g} s of readings tell it from {100 * CONTRAST:g} % either side, "
        f"and one footprint is flown in {over_s:.3g} s at {speed_m_s:g} m/s"
    )
    if ok:
        return [said]
    return [
        said,
        f"warning: the counts at {here.height_m:g} m cannot hold the boundary: one footprint's "
        f"readings do not tell the threshold from {100 * CONTRAST:g} % either side; fly at most "
        f"{fastest_m_s:.2g} m/s, or lower, or carry a larger detector (a RadiaCode-class probe "
        "reads 30-77 cps per uSv/h at 1 m, a 2x2-inch NaI 1,400: sensor.calibration)",
    ]


def _plan_lines(mission: MissionFile, plan: HeightPlan) -> list[str]:
    """The height that meets ``mission.ground_accuracy_m``, and what stops it."""
    m = mission.mission
    floor = (
        f"min_altitude_m {plan.lowest_m:g}"
        if m.min_altitude_m is not None
        else f"altitude_limits.min_m {plan.lowest_m:g}"
    )
    if plan.height_m is None:
        low = plan.at_lowest
        return [
            f"warning: mission.ground_accuracy_m {plan.accuracy_m:g}: no height at or above "
            f"{floor} m meets it: from {plan.lowest_m:g} m the line seen lies "
            f"{low.offset_hausdorff_m:.1f} m off the ground's, its band +/- "
            f"{low.band_m or 0.0:.1f} m; a ground model that deconvolves the footprint may do "
            "better (measure it: companion simulate)"
        ]
    how = (
        "its offset plus its band"
        if plan.at_lowest.from_field
        else "half the footprint's width, a figure from the kernel alone"
    )
    lines = [
        f"height: mission.ground_accuracy_m {plan.accuracy_m:g} is met by the line seen from at "
        f"most {plan.height_m:g} m ({how}; not under {floor} m); the mission flies at "
        f"{m.altitude_m:g} m"
    ]
    if m.altitude_m > plan.height_m + 0.05:
        lines.append(
            f"warning: mission.altitude_m {m.altitude_m:g} is over the {plan.height_m:g} m that "
            f"meets mission.ground_accuracy_m {plan.accuracy_m:g}: the line seen from there is "
            f"off the ground's by up to {height_figures(mission, m.altitude_m).seen_error_m:.1f} m"  # type: ignore[union-attr]
        )
    planned = height_figures(mission, plan.height_m)
    if planned is not None and planned.height_m != m.altitude_m:
        speed_m_s = flown_speed_m_s(mission)
        if not counts_hold(planned, speed_m_s)[0]:
            lines.extend(_counts_lines(mission, planned)[1:])
    return lines


def _scale_lines(mission: MissionFile) -> list[str]:
    """What ``mission.scale_m`` is and the defaults it sized, for this mission's tracker."""
    m = mission.mission
    s = m.scale_m or 1.0
    if not mission.derived:
        return [f"scale: the paper's defaults (s {s:g}: {mission.scale_why or 'given'})"]
    method = m.tracker.method
    sections = {"mission", f"mission.tracker.{method}"}  # the mission's own, and its tracker's
    if method not in ("contour", "lawnmower"):  # the paper's polar trackers
        sections |= {"mission.tracker", "mission.acquire"}
        if method == "adaptive_ekf":
            sections.add("mission.tracker.ekf")
    out = [
        f"scale: every default length follows s {s:.3g} ({mission.scale_why}); "
        "the file's own keys win, and mission.scale_m (about a third of the region's "
        "width) sets s"
    ]
    out.extend(
        f"  {d.key.removeprefix('mission.')} {_number(d.value)}  ({d.why})"
        for d in mission.derived
        if d.key.rpartition(".")[0] in sections
    )
    return out


def _number(value: float) -> str:
    """A derived value as a person reads it: 15,000 not 1.5e+04, 0.24 not 0.24000000001."""
    return f"{value:,.0f}" if abs(value) >= 1000 else f"{value:.3g}"


def _threshold(mission: MissionFile) -> str:
    if mission.mission.threshold == "start":
        return "threshold: the first reading at the start (beta = z(x0))"
    if isinstance(mission.mission.threshold, DoseThreshold):
        return f"threshold {beta_text(mission)}"
    return f"threshold {beta_text(mission)} {mission.sensor.units}"
