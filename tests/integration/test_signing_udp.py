"""A signed flight over real UDP on loopback: ``companion demo --signing-key``, ArduPilot.

The fake autopilot runs as a child process holding the same key (ArduPilot:
signing on as soon as it holds one), so every frame both ways crosses a
real socket signed, and the companion's checks meet pymavlink's signer in
another process.
"""

from __future__ import annotations

import json
from pathlib import Path

from harness import FAST, merge, write_mission
from test_udp import UDP_MISSION

from companion.cli import main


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
