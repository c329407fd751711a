"""MAVLink 2 signing end to end, in memory: a signed flight, and one under attack.

Both ends hold the key (the companion from the mission's ``link.signing``,
the fake PX4 from its SD card, ``MAV_SIGN_CFG`` 2). During the attacked
flight 1000 unsigned, 1000 wrongly signed and 1000 replayed frames (each
kind in turn a position 100 m away, a HEARTBEAT saying LAND and a RAD_CPS
reading; `attack.Attacker`) are put on the autopilot's link: the flight
must be the clean one, frame for frame, and every bad frame counted in
summary.json by its reason.
"""

from __future__ import annotations

import asyncio
import json
from pathlib import Path

import numpy as np
import pytest
from attack import Attacker
from harness import FAST, Flight, assert_done, fly_in_memory, merge, write_mission

from companion.config import read_signing_key
from companion.mission.flight_outputs import write_flight_outputs
from fakeautopilot.modes import Flavour

PASSPHRASE = "isoline signing test\n"
SIGNED = {"link": {"signing": {"key_file": "key.txt"}}, "sim": {"vehicle": {"sign_cfg": 2}}}
BAD_KINDS = ("unsigned", "bad_signature", "replayed")


def _fly(directory: Path, attacker: Attacker | None = None) -> Flight:
    directory.mkdir(parents=True, exist_ok=True)
    (directory / "key.txt").write_text(PASSPHRASE)
    path = write_mission(directory, merge(FAST, SIGNED))
    return asyncio.run(
        fly_in_memory(
            path,
            Flavour.PX4,
            out=directory,
            fake_signing_key=read_signing_key(directory / "key.txt"),
            mangle=attacker,
            during=None if attacker is None else attacker.tick,
        )
    )


@pytest.fixture(scope="module")
def clean(tmp_path_factory: pytest.TempPathFactory) -> Flight:
    return _fly(tmp_path_factory.mktemp("signed"))


@pytest.fixture(scope="module")
def attacked(tmp_path_factory: pytest.TempPathFactory) -> tuple[Flight, Attacker]:
    attacker = Attacker(BAD_KINDS, flavour=Flavour.PX4, count=1000, start_s=20.0)
    return _fly(tmp_path_factory.mktemp("attacked"), attacker), attacker


def test_a_signed_flight_completes_with_every_frame_signed(clean: Flight) -> None:
    assert_done(clean)
    link = clean.summary["link"]
    assert link["signing"] == "required"
    assert link["frames_dropped"] == {"unsigned": 0, "bad_signature": 0, "replayed": 0}
    assert link["frames_signed"] == clean.codec_stats.messages > 1000
    assert clean.fake.signing.active and not clean.fake.signing.dropped  # ours were all signed


def test_bad_frames_change_nothing_and_are_all_counted(
    clean: Flight, attacked: tuple[Flight, Attacker], tmp_path: Path
) -> None:
    flight, attacker = attacked
    assert attacker.done(), attacker.sent  # all 3000 went in while the mission flew
    assert_done(flight)
    assert flight.outcome.estimate is not None and clean.outcome.estimate is not None
    np.testing.assert_array_equal(flight.outcome.estimate.ring_m, clean.outcome.estimate.ring_m)
    assert flight.outcome.path == clean.outcome.path  # every reading, where and what it was
    assert flight.wire.up == [] or len(flight.wire.up) == len(clean.wire.up)
    summary, _ = write_flight_outputs(tmp_path, flight.mission, flight.outcome)
    written = json.loads((tmp_path / "summary.json").read_text())
    assert written["link"]["frames_dropped"] == {
        "unsigned": 1000,
        "bad_signature": 1000,
        "replayed": 1000,
    }
    assert written["outcome"] == "done" == summary["outcome"]
    assert written["readings_accepted"] == clean.summary["readings_accepted"]
