"""Resume (issue 24 item 4): a flight killed mid-loop and flown on with ``--resume DIR``.

``companion demo`` over loopback UDP in lockstep with its fake autopilot,
SIGKILLed once its record says the loop is 30, 60 or 90 % round (the fake
dies with it: ``PR_SET_PDEATHSIG``), then ``companion demo --resume DIR``
against a fresh fake on the ground (a battery swap, as far as the vehicle
knows). Each ends with one boundary from both parts, scored against the
ground truth like the unbroken demo's.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
from harness import write_mission

from companion.cli import main
from companion.mission.record import FlightRecord, read_records
from companion.tracking.records import Measurement

DEMO = Path(__file__).resolve().parents[2] / "missions" / "demo.yaml"
SPEEDUP = "200"  # in lockstep: as fast as the host lets both run, the 5x flight


def _demo(*args: str) -> subprocess.CompletedProcess[str]:
    cmd = [sys.executable, "-m", "companion.cli", "demo", str(DEMO), "--speedup", SPEEDUP, *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600, check=False)


def _swept(record: Path) -> float:
    """The loop's fraction in the last status record written (0 before the first)."""
    try:
        tail = record.read_bytes()[-4096:].decode(errors="replace").splitlines()
    except FileNotFoundError:
        return 0.0
    for line in reversed(tail):
        if '"kind": "status"' in line:
            try:
                return float(json.loads(line).get("swept_fraction") or 0.0)
            except json.JSONDecodeError:
                continue
    return 0.0


def _kill_when_swept(cmd: list[str], out: Path, fraction: float) -> None:
    """``cmd``, a flight into ``out``, SIGKILLed once its record says its loop is ``fraction`` done.

    Polled in wall time: the flight is another process, and its record the
    only word of how far it has got.
    """
    child = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + 300.0
        while child.poll() is None and _swept(out / "flight.jsonl") < fraction:
            assert time.monotonic() < deadline, "the loop never got that far"
            time.sleep(0.01)
        assert child.poll() is None, "the flight ended before it could be killed"
        os.kill(child.pid, signal.SIGKILL)
    finally:
        child.wait(timeout=60)
    assert child.returncode == -signal.SIGKILL


def _killed_at(out: Path, fraction: float) -> None:
    """A demo SIGKILLed as soon as its record says the loop is ``fraction`` round."""
    cmd = [sys.executable, "-m", "companion.cli", "demo", str(DEMO), "--out", str(out)]
    _kill_when_swept([*cmd, "--speedup", SPEEDUP], out, fraction)


def _await_mode(journal: Path, mode: str, timeout_s: float = 120.0) -> None:
    """Until the fake's journal says the vehicle is in ``mode`` (its sim time, not ours)."""
    deadline = time.monotonic() + timeout_s
    while not any(
        r.get("kind") == "state" and r.get("mode") == mode for r in read_records(journal)
    ):
        assert time.monotonic() < deadline, f"the vehicle never went to {mode}"
        time.sleep(0.05)


