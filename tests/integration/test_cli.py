"""``companion`` exit codes: 2 for a bad mission file, flight record or argument; 3 after
a failsafe.

(0, a completed mission, is ``test_udp.py``'s PX4 demo.)
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from harness import faults, merge, write_mission

from companion.cli import main
from companion.config import load_mission


@pytest.mark.parametrize("command", ["check", "fly", "demo"])
def test_a_bad_mission_file_exits_2_and_names_the_field(
    command: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = write_mission(tmp_path, {"mission": {"tracker": {"kp": 1.0}}})
    argv = {
        "check": ["check", str(path)],
        "fly": ["fly", str(path), "--connect", "udpin:127.0.0.1:0", "--out", str(tmp_path)],
        "demo": ["demo", str(path), "--out", str(tmp_path)],
    }[command]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "mission.tracker.kp" in err and str(path) in err
    assert not (tmp_path / "flight.jsonl").exists()  # nothing flew


def test_a_field_too_large_to_simulate_exits_2_naming_the_file_and_the_key(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """The simulator's own error, caught by the CLI as the schema's type (issue 35)."""
    import companion.flight
    from fakeautopilot.truth import check_cells

    def too_large(*args: object, **kwargs: object) -> None:
        check_cells(4000, 4000, 0.01, "sim.field.components")

    monkeypatch.setattr(companion.flight, "map_gap", too_large)
    path = write_mission(tmp_path)
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {path}: sim.field.components: the ground truth needs"), err


@pytest.mark.parametrize(
    ("lines", "said"),
    [
        (None, "cannot read it"),  # no such file
        (["not json", '{"kind": "phase"}'], "no mission record: not a flight.jsonl"),
        ([{"kind": "mission", "mission": {"mission": {}}}], "mission.start_m: Field required"),
        ([None, {"kind": "measurement", "t": 1.0}], "record 2: a measurement without"),
    ],
)
def test_replay_of_a_file_that_is_not_a_flight_exits_2_and_says_why(
    lines: list[object] | None, said: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``None`` in ``lines`` stands for a good mission record; strings are written as they are."""
    flight = tmp_path / "flight.jsonl"
    if lines is not None:
        good = {"kind": "mission", "mission": load_mission(write_mission(tmp_path)).model_dump()}
        records = [good if line is None else line for line in lines]
        flight.write_text("\n".join(r if isinstance(r, str) else json.dumps(r) for r in records))
    assert main(["replay", str(flight), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {flight}: ") and said in err, err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("command", ["simulate", "fly", "demo", "replay"])
def test_an_output_directory_that_cannot_be_made_exits_2_before_anything_flies(
    command: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = write_mission(tmp_path)
    flight = tmp_path / "flight.jsonl"  # a flight record that never took a reading
    flight.write_text(json.dumps({"kind": "mission", "mission": load_mission(path).model_dump()}))
    (tmp_path / "a-file").write_text("")
    out = tmp_path / "a-file" / "out"  # under a file: no directory can be made there
    argv = {
        "simulate": ["simulate", str(path)],
        "fly": ["fly", str(path), "--connect", "udpin:127.0.0.1:0"],
        "demo": ["demo", str(path)],
        "replay": ["replay", str(flight)],
    }[command]
    assert main([*argv, "--out", str(out)]) == 2
    assert f"error: --out {out}: cannot write there" in capsys.readouterr().err


def test_a_connection_url_that_does_not_parse_exits_2_and_names_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = write_mission(tmp_path)
    out = tmp_path / "out"
    assert main(["fly", str(path), "--connect", "udp:14540", "--out", str(out)]) == 2
    assert "error: --connect: 'udp:14540': scheme 'udp' is ambiguous" in capsys.readouterr().err
    assert not out.exists()  # refused before the output directory, the link or the flight


def test_a_truth_file_that_cannot_be_read_exits_2_before_anything_flies(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = write_mission(tmp_path)
    truth = tmp_path / "truth.csv"
    argv = ["fly", str(path), "--connect", "udpin:127.0.0.1:0", "--out", str(tmp_path / "out")]
    for text, why in (
        ("x_east_m,y_north_m\n1.0,two\n", "could not convert"),
        ("", "the header x_east_m,y_north_m"),  # an empty file (--truth /dev/null)
        ("x_east_m,y_north_m\n0,0\n1,0\n", "2 rows of finite"),
    ):
        truth.write_text(text)
        assert main([*argv, "--truth", str(truth)]) == 2
        err = capsys.readouterr().err
        assert f"error: --truth {truth}: not a truth CSV" in err and why in err, err
    assert not (tmp_path / "out" / "flight.jsonl").exists()


def test_a_link_that_will_not_open_exits_2_and_keeps_the_last_flights_record(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = write_mission(tmp_path)
    out = tmp_path / "out"
    out.mkdir()
    (out / "flight.jsonl").write_text('{"kind": "mission"}\n')  # an earlier flight's
    url = "udpin:192.0.2.1:14540"  # TEST-NET-1: no interface of this machine has it
    assert main(["fly", str(path), "--connect", url, "--out", str(out)]) == 2
    assert f"error: --connect: cannot open the link: {url}" in capsys.readouterr().err
    assert (out / "flight.jsonl").read_text() == '{"kind": "mission"}\n'


def test_a_mission_file_that_is_not_text_exits_2_and_says_so(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "mission.yaml"
    path.write_bytes(b"mission:\n  start_m: [1.0, 2.0]\n\xff\xfe")
    assert main(["check", str(path)]) == 2
    assert f"error: {path}: not UTF-8 text" in capsys.readouterr().err


def test_a_bad_speedup_exits_2(tmp_path: Path) -> None:
    path = write_mission(tmp_path)
    assert main(["demo", str(path), "--out", str(tmp_path), "--speedup", "0"]) == 2


def test_a_failsafe_exits_3_and_the_outputs_are_still_written(tmp_path: Path) -> None:
    """The pilot takes over 10 s into the loop of a demo flight (PX4, over UDP)."""
    takeover = faults(pilot_takeovers=[{"at_s": 35, "mode": "position"}])
    path = write_mission(tmp_path, merge({"mission": {"altitude_m": 2.0}}, takeover))
    out = tmp_path / "out"
    assert main(["demo", str(path), "--out", str(out), "--speedup", "20"]) == 3
    summary = json.loads((out / "summary.json").read_text())
    assert summary["outcome"] == "aborted"
    assert summary["failsafe"].startswith("pilot_takeover")
    assert summary["samples"] > 5 and (out / "path_local.csv").exists()
    records = [json.loads(line) for line in (out / "flight.jsonl").read_text().splitlines()]
    assert sum(r["kind"] == "measurement" for r in records) == summary["samples"]


def test_ctrl_c_in_flight_flies_home_writes_what_was_measured_and_exits_3(tmp_path: Path) -> None:
    """The crew's Ctrl-C: the mission ends as a failsafe that returns, not a traceback.

    ``companion demo`` over UDP at 5x; SIGINT once the loop has readings. The
    fake autopilot runs in its own session, so the signal is the companion's.
    """
    path = write_mission(tmp_path, base="demo.yaml")
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "companion.cli", "demo", str(path), "--out", str(out)]
    child = subprocess.Popen(
        [*cmd, "--speedup", "5"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )
    lines = []
    assert child.stdout is not None
    for line in child.stdout:
        lines.append(line)
        if line.startswith("[track"):  # a progress line in the loop: readings taken
            child.send_signal(signal.SIGINT)
            break
    rest, _ = child.communicate(timeout=120)
    text = "".join(lines) + rest
    assert child.returncode == 3, text
    assert "SIGINT: ending the mission and returning" in text and "returning (rtl)" in text
    assert "Traceback" not in text
    summary = json.loads((out / "summary.json").read_text())
    assert summary["failsafe"].startswith("operator_abort")
    assert summary["samples"] > 5  # what the loop had measured, kept and written
    assert (out / "path_local.csv").read_text().count("\n") == summary["samples"] + 1
