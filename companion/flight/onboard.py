"""``companion fly``: fly a mission on a real autopilot's link and write the crew's files."""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from companion.config import MissionFile
from companion.errors import LinkNotOpened
from companion.flight.over_link import run_flight
from companion.mission.flight_outputs import write_flight_outputs
from companion.mission.outcome import MissionOutcome
from companion.mission.resume import Resumed, resume_flight

__all__ = ["fly", "read_truth", "resume_from"]

FloatArray = NDArray[np.float64]


def read_truth(path: Path) -> FloatArray:
    """A truth polyline CSV (``x_east_m,y_north_m``, as ``fakeautopilot truth`` writes)."""
    with path.open(encoding="utf-8") as fh:
        rows = [r for r in csv.reader(line for line in fh if not line.startswith("#"))]
    if not rows or [c.strip() for c in rows[0][:2]] != ["x_east_m", "y_north_m"]:
        raise ValueError("its first row must be the header x_east_m,y_north_m")
    ring = np.array([r[:2] for r in rows[1:]], dtype=float)
    if len(ring) < 3 or not np.isfinite(ring).all():
        raise ValueError(
            f"{len(ring)} rows of finite x_east_m,y_north_m; a boundary needs 3 or more"
        )
    return ring


def resume_from(mission: MissionFile, out: Path) -> Resumed:
    """The flight recorded in ``out/flight.jsonl``, its tracker rebuilt, to continue.

    Raises `ResumeRefused` (nothing left to fly, or another mission) or
    `ConfigError` (not a flight record) before anything moves.
    """
    return resume_flight(mission, out / "flight.jsonl")


def fly(
    mission: MissionFile,
    url: str,
    out: Path,
    *,
    speedup: float = 1.0,
    truth_m: FloatArray | None = None,
    title: str = "Isoline flight",
    resume: Resumed | None = None,
    live: tuple[str, int] | None = None,
) -> tuple[MissionOutcome, dict[str, Any]]:
    """Fly ``mission`` over the link at ``url`` and write the outputs into ``out``.

    A link on which no autopilot ever spoke is :class:`LinkNotOpened` (exit 2),
    with only ``summary.json`` written to say so: nothing flew, nothing was
    measured, and an empty map would look like a flight. ``resume``: continue
    the flight recorded in ``out`` (:func:`resume_from`). ``live``: the live
    map's (host, port) (`companion.live`).
    """
    outcome = run_flight(mission, url, out, speedup, resume=resume, live=live)
    if outcome.failsafe is not None and outcome.failsafe.kind == "connect":
        if resume is not None:  # the record of the flights before stays, to resume again
            raise LinkNotOpened(f"{outcome.failsafe.message} on {url} (nothing flew)")
        (out / "flight.jsonl").unlink(missing_ok=True)
        link = outcome.counters.get("link", {})
        said = {"outcome": "no_link", "connect": url, "message": outcome.failsafe.message}
        said["link"] = link
        (out / "summary.json").write_text(json.dumps(said, indent=2) + "\n", encoding="utf-8")
        raise LinkNotOpened(f"{outcome.failsafe.message} on {url} (nothing flew){_why(link)}")
    summary, written = write_flight_outputs(out, mission, outcome, truth_m=truth_m, title=title)
    summary["files"] = [str(p) for p in [*written, out / "flight.jsonl"]]
    return outcome, summary


def _why(link: dict[str, Any]) -> str:
    """What the link's signing dropped while no autopilot was found, as a hint; or ''.

    >>> _why({"frames_dropped": {"unsigned": 40, "bad_signature": 0, "replayed": 0}})
    '; signing dropped 40 frames (unsigned 40): does the autopilot sign, with this key?'
    """
    dropped = {k: n for k, n in link.get("frames_dropped", {}).items() if n}
    if not dropped:
        return ""
    each = ", ".join(f"{k} {n}" for k, n in dropped.items())
    total = sum(dropped.values())
    return f"; signing dropped {total} frames ({each}): does the autopilot sign, with this key?"
