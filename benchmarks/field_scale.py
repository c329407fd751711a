"""The field-scale missions: accuracy against the ground, path, time, memory and compute.

    python benchmarks/field_scale.py [--missions missions/field-*.yaml] [--starts 10]
        [--mavlink] [--rates HZ [HZ ...]] [--workers N]

For each mission, ``--starts`` starts spread evenly round the map's own
isoline on the ground (the first is the file's ``start_m``), each flown
offline (``companion simulate``'s flight: the same follower, the same
detector, no MAVLink), or with ``--mavlink`` whole through MAVLink against
the fake PX4 in lockstep (take-off to landing, as ``companion demo``; the
compute columns are then empty), and scored:

- Hausdorff to the ground isoline over the region's equivalent radius
  (sqrt(area / pi)), and to the isoline the detector sees from its height
  (the footprint's share of the error is the distance between the two);
- tracking path over the ground perimeter, and the loop's time over the
  perimeter at cruise;
- the follower's compute per reading (``tracker.step``, wall time on this
  host): median and 99th percentile, the closing step (the one-off estimate)
  apart, and the median of the loop's last 100 readings over its first 100;
- through MAVLink, the whole flight over perimeter / cruise plus take-off,
  transit, return and landing (``companion check``'s overheads);
- the peak resident memory of a worker process (every flight is a task of the
  sweep runner, ``companion.sweep``, a worker a core unless ``--workers``).

``--rates`` flies every mission once per sensor rate given (``sensor.rate_hz``
set, every other key as the file has it; the table's mission column says the
rate): the same mission read more or less often should fly the same way.

Issue 20 asks for Hausdorff <= 3 % of R_eq, path and flight <= 1.3x,
compute median <= 1 ms and p99 <= 10 ms growing < 2x, memory <= 1 GB.
"""

from __future__ import annotations

import argparse
import asyncio
import glob
import math
import resource
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from companion.config import MissionFile, load_mission  # noqa: E402
from companion.estimation import signed_area  # noqa: E402
from companion.evaluation import hausdorff_m, path_length_m  # noqa: E402
from companion.flight import overheads  # noqa: E402
from companion.mavlink.clock import AutopilotClock  # noqa: E402
from companion.mavlink.connection import MavLink  # noqa: E402
from companion.mission.record import FlightRecord  # noqa: E402
from companion.mission.runner import MissionOutcome, MissionRunner  # noqa: E402
from companion.simulation import mission_field, simulate, truth_rings  # noqa: E402
from companion.sweep import ClusterSpec, Task, sweep_rows  # noqa: E402
from companion.sweep.deadline import deadline  # noqa: E402
from companion.sweep.tasks import build_mission  # noqa: E402
from companion.tracking.base import make_tracker  # noqa: E402
from companion.tracking.records import Measurement, TrackerStatus  # noqa: E402
from fakeautopilot.modes import Flavour  # noqa: E402
from fakeautopilot.server import FakeAutopilot  # noqa: E402


class TimedTracker:
    """A tracker whose every ``step`` is timed (wall, this host)."""

    def __init__(self, inner: Any) -> None:
        self.inner = inner
        self.step_s: list[float] = []
        self.closing_s: float | None = None

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)

    def step(self, m: Measurement) -> TrackerStatus:
        start = time.perf_counter()
        status = self.inner.step(m)
        elapsed = time.perf_counter() - start
        if status.state.terminal and self.closing_s is None:
            self.closing_s = elapsed  # the closure's checks and estimate: reported apart
        else:
            self.step_s.append(elapsed)
        return status


def starts_round(ring: np.ndarray, count: int, first: tuple[float, float]) -> list[tuple]:
    """``count`` points evenly round ``ring`` by arc length, from its point nearest ``first``."""
    i0 = int(np.argmin(np.hypot(*(ring - np.asarray(first)).T)))
    ring = np.roll(ring[:-1], -i0, axis=0)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(ring, axis=0).T))])
    picks = np.searchsorted(s, np.arange(count) * s[-1] / count)
    return [first] + [tuple(float(v) for v in ring[i]) for i in picks[1:]]


async def fly_mavlink(mission: MissionFile, speedup: float = 50.0) -> MissionOutcome:
    """The whole mission through MAVLink against the fake PX4, in lockstep (as ``demo``)."""
    from companion.config import load_sim_mission

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "mission.yaml"
        path.write_text(yaml.safe_dump(mission.model_dump(mode="json"), sort_keys=False))
        url = "udpin:127.0.0.1:0"
        async with FakeAutopilot(
            load_sim_mission(path), flavour=Flavour.PX4, listen=[url], speedup=speedup,
            lockstep=True,
        ) as fake:  # fmt: skip
            _, port = fake.address(url)
            clock = AutopilotClock(speedup, lockstep=True)
            async with MavLink.from_url(f"udpout:127.0.0.1:{port}", clock=clock) as link:
                with FlightRecord(Path(tmp) / "flight.jsonl") as record:
                    runner = MissionRunner(
                        mission, link, record, say=lambda line: None, lockstep=True
                    )
                    return await runner.run()


