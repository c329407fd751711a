"""Whole flights over real UDP on loopback (127.0.0.1), PX4 and ArduPilot, scored.

Each flies paper scene 2 with the paper's adaptive EKF tracker from take-off
to landing, and its boundary must be no worse than 1.2x the offline
simulation's (``companion simulate``: same scene, method and seed), both
scored the same way: Hausdorff distance to the true level set at the
flight's own beta through the start.

PX4 goes through ``companion demo`` (the fake autopilot as a child process);
ArduPilot runs the fake in this process, on the same event loop.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from harness import flight_hausdorff_m, merge, offline_hausdorff_m, write_mission

from companion.cli import main
from companion.config import load_mission, load_sim_mission
from companion.mavlink.clock import AutopilotClock
from companion.mavlink.connection import MavLink
from companion.mission.phases import MissionPhase
from companion.mission.record import FlightRecord
from companion.mission.runner import MissionRunner
from fakeautopilot.modes import Flavour
from fakeautopilot.server import FakeAutopilot

# Low, one reading per dwell: shorter in sim time, the same for the offline
# simulation (which reads once per target at any dwell). At 20x the failsafes'
# 3 s are 150 ms of wall time, which a loaded machine stalls a process for:
# these flights are about the boundary (the failsafes are test_failsafes', on
# the fake clock), so their timeouts get room.
UDP_MISSION: dict[str, Any] = {
    "mission": {
        "altitude_m": 2.0,
        "sample_dwell_s": 0.2,
        "failsafes": {"link_timeout_s": 10.0, "sensor_timeout_s": 10.0},
    }
}
WORSE_AT_MOST = 1.2


def test_px4_over_udp_via_companion_demo(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # Likewise PX4's 1 s offboard-loss timeout (50 ms of wall time at 20x). 5 s
    # (250 ms of wall time) was once not enough at the end of a whole CI run: the
    # fake left OFFBOARD for AUTO.LOITER mid-loop. 20 s is 1 s of wall time.
    slack = {"sim": {"vehicle": {"offboard_loss_timeout_s": 20.0}}}
    path = write_mission(tmp_path, merge(UDP_MISSION, slack))
    out = tmp_path / "out"
    argv = ["demo", str(path), "--out", str(out), "--flavour", "px4", "--speedup", "20"]
    assert main(argv) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["outcome"] == "done" and summary["status"] == "closed"
    offline = offline_hausdorff_m(load_mission(path))
    flown = summary["evaluation"]["hausdorff_m"]
    assert flown <= WORSE_AT_MOST * offline, (flown, offline)
    assert summary["messages_ignored"]["echo"] > 0  # PX4 re-emitted the sensor; not used
    assert "Hausdorff" in capsys.readouterr().out
    assert (out / "flight.jsonl").stat().st_size > 0


async def test_ardupilot_over_udp_in_process(tmp_path: Path) -> None:
    path = write_mission(tmp_path, UDP_MISSION)
    mission = load_mission(path)
    # in lockstep (docs/mavlink.md): the fake's time waits for the companion's answer to
    # each tick, so a host too busy for 20x (two copies of the suite at once) flies the
    # same flight; without it a dwell of 0.2 s at 20x was 10 ms of wall time, which
    # scheduling jitter alone could cost a reading
    speedup = 20.0
    fake = FakeAutopilot(
        load_sim_mission(path),
        flavour=Flavour.ARDUPILOT,
        listen=["udpin:127.0.0.1:0"],
        speedup=speedup,
        lockstep=True,
    )
    async with fake:
        _, port = fake.address("udpin:127.0.0.1:0")
        url = f"udpout:127.0.0.1:{port}"
        clock = AutopilotClock(speedup, lockstep=True)
        async with MavLink.from_url(url, clock=clock) as link:
            with FlightRecord(tmp_path / "flight.jsonl") as record:
                runner = MissionRunner(mission, link, record, say=lambda line: None, lockstep=True)
                outcome = await runner.run()
    assert outcome.phase is MissionPhase.DONE, outcome.events
    assert outcome.status is not None and outcome.status.state.value == "closed"
    assert fake.handler_errors == 0 and not fake.vehicle.armed
    flown, offline = flight_hausdorff_m(mission, outcome), offline_hausdorff_m(mission)
    assert flown <= WORSE_AT_MOST * offline, (flown, offline)
