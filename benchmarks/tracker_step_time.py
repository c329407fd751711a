"""Per-step compute time of each tracker variant [microseconds, median].

    python benchmarks/tracker_step_time.py --steps 20000

Feeds each tracker readings of an analytic circular field, restarting it
whenever its loop closes, and times ``tracker.step`` alone (no field, no
I/O): the cost the companion pays on the onboard computer per sample.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time

from companion.config import AcquireConfig, TrackerConfig
from companion.tracking import Measurement, PolarTracker


def reading(xy: tuple[float, float]) -> float:
    return 1000.0 * math.exp(-(xy[0] ** 2 + xy[1] ** 2) / 4.5)


def time_steps(method: str, steps: int) -> list[float]:
    cfg = TrackerConfig(method=method)  # type: ignore[arg-type]
    durations: list[float] = []
    while len(durations) < steps:
        tracker = PolarTracker(cfg, AcquireConfig(), start_m=(2.0, 0.0), reference_m=(0.0, 0.0))
        status = tracker.start()
        t = 0.0
        while status.target is not None and len(durations) < steps:
            xy = status.target.xy_m
            m = Measurement(t, xy, reading(xy))
            start = time.perf_counter_ns()
            status = tracker.step(m)
            durations.append((time.perf_counter_ns() - start) / 1000.0)
            t += 1.0
    return durations


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000)
    args = parser.parse_args(argv)
    print("| tracker | median step [us] | 99th percentile [us] |")
    print("|---|---|---|")
    for method in ("deterministic", "adaptive", "adaptive_ekf"):
        d = sorted(time_steps(method, args.steps))
        p99 = d[int(0.99 * (len(d) - 1))]
        print(f"| {method} | {statistics.median(d):.1f} | {p99:.1f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
