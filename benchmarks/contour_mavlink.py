"""The contour follower flown through MAVLink against the fake autopilot, every scene.

    python benchmarks/contour_mavlink.py --runs 10 [--flavour px4] [--speedup 20] [--json FILE]
        [--steering intercept|pursuit] [--scenes NAME,...]
    python benchmarks/contour_mavlink.py --check FILE [FILE ...]

The same scenes and random starts as ``benchmarks/compare.py`` (seeded the
same way), but each start is a whole mission: the fake autopilot serves UDP
on loopback in this process, the mission runner takes off, transits, tracks,
estimates and lands. Prints, per scene, the Hausdorff distance (mean +/- std),
path length over the true perimeter (tracking only: from the start x0 to the
loop's end), the tracking time over perimeter / cruise speed (from the
``acquire`` phase to ``estimate``, from the flight record, with the tracker's
compute counted at 1x: at 20x a 1 s computation stalls the flight for 20 s), the rest of the
flight (transit, estimate, return, landing), and how many flights ended with
a boundary.

The issue's time target, "flight time within 1.3x of (true perimeter / cruise
speed) plus take-off, transit and landing", reads two ways, and both are
printed: the tracking time over perimeter / cruise (the take-off, transit and
landing left out of both), and the whole flight from the take-off over
perimeter / cruise plus the take-off, transit, return and landing that
``companion check`` prices (``companion.flight.overheads``), every compute
counted at 1x.

After the table it checks the run against issue 5's targets (`TARGETS`):
each scene's mean Hausdorff distance against its bound, and the path and
both readings of the time against 1.3x. ``--check`` does that for runs
already flown, from their ``--json`` files, without flying, and says in
how many of them each target held.

Every mission is a task of the sweep runner (``companion.sweep``), its fake
autopilot in the worker on a port the kernel picks. One worker unless
``--workers``: these flights are not in lockstep, so each needs a free core,
or its companion falls behind the fake and flies another flight (on this
2-core host beside other work, 2 workers flew paper 2 at path / perimeter 4.0
where 1 flew 2.9 and an idle host 1.5).
"""

from __future__ import annotations

import argparse
import asyncio
import functools
import json
import math
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, get_args

import numpy as np
import yaml
from compare import SCENES, configure  # the sibling script: same scenes, same starts

from companion.config import MissionFile, Steering, load_mission, load_sim_mission
from companion.evaluation import hausdorff_m, path_length_m
from companion.flight import overheads
from companion.mavlink.clock import AutopilotClock
from companion.mavlink.connection import MavLink
from companion.mission.record import FlightRecord
from companion.mission.runner import MissionOutcome, MissionRunner
from companion.simulation import random_starts
from companion.sweep import ClusterSpec, Task, sweep_rows
from companion.tracking.contour import PLANNED_AT_EDGE
from fakeautopilot.field import RadiationField
from fakeautopilot.modes import Flavour
from fakeautopilot.server import FakeAutopilot


async def fly(mission: MissionFile, flavour: Flavour, speedup: float, tmp: Path) -> MissionOutcome:
    path = tmp / "mission.yaml"
    path.write_text(yaml.safe_dump(mission.model_dump(mode="json")))
    url = "udpin:127.0.0.1:0"
    async with FakeAutopilot(
        load_sim_mission(path), flavour=flavour, listen=[url], speedup=speedup
    ) as fake:
        _, port = fake.address(url)
        async with MavLink.from_url(
            f"udpout:127.0.0.1:{port}", clock=AutopilotClock(speedup)
        ) as link:
            with FlightRecord(tmp / "flight.jsonl") as record:
                return await MissionRunner(mission, link, record, say=lambda line: None).run()


def phase_times(record: Path) -> dict[str, float]:
    """When each phase began [s, the companion's clock], from the flight record."""
    out: dict[str, float] = {}
    for line in record.read_text().splitlines():
        entry = json.loads(line)
        if entry["kind"] == "phase":
            out.setdefault(entry["phase"], entry["t"])
    return out