@pytest.fixture(scope="module")
def unbroken(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    out = tmp_path_factory.mktemp("unbroken")
    done = _demo("--out", str(out))
    assert done.returncode == 0, done.stdout + done.stderr
    summary: dict[str, Any] = json.loads((out / "summary.json").read_text())
    summary["dir"] = out
    return summary


@pytest.mark.parametrize("fraction", [0.3, 0.6, 0.9])
def test_a_flight_killed_mid_loop_and_resumed_maps_the_boundary_as_an_unbroken_one(
    fraction: float, unbroken: dict[str, Any], tmp_path: Path
) -> None:
    out = tmp_path / "flight"
    _killed_at(out, fraction)
    record = out / "flight.jsonl"
    lines = record.read_text().splitlines()
    # crash-safe: every line but perhaps the last (cut mid-write) is whole, and no
    # reading the tracker was given is lost: the last status counts them all, or all
    # but the one being stepped when the kill came
    kept = [json.loads(line) for line in lines[:-1]]
    measured = sum(r["kind"] == "measurement" for r in kept)
    stepped = [r["samples"] for r in kept if r["kind"] == "status"][-1]
    assert measured - stepped in (0, 1), (measured, stepped)
    # a torn line, as a kill mid-write leaves, is cut before the resume appends
    with record.open("a") as fh:
        fh.write('{"kind": "measurement", "t": 3')
    resumed = _demo("--resume", str(out))
    text = resumed.stdout + resumed.stderr
    assert resumed.returncode == 0, text
    assert "Traceback" not in text and "resume: part 2, after" in text
    summary = json.loads((out / "summary.json").read_text())
    assert summary["outcome"] == "done"
    resumed_m = summary["evaluation"]["hausdorff_m"]
    unbroken_m = unbroken["evaluation"]["hausdorff_m"]
    print(
        f"killed at {fraction:.0%}: Hausdorff {resumed_m:.3f} m, unbroken {unbroken_m:.3f} m "
        f"({resumed_m / unbroken_m:.2f}x); parts {summary['parts']}"
    )
    # The 1.2x holds in the median, not flight by flight (docs/results/resume.md):
    # over 15 kill points the resumed demo scored 0.048-0.114 m (median 1.05x) against
    # the unbroken 0.064 m, and the unbroken demo itself scores 0.056-0.091 m when only
    # its 1 cm GPS error's seed changes: the second looks amplify any difference. What
    # holds on every kill point: a map within 2x at its worst place, 1.3x on average
    assert resumed_m <= 2.0 * unbroken_m, (resumed_m, unbroken_m)
    mean_m = summary["evaluation"]["mean_distance_m"]
    assert mean_m <= 1.3 * unbroken["evaluation"]["mean_distance_m"]
    # one summary of both flights: their readings, paths and times
    first, second = summary["parts"]
    assert first["ended"] == "killed" and second["ended"] == "done"
    assert first["samples"] >= measured > 10 and second["samples"] > 10
    assert first["samples"] + second["samples"] == summary["samples"]
    assert summary["path_length_m"] == pytest.approx(
        first["path_length_m"] + second["path_length_m"]
    )
    assert first["flight_time_s"] > 0 and second["flight_time_s"] > 0
    # one record, read as one mission: the replay makes the same boundary
    replayed = tmp_path / "replay"
    assert main(["replay", str(record), "--out", str(replayed)]) == 0
    again = json.loads((replayed / "summary.json").read_text())
    assert again["samples"] == summary["samples"]
    assert [p["samples"] for p in again["parts"]] == [first["samples"], second["samples"]]
    assert again["boundary_area_m2"] == pytest.approx(summary["boundary_area_m2"], rel=1e-6)


def test_a_resume_of_a_flight_that_ended_done_says_so_and_does_not_fly(
    unbroken: dict[str, Any], capsys: pytest.CaptureFixture[str]
) -> None:
    record = unbroken["dir"] / "flight.jsonl"
    before = record.read_bytes()
    assert main(["demo", str(DEMO), "--resume", str(unbroken["dir"])]) == 2
    err = capsys.readouterr().err
    assert "the flight already ended done" in err and "nothing to resume" in err, err
    assert record.read_bytes() == before


def test_a_resume_with_another_mission_names_what_differs(
    unbroken: dict[str, Any], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    record = unbroken["dir"] / "flight.jsonl"
    lines = record.read_text().splitlines()
    killed = tmp_path / "killed"
    killed.mkdir()
    cut = next(i for i, line in enumerate(lines) if '"kind": "end"' in line)
    (killed / "flight.jsonl").write_text("\n".join(lines[:cut]) + "\n")  # no end: resumable
    other = write_mission(tmp_path, {"mission": {"cruise_speed_m_s": 0.5}}, base="demo.yaml")
    assert main(["demo", str(other), "--resume", str(killed)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {other}: differs from the mission recorded in"), err
    assert "mission.cruise_speed_m_s: 1.0 in the record, 0.5 here" in err


def test_a_resume_of_a_directory_without_a_flight_says_so(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["demo", str(DEMO), "--resume", str(tmp_path)]) == 2
    assert "no flight record to resume" in capsys.readouterr().err


def test_readings_are_fsynced_once_a_second_and_every_other_record_at_once(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    synced: list[int] = []
    monkeypatch.setattr(os, "fsync", synced.append)
    with FlightRecord(tmp_path / "flight.jsonl") as record:
        record.write("phase", 0.0, phase="track")
        assert len(synced) == 1
        for k in range(200):  # far quicker than a second of wall time
            record.measurement(Measurement(k * 0.2, (0.0, 0.0), 1.0))
        assert len(synced) <= 3
        record.write("event", 40.0, text="FAILSAFE")
    count = len(synced)
    assert count >= 2
    # flushed as written: a reader sees every line, whatever was synced
    assert sum(r["kind"] == "measurement" for r in read_records(tmp_path / "flight.jsonl")) == 200


def test_a_companion_killed_in_the_air_takes_the_vehicle_back_from_the_autopilots_failsafe(
    tmp_path: Path,
) -> None:
    """PX4 over UDP, the fake started apart (it outlives the companion): killed 40 % round,
    the vehicle is held by PX4's offboard-loss failsafe (COM_OBL_RC_ACT: hold) until
    ``fly --resume`` takes it back in the air and finishes the loop."""
    path = write_mission(
        tmp_path, {"sim": {"vehicle": {"offboard_loss_action": "hold"}}}, base="demo.yaml"
    )
    out, log, journal = tmp_path / "out", tmp_path / "fake.log", tmp_path / "journal.jsonl"
    fake_cmd = [sys.executable, "-m", "fakeautopilot.cli", str(path), "--listen"]
    fake_cmd += ["udpin:127.0.0.1:0", "--flavour", "px4", "--speedup", "5", "--no-status"]
    fake_cmd += ["--journal", str(journal)]
    with log.open("wb") as fh:
        fake = subprocess.Popen(fake_cmd, stdout=fh, stderr=subprocess.STDOUT)
    try:
        from companion.flight.fake_process import wait_until_serving

        port = wait_until_serving(fake, log)
        fly = [sys.executable, "-m", "companion.cli", "fly", str(path), "--speedup", "5"]
        fly += ["--connect", f"udpout:127.0.0.1:{port}"]
        _kill_when_swept([*fly, "--out", str(out)], out, 0.4)
        _await_mode(journal, "HOLD")  # past COM_OF_LOSS_T, PX4 holds (AUTO.LOITER)
        resumed = subprocess.run(
            [*fly, "--resume", str(out)], capture_output=True, text=True, timeout=600, check=False
        )
    finally:
        fake.terminate()
        fake.wait(timeout=30)
    text = resumed.stdout + resumed.stderr
    assert resumed.returncode == 0, text
    assert "resume: the vehicle is in the air (AUTO.LOITER): taking it back" in text, text
    summary = json.loads((out / "summary.json").read_text())
    assert summary["outcome"] == "done"
    assert [p["ended"] for p in summary["parts"]] == ["killed", "done"]


def test_the_runner_lands_for_a_battery_swap_and_the_resume_finishes_the_loop(
    tmp_path: Path,
) -> None:
    """A battery of 150 mAh (36 s at the fake's 15 A) cannot fly the demo's loop: the
    runner lands for a swap, says how to resume, and the resume, on a fresh battery
    (``sim.vehicle`` may differ), finishes it."""
    small = write_mission(
        tmp_path / "small", {"sim": {"vehicle": {"battery_capacity_mah": 150}}}, base="demo.yaml"
    )
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "companion.cli", "demo", "--speedup", SPEEDUP]
    first = subprocess.run(
        [*cmd, str(small), "--out", str(out)], capture_output=True, text=True, timeout=600
    )
    assert first.returncode == 3, first.stdout + first.stderr
    assert "FAILSAFE battery_swap:" in first.stdout and "landing for a battery swap" in first.stdout
    assert f"resume with: companion demo --speedup {SPEEDUP} {small} --resume {out}" in first.stdout
    summary = json.loads((out / "summary.json").read_text())
    assert summary["failsafe"].startswith("battery_swap") and summary["samples"] > 10
    big = write_mission(tmp_path / "big", {}, base="demo.yaml")
    second = subprocess.run(
        [*cmd, str(big), "--resume", str(out)], capture_output=True, text=True, timeout=600
    )
    assert second.returncode == 0, second.stdout + second.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert [p["ended"] for p in summary["parts"]] == ["aborted", "done"]
    assert summary["parts"][0]["failsafe"].startswith("battery_swap")
