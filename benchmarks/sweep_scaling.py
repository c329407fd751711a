"""The sweep runner's speed-up: the same flights on 1 worker and on 2, side by side.

    python benchmarks/sweep_scaling.py --flights 200                  # offline
    python benchmarks/sweep_scaling.py --flights 40 --mode mavlink    # each its own fake PX4

Paper scene 2, seeds 0.. of its field, offline with every method in turn
(contour, adaptive, deterministic, adaptive_ekf) or through MAVLink with the
contour follower (lockstep, ``--speedup``). Each worker count gets an
embedded cluster of its own, all started and warmed (every worker has
imported the companion) before any clock starts. The flights are cut into
``--rounds`` slices, and each slice is flown on every cluster in turn (who
goes first alternating), so a host whose other load comes and goes (this
one is shared) weighs on each count alike; a slice's time is from its first
submission to its last result. Prints, per worker count, the summed wall
time and the cores its workers got (their CPU time over it: below the
worker count, the host's other load took the rest), and the 2-worker time
over the 1-worker's; then whether the runs flew the same
flights (a task is a pure function of its inputs: offline every figure is
the same; through MAVLink within noise: the mean and std of each figure,
side by side), and how many tasks failed (a port clash would be one).
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import signal
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from companion.sweep import ClusterSpec, FlightRun, ResultStore, Task, open_client, run_sweep
from companion.sweep.runner import SweepTally
from companion.sweep.spec import SweepSpec
from companion.sweep.tasks import expand_tasks

MISSION = Path("missions/paper-scene2.yaml").resolve()
METHODS = ["contour", "adaptive", "deterministic", "adaptive_ekf"]
FIGURES = ("hausdorff_m", "samples", "path_length_m", "flight_time_s")


def tasks(flights: int, mode: str) -> list[Task]:
    """``flights`` tasks: the methods in turn (offline) or the contour follower, seeds 0.."""
    methods = METHODS if mode == "offline" else ["contour"]
    seeds = math.ceil(flights / len(methods))
    spec = SweepSpec(missions=[str(MISSION)], methods=methods, seeds=seeds, mode=mode)  # type: ignore[arg-type]
    return expand_tasks(spec, MISSION.parent / "sweep.yaml")[:flights]


def timed_run(
    client: Any, todo: list[Task], flight: FlightRun, kill_after: int | None = None
) -> tuple[float, float, list[dict[str, Any]], int]:
    """The wall time [s] of ``todo`` on ``client``'s cluster, its workers' CPU time [s], the
    rows, and how many tasks were recorded more than once.

    ``kill_after``: SIGKILL the worker that sent the result that many, once (its CPU time
    is then lost from the count).
    """
    pids = client.run(os.getpid)
    cpu_before = client.run(time.process_time)
    store = ResultStore(None)
    seen: Counter[str] = Counter()

    def on_record(record: dict[str, Any], tally: SweepTally) -> None:
        seen[record["task_id"]] += 1
        if kill_after is not None and tally.done == kill_after:
            address = record["worker"].split()[0]
            os.kill(pids[address], signal.SIGKILL)
            print(f"  SIGKILLed worker {address} (pid {pids[address]}) after {kill_after} results")

    begun = time.monotonic()
    run_sweep(todo, flight, store, client=client, timeout_s=900, on_record=on_record)
    wall_s = time.monotonic() - begun
    cpu_after = client.run(time.process_time)
    cpu_s = sum(t - cpu_before.get(w, 0.0) for w, t in cpu_after.items())
    twice = sum(n > 1 for n in seen.values())
    return wall_s, cpu_s, store.rows([t.task_id for t in todo]), twice


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--flights", type=int, default=200)
    parser.add_argument("--mode", choices=("offline", "mavlink"), default="offline")
    parser.add_argument("--speedup", type=float, default=50.0, help="mavlink: the fake's")
    parser.add_argument("--workers", default="1,2", help="worker counts, comma-separated")
    parser.add_argument(
        "--rounds", type=int, default=4, help="the flights in this many slices, taken in turn"
    )
    parser.add_argument(
        "--kill-after",
        type=int,
        help="SIGKILL a worker of the last count's cluster after this many results of a slice",
    )
    args = parser.parse_args(argv)
    counts = [int(w) for w in args.workers.split(",")]
    todo = tasks(args.flights, args.mode)
    size = math.ceil(len(todo) / args.rounds)
    slices = [todo[k : k + size] for k in range(0, len(todo), size)]
    wall = dict.fromkeys(counts, 0.0)
    cpu = dict.fromkeys(counts, 0.0)
    rows: dict[int, list[dict[str, Any]]] = {w: [] for w in counts}
    twice = dict.fromkeys(counts, 0)
    with tempfile.TemporaryDirectory() as tmp, contextlib.ExitStack() as stack:
        clients = {}
        for workers in counts:  # every cluster up and warm before any clock starts
            clients[workers] = stack.enter_context(open_client(ClusterSpec(workers=workers)))
            clients[workers].run(__import__, "companion.sweep.flights")
            clients[workers].run(__import__, "companion.simulation")
        for k, piece in enumerate(slices):
            order = counts if k % 2 == 0 else counts[::-1]  # who goes first, in turn
            for workers in order:
                flight = FlightRun(Path(tmp) / f"w{workers}", outputs="summary",
                                   speedup=args.speedup)  # fmt: skip
                kill = args.kill_after if workers == counts[-1] and k == 0 else None
                load = os.getloadavg()[0]
                wall_s, cpu_s, got, again = timed_run(clients[workers], piece, flight, kill)
                wall[workers] += wall_s
                cpu[workers] += cpu_s
                rows[workers] += got
                twice[workers] += again
                print(f"  slice {k + 1}/{len(slices)}: {len(piece)} flights on {workers} "
                      f"worker(s) in {wall_s:.1f} s, {cpu_s / wall_s:.2f} cores busy "
                      f"(host load {load:.1f} at its start)", flush=True)  # fmt: skip
    print()
    for workers in counts:
        failed = sum(r["status"] != "ok" for r in rows[workers])
        print(
            f"{len(todo)} {args.mode} flights on {workers} worker(s): {wall[workers]:.1f} s "
            f"({len(todo) / wall[workers]:.2f} flights/s, the workers {cpu[workers]:.0f} s of "
            f"CPU: {cpu[workers] / wall[workers]:.2f} cores); {failed} failed; "
            f"{len({r['task_id'] for r in rows[workers]})} tasks in the table, "
            f"{twice[workers]} recorded twice"
        )
    base = counts[0]
    for workers in counts[1:]:
        print(f"{workers} workers / {base}: {wall[workers] / wall[base]:.2f}x the time")
    print()
    print("| figure | " + " | ".join(f"{w} worker(s): mean +/- std" for w in counts) + " |")
    print("|---|" + "---|" * len(counts))
    for figure in FIGURES:
        cells = []
        for workers in counts:
            values = np.array([r.get(figure, np.nan) for r in rows[workers]], dtype=float)
            cells.append(f"{np.nanmean(values):.4g} +/- {np.nanstd(values):.3g}")
        print(f"| {figure} | " + " | ".join(cells) + " |")
    first = {r["task_id"]: r for r in rows[base]}
    for workers in counts[1:]:
        same = sum(
            all(_same(r.get(f), first[r["task_id"]].get(f)) for f in FIGURES) for r in rows[workers]
        )
        print(
            f"\ntasks with every figure the same on {workers} workers as on {base}: "
            f"{same} of {len(todo)}"
        )
    return 0


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return bool(a == b)


if __name__ == "__main__":
    sys.exit(main())
