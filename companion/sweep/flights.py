"""One task, flown: offline (``companion simulate``) or through MAVLink (``companion demo``).

Runs on a Dask worker. :func:`fly_task` returns the flight's figures (the
summary's scalars) and where its files went, ``OUT/flights/<task_id>/``; a
flight that raises, or runs past its time, raises here, and the runner
records it and tries once more.

A MAVLink task starts its own fake autopilot, as ``companion demo`` does: a
child process on a loopback port the kernel picked for it (no two tasks on
one host share one), in lockstep with its companion, so the flight is the
same at any speed-up and on any load. The fake is stopped with its process
group when the task ends however it ends, and dies with the worker if the
worker is killed (``companion.flight.fake_autopilot``).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from companion.sweep.deadline import deadline
from companion.sweep.tasks import Task, build_mission

__all__ = ["FlightRun", "figures", "fly_task"]

_SUMMARY_TEXT = ("outcome", "estimate_from", "steering")  # strings kept as columns


class FlightRun:
    """How the tasks of one sweep fly: where their files go, what is written, the speed-up.

    Picklable (it travels to the workers), called with a :class:`Task`.
    """

    def __init__(self, out: Path, *, outputs: str = "files", speedup: float = 50.0) -> None:
        self.out = Path(out).resolve()
        self.outputs = outputs
        self.speedup = speedup

    def __call__(self, task: Task, timeout_s: float) -> dict[str, Any]:
        return fly_task(task, self.out / "flights" / task.task_id, timeout_s, self)


def fly_task(task: Task, out: Path, timeout_s: float, how: FlightRun) -> dict[str, Any]:
    """Fly ``task`` into ``out``; its figures and ``out`` as ``"outputs"``."""
    from companion.flight import FlightLimits, demo, simulate_to
    from companion.simulation import SensorTiming, simulate

    mission = build_mission(task)
    out.mkdir(parents=True, exist_ok=True)
    if task.mode == "mavlink":
        limits = FlightLimits(timeout_s=timeout_s)
        _, summary = demo(
            Path(task.mission),
            mission,
            out,
            flavour=task.flavour,
            speedup=how.speedup,
            unattended=limits,
        )
    else:
        timing = SensorTiming(command_delay_s=task.command_delay_s)
        with deadline(timeout_s):
            if how.outputs == "summary":
                result = simulate(mission, timing=timing)
                summary = {"mission_name": mission.name, **result.summary()}
                text = json.dumps(summary, indent=2, default=_plain)
                (out / "summary.json").write_text(text + "\n", encoding="utf-8")
            else:
                _, summary, _ = simulate_to(Path(task.mission), mission, out, timing=timing)
    return {**figures(summary), "outputs": str(out)}


def figures(summary: dict[str, Any]) -> dict[str, Any]:
    """A summary's figures for the results table: its numbers, and a few words.

    >>> figures({"outcome": "done", "status": "closed", "samples": 81, "quality": {},
    ...          "message": "closed", "second_look": {"looks": 1}})
    {'outcome': 'done', 'samples': 81, 'tracker_state': 'closed', 'second_looks': 1}
    """
    out: dict[str, Any] = {}
    for key, value in summary.items():
        if isinstance(value, bool):
            out[key] = value
        elif isinstance(value, int | float) and not isinstance(value, bool):
            out[key] = float(value) if isinstance(value, float) and math.isnan(value) else value
        elif key in _SUMMARY_TEXT and isinstance(value, str):
            out[key] = value
    if isinstance(summary.get("status"), str):  # the tracker's; a row's status is the task's
        out["tracker_state"] = summary["status"]
    looks = (summary.get("second_look") or {}).get("looks")
    if looks is not None:
        out["second_looks"] = looks
    return out


def _plain(value: Any) -> Any:
    """JSON for numpy's scalars and arrays."""
    return value.tolist() if hasattr(value, "tolist") else str(value)