def tracking_time_s(outcome: MissionOutcome, phases: dict[str, float], speedup: float) -> float:
    """Time from the ``acquire`` phase to ``estimate`` (or to the last phase), as in real time.

    The tracker's compute stalls the flight k times longer at speed-up k than it
    would at 1x: that excess is taken out.
    """
    end = phases.get("estimate", max(phases.values(), default=0.0))
    flown_s = end - phases.get("acquire", end)
    stall_s = outcome.counters.get("step_compute_s", 0.0) * (1.0 - 1.0 / speedup)
    return max(flown_s - stall_s, 0.0)


def whole_flight_s(outcome: MissionOutcome, phases: dict[str, float], speedup: float) -> float:
    """From the take-off to the end of the mission, as in real time.

    ``flight_time_s`` runs from the end of the climb; the climb is added back.
    Every compute, the tracker's and the estimate's, is counted at 1x.
    """
    climb_s = phases.get("transit", 0.0) - phases.get("takeoff", phases.get("transit", 0.0))
    stall_s = outcome.counters.get("compute_s", 0.0) * (1.0 - 1.0 / speedup)
    return max(climb_s + outcome.flight_time_s - stall_s, 0.0)


def score(
    outcome: MissionOutcome,
    mission: MissionFile,
    the_field: RadiationField,
    start: tuple[float, float],
    phases: dict[str, float],
    speedup: float,
) -> dict[str, float] | None:
    if outcome.estimate is None or outcome.beta is None or "estimate" not in phases:
        return None  # no boundary, or the mission ended before its estimate phase
    truth = the_field.truth_boundary(outcome.beta, near_m=start)
    tracked = [(x, y) for x, y, _ in outcome.path]
    perimeter = path_length_m(truth)
    loop_s = perimeter / mission.mission.cruise_speed_m_s
    cost = overheads(mission)
    flown_s = phases["estimate"] - phases["acquire"]
    tracking_s = tracking_time_s(outcome, phases, speedup)
    look = outcome.counters.get("second_look", {})
    whole_s = whole_flight_s(outcome, phases, speedup)
    ideal_s = loop_s + cost.climb_s + cost.transit_s + cost.back_s
    return {
        "hausdorff_m": hausdorff_m(outcome.estimate.ring_m, truth),
        "path_ratio": path_length_m(tracked) / perimeter,
        "tracking_time_ratio": tracking_s / loop_s,
        "whole_flight_ratio": whole_s / ideal_s,
        # the parts of the two time ratios (since session 13), for
        # benchmarks/time_bound.py: perimeter / cruise, the tracking, the
        # whole flight and the ideal one, all as at 1x [s]
        "loop_s": loop_s,
        "tracking_s": tracking_s,
        "whole_flight_s": whole_s,
        "ideal_flight_s": ideal_s,
        "other_time_s": outcome.flight_time_s - flown_s,
        "flight_time_s": outcome.flight_time_s,
        "second_looks": float(look.get("looks", 0)),
        # of them, planned on the level set closed along the grid's edge
        "second_looks_at_edge": float(
            sum(x.get("planned_on") == PLANNED_AT_EDGE for x in look.get("stretches", []))
        ),
        "level_set": float(outcome.counters.get("estimate_from") == "level set"),
    }


# Issue 5's targets for the mean of 10 starts through MAVLink: Hausdorff [m] by
# scene (the paper's scene 1, its scenes 2 and 3, and every scene of ours),
# and path and flight time over the ideal.
PAPER_HAUSDORFF_M = {"paper 1": 0.35, "paper 2": 0.15, "paper 3": 0.15}
OWN_SCENE_HAUSDORFF_M = 0.20
RATIO_TARGET = 1.3
RATIOS = {
    "path_ratio": "path",
    "tracking_time_ratio": "tracking time",
    "whole_flight_ratio": "whole flight",
}


def hausdorff_bound_m(scene: str) -> float:
    return PAPER_HAUSDORFF_M.get(scene, OWN_SCENE_HAUSDORFF_M)


