"""A signed flight over real UDP on loopback: ``companion demo --signing-key``, ArduPilot.

The fake autopilot runs as a child process holding the same key (ArduPilot:
signing on as soon as it holds one), so every frame both ways crosses a
real socket signed, and the companion's checks meet pymavlink's signer in
another process.
"""

from __future__ import annotations

import json
import re
import time
from pathlib import Path

import pytest
from harness import FAST, merge, write_mission
from test_udp import UDP_MISSION

from companion.cli import main
from companion.mavlink.signing import signing_timestamp


def test_a_signed_demo_flight_over_udp_completes(tmp_path: Path) -> None:
    key = tmp_path / "isoline.key"
    key.write_text("a passphrase both ends hash alike\n")
    path = write_mission(tmp_path, merge(UDP_MISSION, FAST))
    out = tmp_path / "out"
    argv = ["demo", str(path), "--out", str(out), "--flavour", "ardupilot", "--speedup", "20"]
    assert main([*argv, "--signing-key", str(key)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["outcome"] == "done"
    link = summary["link"]
    assert link["signing"] == "required" and link["frames_signed"] > 1000
    assert link["frames_dropped"] == {"unsigned": 0, "bad_signature": 0, "replayed": 0}
    from companion.config import read_signing_key

    secret = read_signing_key(key)
    for written in out.iterdir():  # the key is never written, in any form
        data = written.read_bytes()
        assert b"passphrase both ends" not in data and secret not in data
        assert secret.hex().encode() not in data


def test_a_companion_whose_clock_went_back_a_day_signs_from_the_timestamp_it_kept(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """An onboard computer without a real-time clock, flown twice a day behind the autopilot.

    The first flight has nothing kept: its first frames (the heartbeats a ``udpout`` link
    sends before it hears the autopilot) are a day behind, replays to the autopilot, until
    the companion takes the autopilot's newer timestamps from its signed frames. The second
    signs from the timestamp the first kept (the key file's ``.timestamp``): nothing of it
    is a replay.
    """
    from companion.mavlink.signing_store import TimestampStore

    key = tmp_path / "isoline.key"
    key.write_text("a passphrase both ends hash alike\n")
    path = write_mission(tmp_path, merge(UDP_MISSION, FAST))
    real = time.time
    monkeypatch.setattr(time, "time", lambda: real() - 86400.0)
    refused = []
    for flight in ("first", "second"):
        out = tmp_path / flight
        argv = ["demo", str(path), "--out", str(out), "--flavour", "px4", "--speedup", "20"]
        assert main([*argv, "--signing-key", str(key)]) == 0
        assert json.loads((out / "summary.json").read_text())["outcome"] == "done"
        log = (out / "fakeautopilot.log").read_text()
        refused.append(re.search(r"signing dropped unsigned (\d+), bad_signature (\d+), "
                                 r"replayed (\d+)", log).groups())  # fmt: skip
        if flight == "first":
            kept = TimestampStore(key.with_name("isoline.key.timestamp")).kept
            assert kept is not None and kept > signing_timestamp(real() - 60.0)
    (_, _, replayed_first), second = refused
    assert int(replayed_first) > 0  # the clock a day behind, and nothing kept
    assert second == ("0", "0", "0")
