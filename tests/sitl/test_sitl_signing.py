"""MAVLink 2 signing against ArduCopter SITL, which implements it (issue 32, item 4).

One SITL, two flights of the demo:

1. The SITL holds no key. The companion sends it one with SETUP_SIGNING
   (``link.signing.setup``) on its second port, TCP 5762 (SERIAL1: ArduPilot
   takes unsigned frames on channel 0, its "USB", so the companion is not on
   5760), and flies signed; the standalone sensor, holding the same key, is on
   5760.
2. The companion's clock set back a day (an onboard computer without a
   real-time clock), the key already in the SITL's storage: the companion
   signs from the timestamp the first flight kept, and flies ``done`` again.

The companion runs in this process (``companion.cli.main``), so its clock is
this process's ``time.time``, set back with monkeypatch.
"""

from __future__ import annotations

import contextlib
import json
import socket
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import yaml
from sitlkit import BIN, PX4_HOME, ardupilot, mission_at, px4

from companion.cli import main
from companion.flight.fake_process import die_with_parent
from companion.mavlink.signing_store import TimestampStore

AP_HOME = {"lat_deg": 36.4440, "lon_deg": 136.5930, "alt_m": 0.0}
THRESHOLD = 160.0
SPEEDUP = 5.0


@contextlib.contextmanager
def _sensor(mission: Path, url: str, key: Path, log: Path) -> Iterator[None]:
    with log.open("wb") as fh:
        cmd = [str(BIN / "fakeautopilot"), "sensor", str(mission), "--attach", url]
        cmd += ["--speedup", f"{SPEEDUP:g}", "--signing-key", str(key)]
        node = subprocess.Popen(
            cmd,
            stdout=subprocess.DEVNULL,
            stderr=fh,
            preexec_fn=die_with_parent,
        )
        try:
            yield
        finally:
            node.terminate()
            node.wait(timeout=10)


def _wait_listening(port: int, timeout_s: float = 120.0) -> None:
    """Until ArduPilot's second port listens: once the first has a client and it booted."""
    deadline = time.monotonic() + timeout_s
    while True:
        with socket.socket() as probe:
            if probe.connect_ex(("127.0.0.1", port)) == 0:
                return
        assert time.monotonic() < deadline, f"nothing listens on {port}"
        time.sleep(0.5)


@pytest.mark.ardupilot
def test_a_signed_flight_on_ardupilot_sets_its_key_and_flies_again_a_day_behind(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    key = tmp_path / "isoline.key"
    key.write_text("isoline on ardupilot sitl\n")
    signing = {"key_file": str(key), "required": True}
    base = mission_at("demo.yaml", tmp_path, AP_HOME, threshold=THRESHOLD)
    first_mission = tmp_path / "first.yaml"
    second_mission = tmp_path / "second.yaml"
    data = yaml.safe_load(base.read_text())
    first_mission.write_text(
        yaml.safe_dump({**data, "link": {"signing": {**signing, "setup": True}}}, sort_keys=False)
    )
    second_mission.write_text(yaml.safe_dump({**data, "link": {"signing": signing}}))
    summaries = []
    real = time.time
    with (
        ardupilot(AP_HOME, speedup=SPEEDUP) as stack,
        _sensor(base, "tcp:127.0.0.1:5760", key, tmp_path / "sensor.log"),
    ):
        _wait_listening(5762)
        for name, mission in (("first", first_mission), ("second", second_mission)):
            if name == "second":
                kept = TimestampStore(key.with_name("isoline.key.timestamp")).kept
                assert kept is not None  # the first flight kept its last timestamp
                monkeypatch.setattr(time, "time", lambda: real() - 86400.0)
            out = tmp_path / name
            code = main(["fly", str(mission), "--connect", "tcp:127.0.0.1:5762",
                         "--out", str(out), "--speedup", f"{stack.speedup:g}"])  # fmt: skip
            summary = json.loads((out / "summary.json").read_text())
            summaries.append(summary)
            assert code == 0, summary.get("failsafe")
            assert summary["outcome"] == "done"
    for summary in summaries:
        link = summary["link"]
        assert link["signing"] == "required"
        assert link["frames_signed"] > 1000  # ArduPilot signed what it sent
        assert link["frames_dropped"]["bad_signature"] == 0
        assert link["frames_dropped"]["replayed"] == 0


@pytest.mark.px4
def test_px4_sitl_does_not_sign_and_a_signed_mission_is_refused_before_anything_moves(
    tmp_path: Path,
) -> None:
    """The PX4 built here (docs/sitl.md) has no MAVLink signing: SETUP_SIGNING is ignored and
    nothing it sends is signed. ``link.signing.setup`` then ends at the connect, disarmed."""
    key = tmp_path / "isoline.key"
    key.write_text("isoline on px4 sitl\n")
    data = yaml.safe_load(
        mission_at("demo.yaml", tmp_path, PX4_HOME, threshold=THRESHOLD).read_text()
    )
    data["link"] = {"signing": {"key_file": str(key), "setup": True}}
    mission = tmp_path / "signed.yaml"
    mission.write_text(yaml.safe_dump(data, sort_keys=False))
    with px4(speed_factor=SPEEDUP) as stack:
        out = tmp_path / "out"
        code = main(["fly", str(mission), "--connect", stack.companion_url, "--out", str(out)])
    assert code == 2
    summary = json.loads((out / "summary.json").read_text())
    assert summary["outcome"] == "no_link"
    assert "SETUP_SIGNING: PX4 sent no signed frame" in summary["message"]
