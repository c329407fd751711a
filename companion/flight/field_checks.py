"""What in a valid mission would go wrong on its simulated field, before anything flies (pure).

How well one reading places the boundary (:func:`reading_resolution`), where
the mission could fly off its raster map (:func:`map_gap`), and the warnings
``check`` prints (:func:`mission_warnings`): a cruise over the vehicle's
limit, a start that reads background, a threshold over the field's peak.
"""

from __future__ import annotations

import math

import numpy as np

from companion.config import DoseThreshold, MissionFile
from companion.flight.pricing import coarse_m, field_of, simulated_boundary
from companion.mission.geofence import Geofence

__all__ = [
    "UNRESOLVED_SCALES",
    "beta_text",
    "map_gap",
    "mission_warnings",
    "reading_resolution",
]

UNRESOLVED_SCALES = 0.5  # a reading placing the boundary worse than this x scale_m: warned


def reading_resolution(mission: MissionFile) -> tuple[float, float, float] | None:
    """How well one reading places the simulated boundary: (sigma [m], counts, gradient [1/m]).

    A reading of ``N`` counts has ``ln`` error ``1 / sqrt(N)`` (Poisson); over
    a field whose ``ln`` changes by ``g`` a metre across the boundary it
    places the boundary to ``1 / (sqrt(N) g)``. The median round the
    boundary at the threshold; ``N`` is the threshold's counts over one
    period for a sensor in counts per second. None without a simulated field.
    """
    m = mission.mission
    if "field" not in mission.sim.model_fields_set:
        return None
    the_field = field_of(mission)
    found = simulated_boundary(mission)
    if found is None:
        return None
    beta, ring = found
    step_m = 0.01 * (m.scale_m or 1.0)
    points = ring[:: max(1, len(ring) // 40)]
    here = the_field.expected(points)
    east = the_field.expected(points + np.array([step_m, 0.0]))
    north = the_field.expected(points + np.array([0.0, step_m]))
    gradient = float(np.median(np.hypot(np.log(east / here), np.log(north / here)) / step_m))
    counts = beta * mission.sensor.counts_per_unit
    if gradient <= 0 or counts <= 0:
        return None
    return 1.0 / (math.sqrt(counts) * gradient), counts, gradient


def map_gap(mission: MissionFile) -> str | None:
    """Why the mission could fly where its raster map has no cells; None if it cannot.

    Where it could fly: inside the geofence, or without one within twice the
    look-ahead of its simulated boundary. Outside its cells a map is taken
    as its edge value, which is no map at all: ``check`` refuses the file.
    """
    raster = mission.sim.field.raster
    if raster is None:
        return None
    m = mission.mission
    the_field = field_of(mission)
    if m.geofence is not None:
        ring = Geofence.from_config(m.geofence).ring_m()
        where = "inside its geofence"
    else:
        found = simulated_boundary(mission)
        ring = np.asarray([m.start_m]) if found is None else found[1]
        ring = np.vstack(
            [
                ring + 2.0 * m.tracker.contour.lookahead_m * np.array(d)
                for d in ((1, 1), (1, -1), (-1, 1), (-1, -1))
            ]
        )
        where = "round its boundary (it has no geofence)"
    box = (
        float(ring[:, 0].min()),
        float(ring[:, 0].max()),
        float(ring[:, 1].min()),
        float(ring[:, 1].max()),
    )
    if the_field.covers(box):
        return None
    return (
        f"the map {raster.path} does not cover where the mission can fly {where}: x "
        f"{box[0]:.0f}..{box[1]:.0f}, y {box[2]:.0f}..{box[3]:.0f} m; move it with "
        "sim.field.raster.offset_m or fence the mission inside it"
    )


def beta_text(mission: MissionFile) -> str:
    """The threshold as the crew gave it, and as the tracker follows it."""
    m = mission.mission
    beta = mission.beta()
    assert beta is not None
    if isinstance(m.threshold, DoseThreshold):
        return (
            f"{m.threshold} on the ground = {beta:.4g} {mission.sensor.units} at "
            f"{m.altitude_m:g} m (the detector's calibration and height correction)"
        )
    return f"{beta:g}"


def mission_warnings(mission: MissionFile) -> list[str]:
    """What in a valid mission would surprise the crew in flight: each a sentence.

    A cruise speed over the vehicle's limit (the autopilot holds it there);
    with a ``sim.field``: a start where the field reads background, and a
    threshold over the field's peak (no region to find).
    """
    m = mission.mission
    out = []
    limit = mission.sim.vehicle.max_speed_horizontal_m_s
    if m.cruise_speed_m_s > limit:
        out.append(
            f"mission.cruise_speed_m_s {m.cruise_speed_m_s:g} is over the simulated vehicle's "
            f"limit of {limit:g} m/s (sim.vehicle.max_speed_horizontal_m_s): it flies at "
            f"{limit:g} m/s, and a real autopilot holds it to its own (PX4 MPC_XY_VEL_MAX, "
            "ArduPilot WPNAV_SPEED)"
        )
    if "field" not in mission.sim.model_fields_set:
        return out
    from companion.tracking.contour_estimate import COUNT_FLOOR

    the_field = field_of(mission)
    at_start = float(the_field.expected(np.asarray(m.start_m)))
    xs, ys, z = the_field.grid(coarse_m(the_field))
    peak_m = np.array([xs[int(np.argmax(z)) % len(xs)], ys[int(np.argmax(z)) // len(xs)]])
    peak = float(the_field.expected(peak_m))
    if at_start <= COUNT_FLOOR:
        out.append(
            f"the field reads background at mission.start_m {tuple(m.start_m)} "
            f"(expected {at_start:.2g} {mission.sensor.units}; its peak is {peak:.3g} at "
            f"{tuple(round(float(v), 1) for v in peak_m)}): the tracker will "
            "find no gradient to follow and end no_region; start on or near the boundary"
        )
    beta = mission.beta()
    if beta is not None and beta > peak:
        out.append(
            f"mission.threshold {beta_text(mission)} is over the field's peak of {peak:.3g} "
            f"{mission.sensor.units}: there is no region to find (the flight ends no_region)"
        )
    return out
