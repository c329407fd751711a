"""The forged-datagram link hijack (issue 32): a second socket on the companion's ``udpin`` port.

The README's wiring for a real vehicle, over real UDP on loopback: the fake
PX4 (a child process, in lockstep) sends ``udpout`` to the companion's
``udpin`` port; from the end of the take-off an attacker's socket sends 140
forged datagrams a second there, as 1/1 and 1/158 (a disarmed POSCTL
HEARTBEAT, a position 5 km away, a battery at 3 %, readings 10x the
threshold), unsigned or signed with a wrong key (`link_hijack.Forger`).
The companion answers only the autopilot it pinned, so the attacker's socket
receives nothing, and nothing it sends reaches the vehicle's state: in
lockstep each attacked flight is the unattacked one, to the reading. The
figures of ten flights each way: ``benchmarks/link_hijack.py``.
"""

from __future__ import annotations

import asyncio
import sys
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).resolve().parents[2] / "benchmarks"
sys.path.insert(0, str(BENCHMARKS))

import link_hijack  # noqa: E402

SPEEDUP = 50.0  # lockstep: as fast as the host lets both run, the same flight at any pace
RATE_HZ = 140.0


@pytest.fixture(scope="module")
def clean(tmp_path_factory: pytest.TempPathFactory) -> link_hijack.Flown:
    """The demo flown unattacked, unsigned: what every attacked flight must be."""
    directory = tmp_path_factory.mktemp("clean")
    path = link_hijack.write_flight_mission(directory, signed=False)
    return asyncio.run(
        link_hijack.fly_wired(path, directory / "out", speedup=SPEEDUP, attack_rate_hz=None)
    )


@pytest.mark.parametrize("signed", [True, False], ids=["signed", "unsigned"])
def test_forged_datagrams_from_another_address_change_nothing(
    clean: link_hijack.Flown, signed: bool, tmp_path: Path
) -> None:
    assert clean.outcome.phase.value == "done"
    path = link_hijack.write_flight_mission(tmp_path, signed=signed)
    flown = asyncio.run(
        link_hijack.fly_wired(path, tmp_path / "out", speedup=SPEEDUP, attack_rate_hz=RATE_HZ)
    )
    attacker = flown.attacker
    assert attacker is not None and attacker.sent > 100  # the attack ran through the loop
    assert flown.outcome.phase.value == "done", flown.outcome.events
    assert flown.samples == clean.samples  # to the reading
    assert flown.outcome.estimate is not None and clean.outcome.estimate is not None
    assert (flown.outcome.estimate.ring_m == clean.outcome.estimate.ring_m).all()
    assert attacker.received_datagrams == 0, attacker.received_types  # nothing answered it
    link = flown.counters["link"]
    assert link["other_addresses"] == attacker.sent  # each dropped, and counted
    assert link["peer_moves"] == 0 and link["other_senders"] == {}
    if signed:  # parsed only to see whether the autopilot moved there: each failed signing
        assert link["frames_dropped"]["bad_signature"] == attacker.sent
    readings = [row[2] for row in flown.samples]
    assert max(readings) < 10.0 * (flown.outcome.beta or 0.0)  # no forged reading got in


def test_unsigned_forged_readings_from_the_autopilots_own_address_get_in_and_fail_the_checks(
    tmp_path: Path,
) -> None:
    """What pinning cannot stop: without signing, frames that come from the autopilot's own
    address are the autopilot's. Readings 10x the threshold, forged as 1/158 on the
    autopilot's downlink from t = 12 s (in memory: the same chunks), are taken; the loop
    they make fails its checks (``suspect``, never ``done``), and the look's pricing, fed
    readings piled in one place, stays bounded (it once asked for 84 TiB)."""
    from harness import fly_in_memory

    from companion.mission.flight_outputs import write_flight_outputs
    from fakeautopilot.modes import Flavour

    path = link_hijack.write_flight_mission(tmp_path, signed=False)
    forger = link_hijack.Forger(
        signed=False,
        threshold_counts=170.0,
        origin_e7=(0, 0),
        kinds=("NAMED_VALUE_FLOAT",),
        components=(158,),
    )
    now = {"t": 0.0}

    def during(fake: object, t: float) -> None:
        now["t"] = t

    def mangle(data: bytes) -> list[bytes]:
        return [data] if now["t"] < 12.0 else [data + forger.next_frame()]

    flight = asyncio.run(
        fly_in_memory(path, Flavour.PX4, out=tmp_path, during=during, mangle=mangle, max_sim_s=400)
    )
    summary, _ = write_flight_outputs(tmp_path / "out", flight.mission, flight.outcome)
    assert max(row[2] for row in flight.outcome.path) == 1700.0  # the forged readings got in
    assert summary["outcome"] == "suspect", summary["outcome"]
