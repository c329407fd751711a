"""The contour follower's loop, flown offline, over the perimeter ``check`` prices it from.

    python benchmarks/loop_rate.py [--missions missions/*.yaml]

For each bundled mission whose tracker is the contour follower: the
perimeter ``companion check`` prices (the simulated boundary through the
start, the line the detector sees, on check's coarse grid), the mission's
scale ``s`` over it, and the loop flown offline with the link's delay
(``SensorTiming(command_delay_s=0.1)``, as ``check --simulate``): its time
until the first closure (``loop``, the second looks apart, which ``check``
prices on their own) times the cruise, over the perimeter. The table it
prints is what ``companion/flight/pricing.py``'s ``LOOP_RATE_TABLE`` holds,
keyed by the readings in one scale length (``s`` over cruise / sensor rate),
which, not ``s`` over the perimeter, separates the loops' rates (issue 33,
item 6): re-run it when the follower changes. About 5 minutes.
"""

from __future__ import annotations

import argparse
import glob
import math
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from companion.config import load_mission  # noqa: E402
from companion.evaluation import path_length_m  # noqa: E402
from companion.flight.pricing import flown_speed_m_s, simulated_boundary  # noqa: E402
from companion.simulation import SensorTiming, simulate  # noqa: E402


def measure(path: str) -> dict[str, float] | None:
    """One mission's figures; None where it is not the contour follower or has no boundary."""
    mission = load_mission(path)
    if mission.mission.tracker.method != "contour" or "field" not in mission.sim.model_fields_set:
        return None
    found = simulated_boundary(mission)
    if found is None:
        return None
    perimeter = path_length_m(found[1])
    speed = flown_speed_m_s(mission)
    wall = time.perf_counter()
    result = simulate(mission, score=False, timing=SensorTiming(command_delay_s=0.1))
    wall = time.perf_counter() - wall
    times = [t for t, _ in result.delta_theta]
    stretches = result.extra.get("second_look", {}).get("stretches", [])
    first = min([s["first_reading"] for s in stretches if "first_reading" in s] or [len(times)])
    loop_s = times[min(first, len(times)) - 1] - times[0] if len(times) > 1 else math.nan
    return {
        "readings_per_s": (mission.mission.scale_m or 1.0) / (speed / mission.sensor.rate_hz),
        "s_over_perimeter": (mission.mission.scale_m or 1.0) / perimeter,
        "perimeter_m": perimeter,
        "loop_ratio": loop_s * speed / perimeter,
        "whole_ratio": result.flight_time_s * speed / perimeter,
        "status": result.status.state.value,  # type: ignore[dict-item]
        "wall_s": wall,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    every = sorted(glob.glob(str(ROOT / "missions/*.yaml")))
    parser.add_argument("--missions", nargs="*", default=every)
    args = parser.parse_args()
    print("mission  readings/s  s/perimeter  perimeter_m  loop_ratio  whole_ratio  status  wall_s")
    rows = []
    for path in args.missions:
        row = measure(path)
        if row is None:
            continue
        rows.append((row["readings_per_s"], row["loop_ratio"]))
        print(
            f"{Path(path).stem}  {row['readings_per_s']:.3g}  {row['s_over_perimeter']:.3f}  "
            f"{row['perimeter_m']:.1f}  "
            f"{row['loop_ratio']:.2f}  {row['whole_ratio']:.2f}  {row['status']}  "
            f"{row['wall_s']:.0f}",
            flush=True,
        )
    print("(readings a scale length, loop time x cruise / perimeter), sorted:")
    for x, r in sorted(rows):
        print(f"    ({x:.3g}, {r:.2f})")
    print("pricing.LOOP_RATE_TABLE holds each regime's median (a loop that did not close left out)")


if __name__ == "__main__":
    main()
