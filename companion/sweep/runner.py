"""The sweep runner: tasks on ``dask.distributed``, each result kept as it arrives.

An embedded ``LocalCluster`` (one single-threaded worker process a core) by
default, or the scheduler of a cluster already running
(``tcp://HOST:8786``). Each task is submitted once; the scheduler reruns on
another worker whatever a dead worker was running, so a killed worker loses
nothing. A task that raised or ran past ``timeout_s`` is recorded as failed
with its error and submitted once more (``max_attempts`` = 2); its row is its
last attempt's. Tasks already finished in the store are not run again, so a
stopped sweep picks up where it was.

The work of a task is ``flight(task, timeout_s) -> figures``, any picklable
callable a worker can import (``FlightRun`` for ``companion sweep``; each
benchmark passes its own).
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import os
import signal
import sys
import threading
import time
import uuid
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

from companion.sweep.store import ResultStore
from companion.sweep.tasks import Task

__all__ = [
    "MAX_ATTEMPTS",
    "ClusterSpec",
    "Flight",
    "SchedulerUnreachable",
    "SweepFailed",
    "SweepTally",
    "attempt_task",
    "failed_record",
    "open_client",
    "run_sweep",
    "sweep_rows",
]

logger = logging.getLogger(__name__)

Flight = Callable[[Task, float], dict[str, Any]]
MAX_ATTEMPTS = 2  # the first, and one retry


class SchedulerUnreachable(Exception):
    """``--scheduler`` names no scheduler that answers (exit 2: nothing ran)."""


@dataclass(frozen=True)
class ClusterSpec:
    """Where the tasks run: an embedded cluster of ``workers`` (the cores, if None), or
    the scheduler at ``scheduler``; ``dashboard`` the embedded one's address (None: a port
    of its own); ``quiet``: Dask logs warnings only."""

    workers: int | None = None
    scheduler: str | None = None
    dashboard: str | None = None
    quiet: bool = True


@dataclass
class SweepTally:
    """The running count of a sweep, for its progress bar and its last line."""

    total: int  # the tasks of the spec
    before: int  # finished in an earlier run
    ok: int = 0
    failed: int = 0
    retried: int = 0
    started_s: float = field(default_factory=time.monotonic)

    @property
    def done(self) -> int:
        return self.before + self.ok + self.failed

    def counts(self) -> dict[str, int]:
        """The figures of the progress line (``progress.progress_line``'s keywords)."""
        return {
            "done": self.done,
            "total": self.total,
            "ok": self.ok,
            "failed": self.failed,
            "retried": self.retried,
            "before": self.before,
        }


@contextlib.contextmanager
def open_client(cluster: ClusterSpec) -> Iterator[Any]:
    """A Dask client on the embedded cluster or on ``cluster.scheduler``."""
    from distributed import Client, LocalCluster

    if cluster.quiet:  # Dask's INFO lines would bury the progress bar
        for name in list(logging.root.manager.loggerDict):
            if name == "distributed" or name.startswith("distributed."):
                logging.getLogger(name).setLevel(logging.WARNING)
    if cluster.scheduler is not None:
        try:
            client = Client(cluster.scheduler, timeout="10s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise SchedulerUnreachable(f"--scheduler {cluster.scheduler}: {exc}") from exc
        with client:
            yield client
        return
    workers = cluster.workers or os.cpu_count() or 1
    # the workers start with Ctrl-C ignored (a disposition exec keeps): it is this process's
    # to act on, closing the cluster, and a terminal sends it to the whole process group
    main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
    try:
        local = LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            # the scheduler's HTTP server listens even without a dashboard: on a port of its own
            dashboard_address=cluster.dashboard or "127.0.0.1:0",
            silence_logs=logging.ERROR,
        )
    finally:
        if previous is not None:
            signal.signal(signal.SIGINT, previous)
    with local, Client(local) as client:
        yield client


def run_sweep(
    tasks: Sequence[Task],
    flight: Flight,
    store: ResultStore,
    *,
    client: Any,
    timeout_s: float,
    on_record: Callable[[dict[str, Any], SweepTally], None] | None = None,
    max_attempts: int = MAX_ATTEMPTS,
) -> SweepTally:
    """Run every task of ``tasks`` not finished in ``store`` on ``client``'s cluster.

    Each attempt's record goes to ``store`` as it arrives (then ``on_record``);
    returns the tally. A KeyboardInterrupt cancels what is queued and
    propagates: what finished is in the store.
    """
    from distributed import as_completed

    unique = list({t.task_id: t for t in tasks}.values())
    finished = store.finished(max_attempts=max_attempts)
    tally = SweepTally(total=len(unique), before=sum(t.task_id in finished for t in unique))
    run = uuid.uuid4().hex[:8]  # a key of its own each run: a scheduler may remember the last

    def submit(task: Task, attempt: int) -> Any:
        return client.submit(
            attempt_task,
            flight,
            task,
            timeout_s,
            attempt,
            key=f"flight-{task.task_id}-{attempt}-{run}",
            pure=False,
        )

    futures: dict[Any, tuple[Task, int]] = {}
    for task in unique:
        if task.task_id not in finished:
            last = store.last(task.task_id)
            attempt = 1 if last is None else last.get("attempt", 1) + 1
            futures[submit(task, attempt)] = (task, attempt)
    queue = as_completed(list(futures))
    try:
        for future in queue:
            if future not in futures:
                continue  # already counted
            task, attempt = futures.pop(future)
            if future.status == "finished":
                record = future.result()
            else:  # the worker died more often than the scheduler allows, or was cancelled
                record = failed_record(task, attempt, _why(future))
            future.release()
            store.add(record)
            if record["status"] == "ok":
                tally.ok += 1
            elif attempt < max_attempts:
                tally.retried += 1
                again = submit(task, attempt + 1)
                futures[again] = (task, attempt + 1)
                queue.add(again)
            else:
                tally.failed += 1
            if on_record is not None:
                on_record(record, tally)
    finally:
        if futures:
            client.cancel(list(futures))
    return tally


def sweep_rows(
    tasks: Sequence[Task],
    flight: Flight,
    *,
    cluster: ClusterSpec | None = None,
    timeout_s: float = 3600.0,
    say: Callable[[str], None] | None = None,
) -> list[dict[str, Any]]:
    """Run ``tasks`` on a cluster of their own and return their rows, in their order.

    For a benchmark: nothing is written, every task runs; ``say`` hears the
    progress line at every tenth (stderr if None). A task that failed twice raises
    :class:`SweepFailed` naming each.
    """
    from companion.sweep.progress import progress_line

    tenths: set[int] = set()
    say = say or _to_stderr

    def progress(record: dict[str, Any], tally: SweepTally) -> None:
        tenth = 10 * tally.done // max(tally.total, 1)
        if tenth not in tenths:
            tenths.add(tenth)
            elapsed_s = time.monotonic() - tally.started_s
            say(progress_line(**tally.counts(), elapsed_s=elapsed_s))

    store = ResultStore(None)
    with open_client(cluster or ClusterSpec()) as client:
        run_sweep(tasks, flight, store, client=client, timeout_s=timeout_s, on_record=progress)
    rows = store.rows(dict.fromkeys(t.task_id for t in tasks))
    by_id = {r["task_id"]: r for r in rows}
    failed = [r for r in rows if r["status"] != "ok"]
    if failed:
        raise SweepFailed("; ".join(f"{r['task_id']}: {r['error']}" for r in failed))
    return [by_id[t.task_id] for t in tasks]


def _to_stderr(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


class SweepFailed(RuntimeError):
    """A benchmark's task failed twice: the message names each and its error."""


def attempt_task(flight: Flight, task: Task, timeout_s: float, attempt: int) -> dict[str, Any]:
    """One attempt at ``task`` on a worker: its record, ``status`` ok or failed."""
    begun = time.monotonic()
    try:
        figures = flight(task, timeout_s)
    except Exception as exc:  # the task's failure is its record, not the worker's
        logger.warning("task %s attempt %d failed: %s", task.task_id, attempt, exc)
        record = failed_record(task, attempt, exc)
    else:
        record = {**task.row(), **figures, "status": "ok", "error": None, "attempt": attempt}
    record["wall_s"] = time.monotonic() - begun
    record["worker"] = _worker_name()
    return record


def _why(future: Any) -> BaseException | None:
    """What ended a future that did not finish (asking a cancelled one raises)."""
    try:
        return future.exception()
    except (Exception, asyncio.CancelledError) as exc:
        return exc


def failed_record(task: Task, attempt: int, exc: BaseException | None) -> dict[str, Any]:
    error = "unknown" if exc is None else f"{type(exc).__name__}: {exc}"
    return {**task.row(), "status": "failed", "error": error, "attempt": attempt}


def _worker_name() -> str:
    try:
        from distributed import get_worker

        return f"{get_worker().address} pid {os.getpid()}"
    except ValueError:  # not on a worker (a test calling it directly)
        return f"pid {os.getpid()}"
