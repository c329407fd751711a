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
from companion.flight.pricing import (
    CONTOUR_TIME_RATIO,
    flown_speed_m_s,
    loop_estimate,
    overheads,
    return_estimate,
    simulated_home_m,
    survey_estimate,
)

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
        line = "loop: its length is unknown until flown (the file has no sim.field to fly it on)"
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
    lines.extend(f"warning: {w}" for w in mission_warnings(mission))
    return "\n".join(lines)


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