def fly_through_mavlink(mission: MissionFile, start: tuple[float, float]) -> dict[str, Any]:
    m = mission.mission.model_copy(update={"start_m": start})
    mission = mission.model_copy(update={"mission": m})
    outcome = asyncio.run(fly_mavlink(mission))
    rings = truth_rings(mission_field(mission), mission.beta(), start, m.threshold)
    assert rings is not None
    ground, visible = rings
    radius_m = math.sqrt(abs(signed_area(ground)) / math.pi)
    perimeter_m = path_length_m(ground)
    cost = overheads(mission)
    summary = outcome.summary()
    row: dict[str, Any] = {
        "outcome": summary["outcome"],
        "samples": len(outcome.path),
        "radius_m": radius_m,
        "perimeter_m": perimeter_m,
        "footprint_m": hausdorff_m(visible, ground),
        "path_ratio": summary["tracked_path_length_m"] / perimeter_m,
        "loop_time_ratio": (outcome.flight_time_s + cost.climb_s)
        / (perimeter_m / m.cruise_speed_m_s + cost.climb_s + cost.transit_s + cost.back_s),
        "step_median_ms": math.nan,
        "step_p99_ms": math.nan,
        "closing_s": None,
        "growth": math.nan,
    }
    if outcome.estimate is not None:
        row["hausdorff_m"] = hausdorff_m(outcome.estimate.ring_m, ground)
        row["hausdorff_visible_m"] = hausdorff_m(outcome.estimate.ring_m, visible)
    return row


def fly(mission: MissionFile, start: tuple[float, float]) -> dict[str, Any]:
    m = mission.mission.model_copy(update={"start_m": start})
    mission = mission.model_copy(update={"mission": m})
    tracker = TimedTracker(make_tracker(mission))
    result = simulate(mission, tracker=tracker)  # type: ignore[arg-type]
    rings = truth_rings(mission_field(mission), mission.beta(), start, m.threshold)
    assert rings is not None
    ground, visible = rings
    radius_m = math.sqrt(abs(signed_area(ground)) / math.pi)
    perimeter_m = path_length_m(ground)
    row: dict[str, Any] = {
        "outcome": result.status.state.value,
        "samples": len(result.path),
        "radius_m": radius_m,
        "perimeter_m": perimeter_m,
        "footprint_m": hausdorff_m(visible, ground),
        "path_ratio": result.path_length_m / perimeter_m,
        "loop_time_ratio": result.flight_time_s / (perimeter_m / m.cruise_speed_m_s),
        "step_median_ms": 1e3 * statistics.median(tracker.step_s),
        "step_p99_ms": 1e3 * float(np.percentile(tracker.step_s, 99)),
        "closing_s": tracker.closing_s,
        "growth": statistics.median(tracker.step_s[-100:]) / statistics.median(tracker.step_s[:100])
        if len(tracker.step_s) >= 200
        else math.nan,
    }
    if result.estimate_m is not None:
        row["hausdorff_m"] = hausdorff_m(result.estimate_m, ground)
        row["hausdorff_visible_m"] = hausdorff_m(result.estimate_m, visible)
    return row


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--missions", nargs="*", default=sorted(glob.glob(str(ROOT / "missions/field-*.yaml")))
    )
    parser.add_argument("--starts", type=int, default=10)
    parser.add_argument("--mavlink", action="store_true", help="fly through MAVLink, whole")
    parser.add_argument(
        "--rates", type=float, nargs="*", help="fly each mission at each sensor rate [Hz]"
    )
    parser.add_argument(
        "--workers", type=int, help="the sweep's worker processes (default: one a core)"
    )
    args = parser.parse_args(argv)
    time_column = "whole flight ratio" if args.mavlink else "loop time ratio"
    print(
        "| mission | start | outcome | samples | R_eq m | H ground / R_eq | H visible / R_eq | "
        f"footprint / R_eq | path / perimeter | {time_column} | step median ms | p99 ms | "
        "last/first 100 | closing s |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    tasks = []
    for path in args.missions:
        mission = load_mission(path)
        f = mission_field(mission)
        ground, _ = truth_rings(
            f, mission.beta(), mission.mission.start_m, mission.mission.threshold
        )
        starts = starts_round(ground, args.starts, mission.mission.start_m)
        mode = "mavlink" if args.mavlink else "offline"
        rates: list[float | None] = list(args.rates) if args.rates else [None]
        tasks += [
            Task.of_mission(path, mission.mission.tracker.method, start_index=i, start_m=start,
                            mode=mode,
                            overrides=() if rate is None else (("sensor.rate_hz", rate),))
            for rate in rates
            for i, start in enumerate(starts)
        ]  # fmt: skip
    found = sweep_rows(tasks, field_task, cluster=ClusterSpec(workers=args.workers))
    for task, r in zip(tasks, found, strict=True):
        start, R = task.start_m, r["radius_m"]
        assert start is not None
        h = r.get("hausdorff_m", math.nan) / R
        hv = r.get("hausdorff_visible_m", math.nan) / R
        closing = "-" if r["closing_s"] is None else f"{r['closing_s']:.2f}"
        name = Path(task.mission).stem + "".join(f" {k}={v:g}" for k, v in task.overrides)
        print(
            f"| {name} | {task.start_index} ({start[0]:.0f}, {start[1]:.0f}) "
            f"| {r['outcome']} | {r['samples']} | {R:.0f} | {h:.3f} | {hv:.3f} "
            f"| {r['footprint_m'] / R:.3f} | {r['path_ratio']:.2f} | {r['loop_time_ratio']:.2f} "
            f"| {r['step_median_ms']:.2f} | {r['step_p99_ms']:.1f} | {r['growth']:.2f} "
            f"| {closing} |",
            flush=True,
        )
    peak_mb = max(r["peak_mb"] for r in found)
    print(f"peak resident memory of a worker process: {peak_mb:.0f} MB")
    return 0


def field_task(task: Task, timeout_s: float) -> dict[str, Any]:
    """The sweep runner's task: one start of one mission, offline or through MAVLink; its row
    and the worker's peak resident memory so far [MB]."""
    mission = build_mission(task)  # the file, with the task's overrides
    assert task.start_m is not None
    if task.mode == "mavlink":
        row = fly_through_mavlink(mission, task.start_m)
    else:
        with deadline(timeout_s):
            row = fly(mission, task.start_m)
    return {**row, "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0}


if __name__ == "__main__":
    raise SystemExit(main())
