"""The field-scale missions: accuracy against the ground, path, time, memory and compute.

    python benchmarks/field_scale.py [--missions missions/field-*.yaml] [--starts 10]
        [--mavlink] [--rates HZ [HZ ...]] [--workers N]

For each mission, ``--starts`` starts spread evenly round the map's own
isoline on the ground (the first is the file's ``start_m``), each flown
offline (``companion simulate``'s flight: the same follower, the same
detector, no MAVLink), or with ``--mavlink`` whole through MAVLink against
the fake PX4 in lockstep (take-off to landing, as ``companion demo``; the
compute columns are then empty), and scored:

- the boundary handed over (at field scale the ground model's line, after
  the ground survey: companion/tracking/contour_ground.py): its Hausdorff
  distance to the ground isoline over the region's equivalent radius
  (sqrt(area / pi)), and its 2-sigma band's coverage of the ground isoline;
- the line the follower flew round, the isoline seen (the tracker's
  ``visible_estimate``), to the ground isoline: what was handed over before;
- "footprint": the exact isoline the detector sees from its height against
  the ground's, what a perfect follower of the readings would hand over;
- tracking path over the ground perimeter, and the loop's time over the
  perimeter at cruise;
- the follower's compute per reading (``tracker.step``, wall time on this
  host): median and 99th percentile, the closing (the closing step and the
  estimate handed over, the ground model's fit included) apart, and the
  median of the loop's last 100 readings over its first 100;
- through MAVLink, the whole flight over perimeter / cruise plus take-off,
  transit, return and landing (``companion check``'s overheads);
- the peak resident memory of a worker process (every flight is a task of the
  sweep runner, ``companion.sweep``, a worker a core unless ``--workers``).

``--rates`` flies every mission once per sensor rate given (``sensor.rate_hz``
set, every other key as the file has it; the table's mission column says the
rate): the same mission read more or less often should fly the same way.

Issue 33 asks for band coverage median >= 0.9 and every start >= 0.8, the
Hausdorff distance at most 0.6x the footprint's (median), path and flight
<= 1.1x what they were, a reading's compute median <= 1 ms, closing <= 30 s,
memory <= 1 GB.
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
from companion.simulation import (  # noqa: E402
    band_coverage,
    mission_field,
    simulate,
    truth_rings,
)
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
        self.estimate_s = 0.0  # the estimate handed over, made after the last step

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

    def estimate(self, cfg: Any) -> Any:
        start = time.perf_counter()
        found = self.inner.estimate(cfg)
        self.estimate_s += time.perf_counter() - start
        return found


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
    found = outcome.estimate
    if found is not None:
        row["hausdorff_m"] = hausdorff_m(found.ring_m, ground)
        if found.inner_m is not None and found.outer_m is not None:
            row["coverage"] = band_coverage(ground, found.inner_m, found.outer_m)
        seen = found.ring_m if outcome.visible_m is None else outcome.visible_m
        row["seen_m"] = hausdorff_m(seen, ground)
        row["estimate_from"] = summary.get("estimate_from")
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
        "closing_s": None if tracker.closing_s is None else tracker.closing_s + tracker.estimate_s,
        "growth": statistics.median(tracker.step_s[-100:]) / statistics.median(tracker.step_s[:100])
        if len(tracker.step_s) >= 200
        else math.nan,
    }
    if result.estimate_m is not None:
        row["hausdorff_m"] = hausdorff_m(result.estimate_m, ground)
        row["coverage"] = result.metrics.get("band_coverage", math.nan)
        seen = result.estimate_m if result.visible_m is None else result.visible_m
        row["seen_m"] = hausdorff_m(seen, ground)
        row["estimate_from"] = result.extra.get("estimate_from")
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
        "| mission | start | outcome | samples | R_eq m | handed over | H / R_eq | ratio to "
        "footprint | band coverage | the line seen / R_eq | footprint / R_eq | "
        f"path / perimeter | {time_column} | step median ms | p99 ms | last/first 100 | "
        "closing s |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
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
        seen = r.get("seen_m", math.nan) / R
        foot = r["footprint_m"] / R
        closing = "-" if r["closing_s"] is None else f"{r['closing_s']:.2f}"
        name = Path(task.mission).stem + "".join(f" {k}={v:g}" for k, v in task.overrides)
        print(
            f"| {name} | {task.start_index} ({start[0]:.0f}, {start[1]:.0f}) "
            f"| {r['outcome']} | {r['samples']} | {R:.0f} | {r.get('estimate_from') or '-'} "
            f"| {h:.3f} | {h / foot:.2f} | {r.get('coverage', math.nan):.2f} | {seen:.3f} "
            f"| {foot:.3f} | {r['path_ratio']:.2f} | {r['loop_time_ratio']:.2f} "
            f"| {r['step_median_ms']:.2f} | {r['step_p99_ms']:.1f} | {r['growth']:.2f} "
            f"| {closing} |",
            flush=True,
        )
    peak_mb = max(r["peak_mb"] for r in found)
    print(f"peak resident memory of a worker process: {peak_mb:.0f} MB")
    for name in sorted({t.mission for t in tasks}):
        rows = [r for t, r in zip(tasks, found, strict=True) if t.mission == name]
        done = [r for r in rows if "hausdorff_m" in r]
        if not done:
            print(f"{Path(name).stem}: no start handed over a boundary")
            continue
        ratio = statistics.median(r["hausdorff_m"] / r["footprint_m"] for r in done)
        cover = [r.get("coverage", math.nan) for r in done]
        print(
            f"{Path(name).stem}: {len(done)} of {len(rows)} starts handed over a boundary; "
            f"H / footprint median {ratio:.2f}; band coverage median "
            f"{statistics.median(cover):.2f}, lowest {min(cover):.2f}"
        )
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