def target_checks(table: dict[str, Any]) -> dict[str, dict[str, tuple[float, float, bool]]]:
    """Per scene, per target: (the run's mean, the bound, whether it held).

    A scene with no closed flight misses every target; a run recorded before a
    column existed (``whole_flight_ratio``, session 10) has no entry for it.
    """
    out: dict[str, dict[str, tuple[float, float, bool]]] = {}
    for scene, cell in table.items():
        bound = hausdorff_bound_m(scene)
        checks = {}
        if "hausdorff_m" in cell:
            h = cell["hausdorff_m"][0]
            checks["hausdorff_m"] = (h, bound, h <= bound)
        else:
            checks["hausdorff_m"] = (math.inf, bound, False)
        for key in RATIOS:
            if key in cell:
                checks[key] = (cell[key][0], RATIO_TARGET, cell[key][0] <= RATIO_TARGET)
        out[scene] = checks
    return out


def print_checks(table: dict[str, Any], title: str) -> None:
    print(f"\n{title}: against issue 5's targets (means over the starts; yes: met)\n")
    print(
        f"| scene | Hausdorff (m) | its bound (m) | path / perimeter <= {RATIO_TARGET} "
        f"| tracking time <= {RATIO_TARGET} | whole flight <= {RATIO_TARGET} |"
    )
    print("|---|---|---|---|---|---|")
    for scene, checks in target_checks(table).items():
        h, bound, met = checks["hausdorff_m"]
        cells = [f"{h:.3f} {'yes' if met else 'no'}", f"{bound:.2f}"]
        for key in RATIOS:
            value, _, met = checks.get(key, (math.nan, RATIO_TARGET, False))
            cells.append("-" if key not in checks else f"{value:.2f} {'yes' if met else 'no'}")
        print(f"| {scene} | " + " | ".join(cells) + " |")


def print_tally(tables: list[dict[str, Any]]) -> None:
    """In how many of the runs each scene's each target held."""
    print(f"\nheld in how many of the {len(tables)} runs\n")
    print("| scene | Hausdorff | path | tracking time | whole flight |")
    print("|---|---|---|---|---|")
    checked = [target_checks(t) for t in tables]
    for scene in dict.fromkeys(s for c in checked for s in c):
        cells = []
        for key in ("hausdorff_m", *RATIOS):
            runs = [c[scene][key][2] for c in checked if key in c.get(scene, {})]
            cells.append(f"{sum(runs)} of {len(runs)}" if runs else "-")
        print(f"| {scene} | " + " | ".join(cells) + " |")


def check(paths: list[Path]) -> int:
    tables = []
    for path in paths:
        table = json.loads(path.read_text())
        print_checks(table, str(path))
        tables.append(table)
    if len(tables) > 1:
        print_tally(tables)
    return 0


@functools.cache
def scene_setup(
    k: int, runs: int, seed: int
) -> tuple[MissionFile, RadiationField, list[tuple[float, float]]]:
    """Scene ``k`` at 2 m, its field and its ``runs`` starts (compare.py's), once per worker."""
    scene = SCENES[k]
    base = load_mission(scene.path)
    base = base.model_copy(update={"mission": base.mission.model_copy(update={"altitude_m": 2.0})})
    the_field = RadiationField.from_config(base.sim.field)
    starts = random_starts(
        the_field, runs, np.random.default_rng(seed + k), level_range=scene.level_range
    )
    return base, the_field, starts


