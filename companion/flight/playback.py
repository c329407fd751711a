"""``companion replay``: re-run the tracker and the estimation from a flight record."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from companion.config import ConfigError, MissionFile, format_validation_error
from companion.mission.flight_outputs import (
    EstimateOutputs,
    estimate_details,
    estimate_outputs,
    mission_output_args,
    position_band_m,
)
from companion.mission.record import measurement_of, read_records
from companion.mission.resume import read_flight
from companion.tracking.base import make_tracker
from companion.tracking.verify import judged_estimate, outcome_label

__all__ = ["Replayed", "replay", "replay_record"]


def replay(flight: Path, out: Path) -> dict[str, Any]:
    """Re-run the tracker and the estimation from a flight record; write the outputs."""
    from companion.outputs import write_outputs

    r = replay_record(flight)
    write_outputs(
        out,
        **mission_output_args(r.mission),
        summary=r.summary,
        path=r.path,
        estimate_m=r.shown.ring_m,
        reference_m=r.reference_m,
        band_m=r.shown.band_m,
        partial=r.shown.partial,
        title=r.shown.title,
        home_m=r.home_m,
        path_rows=r.rows,
    )
    return r.summary


@dataclass(frozen=True)
class Replayed:
    """What `replay_record` made of a flight record, for `replay` to write."""

    mission: MissionFile
    summary: dict[str, Any]
    path: list[tuple[float, float, float]]
    rows: list[tuple[float, str, float]]
    reference_m: tuple[float, float] | None
    shown: EstimateOutputs  # the ring, band, partial line and title the files show
    home_m: tuple[float, float] | None


_EARTH_M = 2.0e7  # [m]: half the Earth's circumference, the farthest a local x or y can be


def replay_record(flight: Path) -> Replayed:
    """Re-run the tracker and the estimation from a flight record (no files written).

    Raises
    ------
    ConfigError
        The file cannot be read, or is not a flight record (the message names
        the file, and the record at fault).
    """
    try:
        records = [r for r in read_records(flight) if isinstance(r, dict)]
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(flight, "", f"cannot read it: {exc}") from exc
    head = next((r for r in records if r.get("kind") == "mission"), None)
    if head is None:
        raise ConfigError(flight, "", "no mission record: not a flight.jsonl")
    try:
        mission = MissionFile.model_validate(head.get("mission"))
    except ValidationError as exc:
        raise format_validation_error(flight, exc) from exc
    tracker = make_tracker(mission)
    status = tracker.start()
    path, rows = [], []
    for i, r in enumerate(records):
        if r.get("kind") != "measurement":
            continue
        m = measurement_of(r, flight, i)
        low, high = mission.sensor.valid_range
        if not (
            all(math.isfinite(v) for v in (m.t, *m.xy_m))
            and max(map(abs, m.xy_m)) <= _EARTH_M
            and low <= m.value <= high
        ):  # not a reading the flight's intake would have taken, nor a place on Earth
            raise ConfigError(
                flight,
                f"record {i + 1}",
                f"a measurement with t or xy_m not finite, xy_m off the Earth, or a value "
                f"outside sensor.valid_range {list(mission.sensor.valid_range)}: {r}",
            )
        path.append((m.xy_m[0], m.xy_m[1], m.value))
        rows.append((m.t, str(r.get("utc", "")), mission.mission.altitude_m))
        status = tracker.step(m)
    estimate = tracker.estimate(mission.mission.estimator)
    # the autopilot's position accuracy, as the flight's end record has it
    end = next((r for r in reversed(records) if r.get("kind") == "end"), {})
    # judged as the flight judged it, its band as written
    widen_by_m = position_band_m(mission, end.get("position_accuracy_m"))
    estimate, quality, partial = judged_estimate(tracker, estimate, widen_by_m=widen_by_m)
    summary: dict[str, Any] = {
        "mission_name": mission.name,
        "utc_start": end.get("utc_start", ""),
        "utc_end": end.get("utc_end", ""),
        "replayed_from": str(flight),
        "method": mission.mission.tracker.method,
        "outcome": outcome_label(status.state, quality, closed_boundary=estimate is not None),
        "quality": quality,
        "status": status.state.value,
        "beta": tracker.beta,
        "reference_m": None if tracker.reference_m is None else list(tracker.reference_m),
        "samples": len(path),
    }
    summary.update(estimate_details(tracker))
    summary["position_accuracy_m"] = end.get("position_accuracy_m")
    parts = read_flight(flight).parts  # a mission flown in parts: each one's figures
    if len(parts) > 1:
        summary["parts"] = [p.summary() for p in parts]
        summary["utc_start"] = parts[0].utc_start or summary["utc_start"]
    shown = estimate_outputs(mission, estimate, partial, summary, f"replay of {flight}")
    home = None if end.get("home_m") is None else tuple(end["home_m"])
    return Replayed(mission, summary, path, rows, tracker.reference_m, shown, home)
