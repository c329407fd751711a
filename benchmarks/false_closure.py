"""Does a wrong loop ever end ``done``? Issue 19's sweep, through MAVLink.

    python benchmarks/false_closure.py --jsonl FILE [--seeds 10] [--starts 10]
        [--scenes "paper 1,neck,lobes"] [--flavour px4] [--contour KEY=VALUE ...]
        [--latency-s 0.05] [--udp --speedup 5]
    python benchmarks/false_closure.py --table FILE [FILE ...]
    python benchmarks/false_closure.py --compare BEFORE AFTER

Each flight is a whole mission of the contour follower against the fake
PX4 through MAVLink: one scene, one field seed (``sim.field.seed``, as
``--seed`` of ``companion demo``), one start. By default the flight is the
test suite's in-memory one (``tests/integration/harness.py``: the real
runner and the real fake autopilot, every message encoded and decoded, on
one simulated clock), so a run is the same on any host and a flight takes
seconds of CPU; the link delays every packet by ``--latency-s`` (0.05 s:
through UDP at 5x the companion answers a reading in about 0.03 s of sim
time, ``reading_to_setpoint_median_s``, and the telemetry takes as long
again). ``--udp`` flies over UDP on loopback at ``--speedup`` instead, as
``benchmarks/contour_mavlink.py`` does: about a minute a flight on two
busy cores, and each run is another flight. The starts lie on the scene's own boundary
(the noise-free level set through the mission file's start, whose level
``threshold: start`` takes as beta), spread evenly round it by arc length
from a seeded random phase, so the ten starts of a scene see every part of
it: the saddle of paper scene 1, both sides of the neck, each bay of the
lobes.

Each flight's line goes to ``--jsonl`` as it lands (scene, seed, start,
outcome, the tracker's status, the exit code, Hausdorff to the truth, the
closure checks' verdict where the companion made one); a run stopped and
started again flies only what is missing. ``--table`` prints, per scene
and per file: how many flights ended each way, the median Hausdorff of the
flights with a boundary, and how many ended ``done`` over 3x that median
(the issue's count of wrong loops reported done). Given two files (before
and after a change), it prints both.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import math
import sys
import tempfile
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from contour_mavlink import fly  # the sibling script: one whole flight over UDP

from companion.config import MissionFile, load_mission
from companion.evaluation import hausdorff_m
from companion.flight import outcome_exit_code
from companion.mission.runner import MissionOutcome
from fakeautopilot.field import RadiationField
from fakeautopilot.modes import Flavour

SCENES = {
    "paper 1": "missions/paper-scene1.yaml",
    "neck": "missions/scene-neck.yaml",
    "lobes": "missions/scene-lobes.yaml",
}
WRONG_FACTOR = 3.0  # a boundary this many times its scene's median Hausdorff is wrong
ROOT = Path(__file__).resolve().parents[1]


def starts_round(ring_m: np.ndarray, count: int, rng: np.random.Generator) -> list[list[float]]:
    """``count`` points of a closed ring, evenly spaced by arc length from a random phase."""
    steps = np.hypot(*np.diff(ring_m, axis=0).T)
    along = np.concatenate([[0.0], np.cumsum(steps)])
    phase = rng.uniform(0.0, 1.0)
    wanted = (np.arange(count) + phase) / count * along[-1]
    xs = np.interp(wanted, along, ring_m[:, 0])
    ys = np.interp(wanted, along, ring_m[:, 1])
    return [[float(x), float(y)] for x, y in zip(xs, ys, strict=True)]


def plan(scenes: list[str], seeds: int, starts: int) -> list[dict[str, Any]]:
    """Every flight of the sweep: scene, field seed and start, in a fixed order."""
    flights = []
    for name in scenes:
        k = list(SCENES).index(name)  # the scene's own: the same starts in a run of one scene
        base = load_mission(SCENES[name])
        the_field = RadiationField.from_config(base.sim.field)
        beta = float(the_field.expected(np.asarray(base.mission.start_m)))
        ring = the_field.truth_boundary(beta, near_m=base.mission.start_m)
        for start in starts_round(ring, starts, np.random.default_rng(19 + k)):
            for seed in range(1, seeds + 1):
                flights.append({"scene": name, "seed": seed, "start_m": start})
    return flights


def mission_for(flight: dict[str, Any]) -> MissionFile:
    base = load_mission(SCENES[flight["scene"]]).with_overrides(
        method="contour", seed=flight["seed"]
    )
    update: dict[str, Any] = {"start_m": tuple(flight["start_m"]), "altitude_m": 2.0}
    if flight.get("contour"):  # --contour KEY=VALUE: the follower's keys, for this sweep
        tracker = base.mission.tracker
        contour = tracker.contour.model_copy(update=flight["contour"])
        update["tracker"] = tracker.model_copy(update={"contour": contour})
    return base.model_copy(update={"mission": base.mission.model_copy(update=update)})


def fly_in_memory(
    mission: MissionFile, flavour: Flavour, latency_s: float, tmp: Path
) -> MissionOutcome:
    """The whole flight in memory on one simulated clock, every packet ``latency_s`` late."""
    sys.path.insert(0, str(ROOT))
    from tests.integration.harness import fly_in_memory as harness_flight

    data = mission.model_dump(mode="json")
    data["sim"]["faults"] = {"seed": 1, "link": {"latency_s": latency_s}}
    path = tmp / "mission.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return asyncio.run(harness_flight(path, flavour, out=tmp)).outcome


def fly_one(
    flight: dict[str, Any], flavour: Flavour, *, udp: bool, speedup: float, latency_s: float
) -> dict[str, Any]:
    mission = mission_for(flight)
    with tempfile.TemporaryDirectory() as tmp:
        if udp:
            outcome = asyncio.run(fly(mission, flavour, speedup, Path(tmp)))
        else:
            outcome = fly_in_memory(mission, flavour, latency_s, Path(tmp))
    summary = outcome.summary()
    row = dict(flight)
    row.update(
        outcome=summary["outcome"],
        status=summary["status"],
        exit_code=outcome_exit_code(outcome),
        samples=summary["samples"],
        tracked_path_length_m=summary["tracked_path_length_m"],
        estimate_from=summary.get("estimate_from"),
        quality=summary.get("quality"),
        looks=summary.get("second_look", {}).get("stretches", []),
        hausdorff_m=None,
    )
    if outcome.estimate is not None and outcome.beta is not None:
        the_field = RadiationField.from_config(mission.sim.field)
        truth = the_field.truth_boundary(outcome.beta, near_m=mission.mission.start_m)
        row["hausdorff_m"] = hausdorff_m(outcome.estimate.ring_m, truth)
    return row


def read_rows(path: Path) -> list[dict[str, Any]]:
    if not path.exists():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def key(row: dict[str, Any]) -> tuple[str, int, tuple[float, ...]]:
    return row["scene"], row["seed"], tuple(round(v, 6) for v in row["start_m"])


def table(rows: list[dict[str, Any]]) -> str:
    """Per scene: the outcomes, the median Hausdorff, and the wrong loops that ended done."""
    lines = [
        "| scene | flights | done | suspect | other | median Hausdorff (m) "
        f"| done over {WRONG_FACTOR:g}x the median | worst done (m) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for scene in dict.fromkeys(r["scene"] for r in rows):
        mine = [r for r in rows if r["scene"] == scene]
        outcomes = Counter(r["outcome"] for r in mine)
        scored = [r["hausdorff_m"] for r in mine if r["hausdorff_m"] is not None]
        median = float(np.median(scored)) if scored else math.nan
        done = [r for r in mine if r["outcome"] == "done" and r["hausdorff_m"] is not None]
        wrong = [r for r in done if r["hausdorff_m"] > WRONG_FACTOR * median]
        worst = max((r["hausdorff_m"] for r in done), default=math.nan)
        other = len(mine) - outcomes["done"] - outcomes["suspect"]
        lines.append(
            f"| {scene} | {len(mine)} | {outcomes['done']} | {outcomes['suspect']} | {other} "
            f"| {median:.3f} | {len(wrong)} | {worst:.3f} |"
        )
    return "\n".join(lines)


def _wrong_keys(rows: list[dict[str, Any]]) -> tuple[set[Any], set[Any]]:
    """The keys of the flights that ended ``done`` and wrong, and of those with a correct loop."""
    wrong, right = set(), set()
    for scene in dict.fromkeys(r["scene"] for r in rows):
        mine = [r for r in rows if r["scene"] == scene]
        median = float(np.median([r["hausdorff_m"] for r in mine if r["hausdorff_m"] is not None]))
        for r in mine:
            if r["outcome"] == "done" and r["hausdorff_m"] is not None:
                (wrong if r["hausdorff_m"] > WRONG_FACTOR * median else right).add(key(r))
    return wrong, right


def transitions(before: list[dict[str, Any]], after: list[dict[str, Any]]) -> str:
    """Per scene: what became of each flight wrong before, and of the correct ones; the path.

    A flight is the same flight in both (scene, field seed and start); each
    file's own median sets what is wrong in it. The path is the tracking
    path's median over the flights of the scene.
    """
    wrong_before, right_before = _wrong_keys(before)
    wrong_after, right_after = _wrong_keys(after)
    now = {key(r): r for r in after}
    then = {key(r): r for r in before}
    lines = [
        "| scene | wrong `done` before | now `suspect` | now a correct loop | still wrong `done` "
        "| correct before, now `suspect` | new wrong `done` | tracking path, median (m) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for scene in dict.fromkeys(r["scene"] for r in before):
        keys = [k for k in then if k[0] == scene and k in now]
        was_wrong = [k for k in keys if k in wrong_before]
        suspect = sum(now[k]["outcome"] == "suspect" for k in was_wrong)
        mended = sum(k in right_after for k in was_wrong)
        still = sum(k in wrong_after for k in was_wrong)
        lost = sum(k in right_before and now[k]["outcome"] == "suspect" for k in keys)
        new = sum(k in wrong_after and k not in wrong_before for k in keys)
        path_then = np.median([then[k]["tracked_path_length_m"] for k in keys])
        path_now = np.median([now[k]["tracked_path_length_m"] for k in keys])
        lines.append(
            f"| {scene} | {len(was_wrong)} | {suspect} | {mended} | {still} | {lost} | {new} "
            f"| {path_then:.1f} -> {path_now:.1f} |"
        )
    return "\n".join(lines)


def failed_checks(rows: list[dict[str, Any]]) -> Counter[str]:
    """How many flights failed each closure check."""
    counts: Counter[str] = Counter()
    for r in rows:
        for name, verdict in (r.get("quality") or {}).get("checks", {}).items():
            if verdict == "fail":
                counts[name] += 1
    return counts


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--jsonl", type=Path, help="where each flight's line goes (and resumes)")
    parser.add_argument("--table", type=Path, nargs="+", metavar="FILE", help="fly nothing")
    parser.add_argument(
        "--compare",
        type=Path,
        nargs=2,
        metavar=("BEFORE", "AFTER"),
        help="fly nothing: what became of each flight of BEFORE in AFTER",
    )
    parser.add_argument("--udp", action="store_true", help="over UDP at --speedup, not in memory")
    parser.add_argument("--speedup", type=float, default=5.0, help="with --udp")
    parser.add_argument("--latency-s", type=float, default=0.05, help="in memory: the link's")
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--starts", type=int, default=10)
    parser.add_argument("--scenes", default=",".join(SCENES))
    parser.add_argument("--flavour", choices=("px4", "ardupilot"), default="px4")
    parser.add_argument(
        "--contour",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a mission.tracker.contour key for every flight (e.g. second_look_check_count=2)",
    )
    parser.add_argument(
        "--shard",
        default="0/1",
        metavar="K/N",
        help="fly every Nth flight left, from the Kth (N processes on one --jsonl)",
    )
    args = parser.parse_args(argv)
    if args.compare:
        print(transitions(*(read_rows(path) for path in args.compare)))
        return 0
    if args.table:
        for path in args.table:
            rows = read_rows(path)
            print(f"\n{path}: {len(rows)} flights\n\n{table(rows)}")
            failed = failed_checks(rows)
            if failed:
                print(
                    "\nclosure checks failed: " + ", ".join(f"{k} {v}" for k, v in failed.items())
                )
        return 0
    if args.jsonl is None:
        parser.error("--jsonl or --table")
    scenes = [s.strip() for s in args.scenes.split(",")]
    done = {key(r) for r in read_rows(args.jsonl)}
    todo = [f for f in plan(scenes, args.seeds, args.starts) if key(f) not in done]
    k, n = (int(part) for part in args.shard.split("/"))
    todo = todo[k::n]
    overrides = {
        key_: yaml.safe_load(value) for key_, value in (c.split("=", 1) for c in args.contour)
    }
    for flight in todo:
        if overrides:
            flight["contour"] = overrides
    print(f"{len(done)} flights already in {args.jsonl}, {len(todo)} to fly", flush=True)
    args.jsonl.parent.mkdir(parents=True, exist_ok=True)
    for i, flight in enumerate(todo, 1):
        row = fly_one(
            flight,
            Flavour(args.flavour),
            udp=args.udp,
            speedup=args.speedup,
            latency_s=args.latency_s,
        )
        with args.jsonl.open("a") as out:
            out.write(json.dumps(row) + "\n")
        h = row["hausdorff_m"]
        print(
            f"[{i}/{len(todo)}] {row['scene']} seed {row['seed']} start "
            f"({row['start_m'][0]:.2f}, {row['start_m'][1]:.2f}): {row['outcome']} "
            f"{row['status']} H {'-' if h is None else f'{h:.3f}'}",
            flush=True,
        )
    print(f"\n{table(read_rows(args.jsonl))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
