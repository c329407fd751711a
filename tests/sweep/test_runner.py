"""The runner's faults: a task that raises or times out, a worker killed, a resumed sweep."""

from __future__ import annotations

import os
import signal

from sweepkit import FailingFlight, jsonl, tasks_of

from companion.sweep import ClusterSpec, FlightRun, ResultStore, open_client, run_sweep
from companion.sweep.runner import attempt_task


def test_a_task_that_raises_is_recorded_with_its_error_and_retried_once(client, tmp_path):
    tasks = tasks_of(tmp_path, seeds=4)
    marks = tmp_path / "marks"
    marks.mkdir()
    flight = FailingFlight(marks, failures={1: 1, 2: 5})  # seed 1 fails once, seed 2 always
    out = tmp_path / "out"
    with ResultStore(out) as store:
        tally = run_sweep(tasks, flight, store, client=client, timeout_s=60)
        rows = {r["seed"]: r for r in store.rows([t.task_id for t in tasks])}
    assert (tally.ok, tally.failed, tally.retried) == (3, 1, 2)
    assert rows[0]["status"] == "ok" and rows[0]["attempt"] == 1 and rows[0]["figure"] == 0.0
    assert rows[1]["status"] == "ok" and rows[1]["attempt"] == 2 and rows[1]["figure"] == 1.0
    assert rows[2]["status"] == "failed" and rows[2]["attempt"] == 2
    assert rows[2]["error"] == "RuntimeError: seed 2 attempt 2 broke"
    first = [r for r in jsonl(out) if r["seed"] == 1]
    assert [(r["status"], r["attempt"]) for r in first] == [("failed", 1), ("ok", 2)]
    assert first[0]["error"] == "RuntimeError: seed 1 attempt 1 broke"
    # run again: every task finished (the failure on its last attempt too), nothing runs
    with ResultStore(out) as store:
        again = run_sweep(tasks, flight, store, client=client, timeout_s=60)
    assert (again.before, again.ok, again.failed) == (4, 0, 0)
    assert len(jsonl(out)) == 6


def test_a_flight_past_its_timeout_is_failed_twice_and_says_so(client, tmp_path):
    tasks = tasks_of(tmp_path)  # a flight takes a second or more; 10 ms is never enough
    with ResultStore(tmp_path / "out") as store:
        tally = run_sweep(tasks, FlightRun(tmp_path / "out"), store, client=client, timeout_s=0.01)
        (row,) = store.rows([tasks[0].task_id])
    assert (tally.failed, tally.retried) == (1, 1)
    assert row["status"] == "failed" and row["attempt"] == 2
    assert row["error"] == "TaskTimeout: took longer than 0.01 s"


def test_a_worker_killed_mid_sweep_loses_nothing_and_doubles_nothing(tmp_path):
    tasks = tasks_of(tmp_path, seeds=6)
    out = tmp_path / "out"
    killed = []

    with open_client(ClusterSpec(workers=2)) as client:
        pids = client.run(os.getpid)

        def kill_after_the_second(record, tally):
            if tally.done == 2 and not killed:  # the worker that sent it is on its next flight
                address = record["worker"].split()[0]
                os.kill(pids[address], signal.SIGKILL)
                killed.append(address)

        with ResultStore(out) as store:
            tally = run_sweep(
                tasks,
                FlightRun(out),
                store,
                client=client,
                timeout_s=120,
                on_record=kill_after_the_second,
            )
            rows = store.rows([t.task_id for t in tasks])
    assert killed
    assert (tally.ok, tally.failed, tally.retried) == (6, 0, 0)
    assert sorted(r["task_id"] for r in jsonl(out)) == sorted(t.task_id for t in tasks)
    assert all(r["status"] == "ok" for r in rows)
    # a task is a pure function of its inputs: flown here, it gives the worker's figures
    mine = attempt_task(FlightRun(tmp_path / "here"), tasks[5], 120, 1)
    theirs = next(r for r in rows if r["task_id"] == tasks[5].task_id)
    same = ("hausdorff_m", "samples", "path_length_m", "flight_time_s", "outcome")
    assert {k: mine[k] for k in same} == {k: theirs[k] for k in same}


def test_a_benchmark_s_rows_come_in_its_order_and_a_task_failed_twice_raises(tmp_path, capsys):
    import pytest

    from companion.sweep import SweepFailed, sweep_rows

    tasks = tasks_of(tmp_path, seeds=[3, 1, 2])
    marks = tmp_path / "marks"
    marks.mkdir()
    flight = FailingFlight(marks, failures={1: 1, 2: 2})  # seed 1 once, seed 2 twice
    with pytest.raises(SweepFailed, match="seed 2 attempt 2 broke"):
        sweep_rows(tasks, flight, cluster=ClusterSpec(workers=1))
    rows = sweep_rows(tasks, flight, cluster=ClusterSpec(workers=1))  # every attempt now fine
    assert [r["figure"] for r in rows] == [3.0, 1.0, 2.0]
    assert "3/3  ok 3" in capsys.readouterr().err  # the progress line, on stderr
