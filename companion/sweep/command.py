"""``companion sweep SPEC.yaml --out DIR``: expand the spec, run it, write the tables.

Exit codes: 0 every task ran, 2 a bad spec or argument (nothing ran), 3 some
task failed twice (its row says why), 130 stopped by Ctrl-C (run the same
command again to finish: what finished is not run twice).
"""

from __future__ import annotations

import shutil
import sys
import time
from pathlib import Path
from typing import IO, Any

from companion.sweep.flights import FlightRun
from companion.sweep.progress import progress_line
from companion.sweep.report import write_report
from companion.sweep.runner import MAX_ATTEMPTS, ClusterSpec, SweepTally, open_client, run_sweep
from companion.sweep.spec import load_spec
from companion.sweep.store import ResultStore
from companion.sweep.tasks import expand_tasks

__all__ = ["EXIT_INTERRUPTED", "sweep"]

EXIT_OK = 0
EXIT_FAILED_TASKS = 3
EXIT_INTERRUPTED = 130  # 128 + SIGINT, as a shell reports it


def sweep(
    spec_path: Path,
    out: Path,
    *,
    cluster: ClusterSpec,
    stream: IO[str] | None = None,
) -> int:
    """Run the sweep of ``spec_path`` into ``out``; the exit code.

    Progress goes to ``stream``, by default the ``sys.stderr`` of the call
    (not of the import: a test's captured stream is closed by the next).
    """
    spec = load_spec(spec_path)
    tasks = expand_tasks(spec, spec_path)
    out.mkdir(parents=True, exist_ok=True)
    if not (out / "spec.yaml").exists() or not (out / "spec.yaml").samefile(spec_path):
        shutil.copyfile(spec_path, out / "spec.yaml")
    flight = FlightRun(out, outputs=spec.outputs, speedup=spec.mavlink.speedup)
    where = cluster.scheduler or f"an embedded cluster of {cluster.workers or 'all the'} workers"
    print(f"sweep {spec_path}: {len(tasks)} {spec.mode} flights on {where}", flush=True)
    progress = _Progress(sys.stderr if stream is None else stream)
    interrupted = False
    with ResultStore(out) as store:
        ids = list(dict.fromkeys(t.task_id for t in tasks))
        left = set(ids) - store.finished(max_attempts=MAX_ATTEMPTS)
        tally = SweepTally(total=len(ids), before=len(ids) - len(left))
        try:
            if left:  # else no cluster: nothing to run
                with open_client(cluster) as client:
                    tally = run_sweep(
                        tasks,
                        flight,
                        store,
                        client=client,
                        timeout_s=spec.timeout_s,
                        on_record=progress,
                    )
        except KeyboardInterrupt:
            interrupted = True
        progress.end()
        rows = store.rows(ids)
        tables = store.write_tables(ids)
    keys = list(spec.overrides)
    table, written = write_report(rows, out, overrides=keys)
    ok = sum(r.get("status") == "ok" for r in rows)
    failed = sum(r.get("status") == "failed" and _final(r) for r in rows)
    if interrupted:
        print(
            f"stopped: {ok + failed} of {len(tasks)} flights finished ({failed} failed); "
            "run the same command again to fly the rest",
            flush=True,
        )
    else:
        print(table)
        print(
            f"{ok} flights ok, {failed} failed: {tally.ok + tally.failed} flown now, "
            f"{tally.before} finished before; wrote "
            + ", ".join(str(p) for p in [*tables, *written]),
            flush=True,
        )
    if interrupted:
        return EXIT_INTERRUPTED
    return EXIT_FAILED_TASKS if failed else EXIT_OK


def _final(row: dict[str, Any]) -> bool:
    return int(row.get("attempt", 1)) >= MAX_ATTEMPTS


class _Progress:
    """The progress bar on a terminal; on anything else, a line at every tenth and failure."""

    def __init__(self, stream: IO[str]) -> None:
        self.stream = stream
        self.tty = stream.isatty()
        self.started = time.monotonic()
        self.shown_tenth = -1
        self.drawn = False

    def __call__(self, record: dict[str, Any], tally: SweepTally) -> None:
        line = progress_line(**tally.counts(), elapsed_s=time.monotonic() - self.started)
        if record["status"] != "ok":
            self._clear()
            print(
                f"task {record['task_id']} ({record['scene']}, {record['method']}) attempt "
                f"{record['attempt']} failed: {record['error']}",
                file=self.stream,
                flush=True,
            )
        if self.tty:
            print("\r" + line, end="", file=self.stream, flush=True)
            self.drawn = True
            return
        tenth = 10 * tally.done // max(tally.total, 1)
        if tenth != self.shown_tenth or record["status"] != "ok":
            self.shown_tenth = tenth
            print(line, file=self.stream, flush=True)

    def _clear(self) -> None:
        if self.drawn:
            print(file=self.stream)
            self.drawn = False

    def end(self) -> None:
        self._clear()
