"""What the crews fly instead: the lawnmower over the box they would draw, against the follower.

    python benchmarks/field_lawnmower.py [--missions missions/field-hotspot.yaml ...]
                                         [--spacings 10 20 40 80]

A crew that does not know the region draws its bounding box plus 25 % on
each side and flies lines across it at the spacing surveys use (10 m, 20 m),
at the same height and speed, and contours the map of its readings. Both
are flown offline by the companion's own trackers (``lawnmower`` with its
kriged map, ``contour``), with the same aerial detector and counts, and
scored against the map's own isoline on the ground. "Fits" is one battery
of the simulated vehicle, down to ``mission.failsafes.battery_reserve_fraction``,
for the whole flight: take-off, transit, the survey or loop, return, landing
(each at its speed; ``companion check``'s overheads). Every flight is a task
of the sweep runner (``companion.sweep``, a worker a core unless ``--workers``).
"""

from __future__ import annotations

import argparse
import functools
import math
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from companion.config import MissionFile, load_mission  # noqa: E402
from companion.estimation import signed_area  # noqa: E402
from companion.flight import overheads  # noqa: E402
from companion.simulation import mission_field, simulate, truth_rings  # noqa: E402
from companion.sweep import ClusterSpec, Task, sweep_rows  # noqa: E402
from companion.sweep.deadline import deadline  # noqa: E402


def battery_s(mission: MissionFile) -> float:
    """Seconds of flight on one battery of the simulated vehicle, down to the mission's reserve."""
    v = mission.sim.vehicle
    usable = 1.0 - mission.mission.failsafes.battery_reserve_fraction
    return v.battery_capacity_mah / 1000.0 / v.current_flying_a * 3600.0 * usable


def crews_box(ring) -> tuple[tuple[float, float], tuple[float, float]]:
    lo, hi = ring.min(axis=0), ring.max(axis=0)
    pad = 0.25 * (hi - lo)
    return (float(lo[0] - pad[0]), float(lo[1] - pad[1])), (
        float(hi[0] + pad[0]),
        float(hi[1] + pad[1]),
    )


def crews_survey(mission: MissionFile, ground, spacing_m: float) -> MissionFile:
    """The mission flown as the lawnmower over the crew's box of ``ground``, lines ``spacing_m``
    apart, from the box's corner."""
    m = mission.mission
    box = crews_box(ground)
    lawnmower = m.tracker.lawnmower.model_copy(update={"box_m": box, "line_spacing_m": spacing_m})
    tracker = m.tracker.model_copy(update={"method": "lawnmower", "lawnmower": lawnmower})
    return mission.model_copy(
        update={"mission": m.model_copy(update={"tracker": tracker, "start_m": box[0]})}
    )


def fly(mission: MissionFile, ground) -> dict[str, float | str]:
    result = simulate(mission)
    cost = overheads(mission)
    whole_s = result.flight_time_s + cost.climb_s + cost.transit_s + cost.back_s
    h = math.nan
    if result.estimate_m is not None:
        from companion.evaluation import hausdorff_m

        h = hausdorff_m(result.estimate_m, ground)
    return {
        "outcome": result.status.state.value,
        "path_m": result.path_length_m,
        "flight_s": whole_s,
        "hausdorff_m": h,
        "samples": len(result.path),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--missions",
        nargs="*",
        default=[
            str(ROOT / "missions/field-hotspot.yaml"),
            str(ROOT / "missions/field-plume.yaml"),
        ],
    )
    parser.add_argument("--spacings", nargs="*", type=float, default=[10.0, 20.0, 40.0, 80.0])
    parser.add_argument(
        "--workers", type=int, help="the sweep's worker processes (default: one a core)"
    )
    args = parser.parse_args(argv)
    print(
        "| mission | method | spacing m | outcome | samples | path m | path / follower's | "
        "whole flight s | fits a battery | Hausdorff m | H / R_eq |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    tasks = [
        Task.of_mission(path, method, params=(("spacing_m", spacing),))
        for path in args.missions
        for method, spacing in [("contour", None), *(("lawnmower", sp) for sp in args.spacings)]
    ]
    found = sweep_rows(tasks, lawnmower_task, cluster=ClusterSpec(workers=args.workers))
    by_id = {r["task_id"]: r for r in found}
    for path in args.missions:
        mission, ground = setup(path)
        radius_m = math.sqrt(abs(signed_area(ground)) / math.pi)
        budget_s = battery_s(mission)
        mine = [t for t in tasks if t.mission == path]
        follower = by_id[mine[0].task_id]
        for task in mine:
            r = by_id[task.task_id]
            spacing = dict(task.params)["spacing_m"]
            shown = "-" if spacing is None else f"{spacing:g}"
            fits = "yes" if float(r["flight_s"]) <= budget_s else "no"
            print(
                f"| {Path(path).stem} | {task.method} | {shown} "
                f"| {r['outcome']} | {r['samples']} | "
                f"{float(r['path_m']):.0f} | "
                f"{float(r['path_m']) / float(follower['path_m']):.1f} | "
                f"{float(r['flight_s']):.0f} | {fits} ({budget_s:.0f} s) | "
                f"{float(r['hausdorff_m']):.1f} | {float(r['hausdorff_m']) / radius_m:.3f} |",
                flush=True,
            )
    return 0


@functools.cache
def setup(path: str) -> tuple[MissionFile, Any]:
    """A mission and its isoline on the ground (once per worker)."""
    mission = load_mission(path)
    m = mission.mission
    ground, _ = truth_rings(mission_field(mission), mission.beta(), m.start_m, m.threshold)
    return mission, ground


def lawnmower_task(task: Task, timeout_s: float) -> dict[str, float | str]:
    """The sweep runner's task: the follower, or the lawnmower over the crew's box at one
    line spacing (``task.params``)."""
    mission, ground = setup(task.mission)
    spacing = dict(task.params)["spacing_m"]
    if task.method == "lawnmower":
        mission = crews_survey(mission, ground, spacing)
    with deadline(timeout_s):
        return fly(mission, ground)


if __name__ == "__main__":
    raise SystemExit(main())
