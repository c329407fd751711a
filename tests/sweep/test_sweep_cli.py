"""``companion sweep`` end to end: Ctrl-C and again, a cluster started apart, MAVLink flights."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest
from sweepkit import fakes_running, jsonl, tasks_of, write_spec

from companion.cli import main
from companion.sweep import ClusterSpec, FlightRun, ResultStore, open_client, run_sweep

BIN = Path(sys.executable).parent
RUN_FIGURES = ("wall_s", "worker", "outputs")  # where and how long: not the flight's figures


def table(out: Path) -> dict[str, dict]:
    rows = pq.read_table(out / "results.parquet").to_pylist()
    assert len({r["task_id"] for r in rows}) == len(rows)
    return {r["task_id"]: {k: v for k, v in r.items() if k not in RUN_FIGURES} for r in rows}


def wait_for(what, timeout_s: float = 300.0, every_s: float = 0.2):
    deadline = time.monotonic() + timeout_s
    while not (found := what()):
        assert time.monotonic() < deadline, f"waited {timeout_s:g} s"
        time.sleep(every_s)
    return found


def stop(child: subprocess.Popen) -> None:
    with contextlib.suppress(ProcessLookupError):
        os.killpg(child.pid, signal.SIGTERM)
    try:
        child.wait(timeout=30)
    except subprocess.TimeoutExpired:
        os.killpg(child.pid, signal.SIGKILL)
        child.wait()


def test_a_sweep_stopped_with_ctrl_c_runs_only_what_was_left_when_run_again(tmp_path):
    spec = write_spec(tmp_path, seeds=8)
    out = tmp_path / "out"
    cmd = [str(BIN / "companion"), "sweep", str(spec), "--out", str(out), "--workers", "2"]
    # its own process group, as a terminal's foreground job: Ctrl-C reaches every process in it
    child = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True
    )
    try:
        wait_for(lambda: (out / "results.jsonl").exists() and len(jsonl(out)) >= 2)
        os.killpg(child.pid, signal.SIGINT)
        said, _ = child.communicate(timeout=120)
    finally:
        stop(child)
    assert child.returncode == 130, said
    assert "stopped:" in said and "Traceback" not in said
    before = {r["task_id"] for r in jsonl(out)}
    assert 2 <= len(before) < 8
    assert set(table(out)) == before  # the table of what finished was written on the way out

    again = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stdout + again.stderr
    assert f"{len(before)} finished before" in again.stdout
    records = jsonl(out)
    assert len(records) == 8 and len({r["task_id"] for r in records}) == 8  # none flown twice
    assert len(table(out)) == 8
    assert (out / "summary.md").exists() and (out / "box_paper-scene2.png").exists()


def test_a_cluster_started_apart_gives_the_embedded_cluster_s_table(tmp_path):
    spec = write_spec(tmp_path, seeds=2, methods=["contour", "adaptive"])
    file = tmp_path / "scheduler.json"
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "start_new_session": True}
    scheduler = subprocess.Popen(
        [
            str(BIN / "dask"),
            "scheduler",
            "--host",
            "127.0.0.1",
            "--port",
            "0",
            "--dashboard-address",
            "127.0.0.1:0",
            "--scheduler-file",
            str(file),
        ],
        **quiet,
    )
    workers = None
    try:
        wait_for(lambda: file.exists() and file.stat().st_size > 0, 60)
        address = json.loads(file.read_text())["address"]
        workers = subprocess.Popen(
            [
                str(BIN / "dask"),
                "worker",
                "--scheduler-file",
                str(file),
                "--nworkers",
                "2",
                "--nthreads",
                "1",
                "--host",
                "127.0.0.1",
                "--no-dashboard",
            ],
            **quiet,
        )
        assert (
            main(["sweep", str(spec), "--out", str(tmp_path / "apart"), "--scheduler", address])
            == 0
        )
    finally:
        for child in (workers, scheduler):
            if child is not None:
                stop(child)
    assert main(["sweep", str(spec), "--out", str(tmp_path / "embedded"), "--workers", "2"]) == 0
    apart, embedded = table(tmp_path / "apart"), table(tmp_path / "embedded")
    assert len(apart) == 4
    assert apart == embedded


@pytest.mark.filterwarnings("ignore::pytest.PytestUnhandledThreadExceptionWarning")
def test_mavlink_flights_on_two_workers_leave_no_fake_behind_a_killed_worker(tmp_path):
    tasks = tasks_of(tmp_path, seeds=2, mode="mavlink", mavlink={"speedup": 200})
    out = tmp_path / "out"
    marker = str(tmp_path)
    killed: list[tuple[int, int]] = []

    def kill_a_worker_mid_flight(pids: set[int]) -> None:
        fake = wait_for(lambda: [p for p in fakes_running(marker) if _parent(p) in pids])[0]
        worker = _parent(fake)
        os.kill(worker, signal.SIGKILL)
        killed.append((worker, fake))

    with open_client(ClusterSpec(workers=2)) as client:
        pids = set(client.run(os.getpid).values())
        killer = threading.Thread(target=kill_a_worker_mid_flight, args=(pids,), daemon=True)
        killer.start()
        with ResultStore(out) as store:
            tally = run_sweep(
                tasks, FlightRun(out, speedup=200), store, client=client, timeout_s=300
            )
            rows = store.rows([t.task_id for t in tasks])
        killer.join(timeout=1)
    assert killed, "no worker was killed mid-flight"
    assert (tally.ok, tally.failed) == (2, 0)
    assert sorted(r["task_id"] for r in jsonl(out)) == sorted(t.task_id for t in tasks)
    assert all(r["outcome"] == "done" for r in rows), [r.get("outcome") for r in rows]
    # the killed worker's fake died with it; every other one was stopped by its task
    wait_for(lambda: not fakes_running(marker), 10)
    ports = {
        json.loads((out / "flights" / t.task_id / "summary.json").read_text()).get("mission_name")
        for t in tasks
    }
    assert ports


def _parent(pid: int) -> int | None:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    return int(stat.rsplit(")", 1)[1].split()[1])
