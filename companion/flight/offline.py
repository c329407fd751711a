"""``companion simulate``: fly a mission offline, no MAVLink, and write its files."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from companion.config import MissionConfig, MissionFile
from companion.mission.flight_outputs import mission_output_args
from companion.mission.record import utc_now

if TYPE_CHECKING:
    from companion.simulation import SensorTiming, SimulationResult

__all__ = ["simulate_to"]


def _estimate_label(summary: dict[str, Any], m: MissionConfig) -> str:
    """What the estimate is, for a plot's title: the ground model's line; the fit, or the
    field model's level set; for the lawnmower, the level set of its map."""
    if summary.get("estimate_from") == "ground model":
        return "the ground model's line (the footprint deconvolved)"
    if m.tracker.method == "lawnmower":
        how = m.tracker.lawnmower.interpolation
        return f"level set of the {'kriged' if how == 'kriging' else how} map"
    looks = summary.get("second_look", {}).get("looks", 0)
    after = f" after {looks} second look{'s' if looks > 1 else ''}" if looks else ""
    if summary.get("estimate_from") == "level set":
        return f"field model's level set{after}"
    return f"{m.estimator.method} fit{after}"


def simulate_to(
    mission_path: Path, mission: MissionFile, out: Path, *, timing: SensorTiming | None = None
) -> tuple[SimulationResult, dict[str, Any], list[Path]]:
    """Fly ``mission`` offline (``companion simulate``), write its files into ``out``.

    ``timing``: the sensor's and the link's (``SensorTiming``), continuous
    trackers only. Returns the result, the summary written and the files.
    """
    from companion.outputs import write_outputs
    from companion.simulation import map_grid, mission_field, simulate

    m = mission.mission
    utc_start = utc_now()
    result = simulate(mission, timing=timing)
    summary = {"mission_name": mission.name, **result.summary()}
    summary["mission"] = str(mission_path)
    summary["utc_start"], summary["utc_end"] = utc_start, utc_now()
    times = [t for t, _ in result.delta_theta]  # each reading's, in continuous mode
    rows = [(t, "", m.altitude_m) for t in times] if len(times) == len(result.path) else None
    grid, label = map_grid(mission_field(mission))
    band = (
        None
        if result.inner_m is None or result.outer_m is None
        else (
            result.inner_m,
            result.outer_m,
        )
    )
    written = write_outputs(
        out,
        **mission_output_args(mission),
        summary=summary,
        path=result.path,
        estimate_m=result.estimate_m,
        truth_m=result.truth_m,
        field_grid=grid,
        field_label=label,
        reference_m=result.reference_m,
        band_m=band,
        partial=result.partial,
        title=f"{mission_path.name}: {m.tracker.label} + {_estimate_label(summary, m)}",
        home_m=mission.sim.vehicle.home_m,
        path_rows=rows,
        visible_m=result.visible_m,
    )
    return result, summary, written