@dataclass(frozen=True)
class ScenesThroughMavlink:
    """The sweep runner's task of this benchmark: one start of one scene, a whole mission
    through MAVLink against an in-process fake autopilot (on a port the kernel picks)."""

    runs: int
    seed: int
    flavour: str
    speedup: float
    steering: Steering | None

    def task(self, k: int, i: int) -> Task:
        _, _, starts = scene_setup(k, self.runs, self.seed)
        return Task.of_mission(
            SCENES[k].path, "contour", start_index=i, start_m=starts[i], params=(("k", k),)
        )

    def __call__(self, task: Task, timeout_s: float) -> dict[str, Any]:
        base, the_field, starts = scene_setup(dict(task.params)["k"], self.runs, self.seed)
        assert task.start_index is not None
        start = starts[task.start_index]
        mission = configure(base, "contour", start, steering=self.steering)
        with tempfile.TemporaryDirectory() as tmp:
            outcome = asyncio.run(fly(mission, Flavour(self.flavour), self.speedup, Path(tmp)))
            phases = phase_times(Path(tmp) / "flight.jsonl")
        return {"score": score(outcome, mission, the_field, start, phases, self.speedup)}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=10)
    parser.add_argument("--seed", type=int, default=2017, help="as benchmarks/compare.py")
    parser.add_argument("--flavour", choices=("px4", "ardupilot"), default="px4")
    parser.add_argument("--speedup", type=float, default=20.0)
    parser.add_argument("--json", type=Path)
    parser.add_argument(
        "--steering",
        choices=get_args(Steering),
        help="the contour follower's guidance law (default: each mission file's)",
    )
    parser.add_argument("--scenes", help="comma-separated scene names (default: all)")
    parser.add_argument(
        "--check",
        type=Path,
        nargs="+",
        metavar="FILE",
        help="fly nothing: check these runs' --json files against issue 5's targets",
    )
    parser.add_argument(
        "--workers",
        type=int,
        default=1,
        help="the sweep's worker processes; a flight not in lockstep needs a free core of its "
        "own, or its companion falls behind and flies another flight (default 1)",
    )
    args = parser.parse_args(argv)
    if args.check:
        return check(args.check)
    wanted = None if args.scenes is None else {n.strip() for n in args.scenes.split(",")}
    table: dict[str, Any] = {}
    print(
        "| scene | Hausdorff (m) | tracked path / perimeter | tracking time / (perimeter / "
        "cruise) | flight from take-off / (perimeter / cruise + take-off, transit, return, "
        "landing) | transit, return, landing (s) | flight (s) | closed "
        "| starts with a second look |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    flights = ScenesThroughMavlink(args.runs, args.seed, args.flavour, args.speedup, args.steering)
    asked = [k for k, scene in enumerate(SCENES) if wanted is None or scene.name in wanted]
    tasks = {k: [flights.task(k, i) for i in range(args.runs)] for k in asked}
    everything = [t for group in tasks.values() for t in group]
    found = sweep_rows(everything, flights, cluster=ClusterSpec(workers=args.workers))
    by_id = {r["task_id"]: r for r in found}
    for k in asked:  # k stays the scene's index: the same starts as a full run
        scene = SCENES[k]
        rows = [by_id[t.task_id]["score"] for t in tasks[k]]
        done = [r for r in rows if r is not None]
        cell: dict[str, Any] = (
            {
                key: (float(np.mean([r[key] for r in done])), float(np.std([r[key] for r in done])))
                for key in (
                    "hausdorff_m",
                    "path_ratio",
                    "tracking_time_ratio",
                    "whole_flight_ratio",
                    "other_time_s",
                    "flight_time_s",
                    "second_looks",
                )
            }
            if done
            else {}
        )
        cell["closed"] = len(done) / len(rows)
        cell["flights"] = rows  # each start's, in order (None: no estimate)
        table[scene.name] = cell
        if done:
            h, hs = cell["hausdorff_m"]
            print(
                f"| {scene.name} | {h:.3f} +/- {hs:.3f} | {cell['path_ratio'][0]:.2f} "
                f"| {cell['tracking_time_ratio'][0]:.2f} | {cell['whole_flight_ratio'][0]:.2f} "
                f"| {cell['other_time_s'][0]:.0f} "
                f"| {cell['flight_time_s'][0]:.0f} | {100 * cell['closed']:.0f} % "
                f"| {sum(r['second_looks'] > 0 for r in done)} of {len(rows)} |",
                flush=True,
            )
        else:
            print(f"| {scene.name} | - | - | - | - | - | - | 0 % | - |", flush=True)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(table, indent=2) + "\n")
    print_checks(table, "this run")
    return 0


if __name__ == "__main__":
    sys.exit(main())
