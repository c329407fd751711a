"""The soak's pieces (``benchmarks/soak.py``): the fake's journal against the flight record.

In memory, on the fake clock, seeded: every reading the fake's sensor sent
while the companion was connected is in ``flight.jsonl`` (garbage as
rejected), and the vehicle's end is judged from the fake's journal, not from
the companion's word.
"""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path
from types import ModuleType

import pytest
from harness import Flight, faults, fly_in_memory, merge, write_mission

from companion.mission.phases import MissionPhase
from companion.mission.record import read_records
from fakeautopilot.modes import Flavour

BENCHMARKS = Path(__file__).resolve().parents[2] / "benchmarks"


def _load(name: str) -> ModuleType:
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, BENCHMARKS / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


soak_check = _load("soak_check")

# the demo's scene with the faults of a soak's mission, the sensor's garbage told by its range
NOISY = {
    "sensor": {"valid_range": [0.0, 5000.0]},
    **faults(
        link={"loss_up_probability": 0.1, "loss_down_probability": 0.1},
        sensor={"garbage_probability": 0.1, "dropout_probability": 0.02},
    ),
}


async def fly_journalled(
    tmp_path: Path, flavour: Flavour, overrides: dict, **kwargs: object
) -> tuple[Flight, Path]:
    journal = tmp_path / "journal.jsonl"
    path = write_mission(tmp_path, overrides, base="demo.yaml")
    flight = await fly_in_memory(path, flavour, out=tmp_path, journal=journal, **kwargs)
    return flight, journal


async def test_every_reading_sent_is_in_the_flight_record_the_garbage_as_rejected(
    tmp_path: Path,
) -> None:
    link = {"duplicate_probability": 0.05, "reorder_probability": 0.05}
    flight, journal = await fly_journalled(tmp_path, Flavour.PX4, merge(NOISY, faults(link=link)))
    tally = soak_check.tally_readings(journal, [flight.record_path])
    assert tally.lost == []
    assert tally.expected > 200 and tally.recorded == tally.expected
    assert tally.lost_on_link > 10  # 10 % loss: those never reached the companion
    # each garbage reading the fake sent and the link let through is recorded, rejected
    kinds = {"nan": "nan", "negative": "negative"}
    garbage = [r for r in soak_check.records(journal) if r.get("fault") == "sensor_garbage"]
    sent = {(r["t"]): r for r in soak_check.records(journal) if r.get("kind") == "reading"}
    recorded = [r for r in read_records(flight.record_path) if r["kind"] == "reading"]
    why = {(r["time_boot_ms"], r["value"]): r["rejected"] for r in recorded}
    checked = 0
    for fault in garbage:
        kind = fault["detail"].split(":")[0]
        reading = sent.get(fault["t"])
        if kind not in kinds or reading is None or reading["copies"] == 0:
            continue
        key = (reading["time_boot_ms"], reading["value"])
        if key in why:
            assert why[key] == kinds[kind], (fault, why[key])
            checked += 1
    assert checked > 5
    assert tally.rejected >= checked
    # and the duplicates the link made are recorded as such, not as new readings
    assert any(r["rejected"] == "duplicate" for r in recorded)
    assert flight.outcome.phase is MissionPhase.DONE, flight.outcome.events


async def test_a_reading_the_companion_never_recorded_is_counted_lost(tmp_path: Path) -> None:
    """The check itself: take readings out of a good record and they are found missing."""
    flight, journal = await fly_journalled(tmp_path, Flavour.ARDUPILOT, {})
    lines = flight.record_path.read_text().splitlines()
    readings = [i for i, line in enumerate(lines) if '"kind": "reading"' in line]
    dropped = set(readings[len(readings) // 2 : len(readings) // 2 + 3])
    cut = tmp_path / "cut.jsonl"
    cut.write_text("\n".join(line for i, line in enumerate(lines) if i not in dropped) + "\n")
    assert soak_check.tally_readings(journal, [flight.record_path]).lost == []
    lost = soak_check.tally_readings(journal, [cut]).lost
    assert sorted(r["time_boot_ms"] for r in lost) == sorted(
        json.loads(lines[i])["time_boot_ms"] for i in dropped
    )


@pytest.mark.parametrize("flavour", list(Flavour))
async def test_an_autopilot_reboot_mid_loop_ends_the_mission_with_the_vehicle_safe(
    tmp_path: Path, flavour: Flavour
) -> None:
    """The link goes quiet for the reboot; the autopilot comes back on the ground, disarmed,
    in its boot mode and clock. The companion must see that it has lost the vehicle, keep
    every reading, command nothing that flies it again, and end."""
    reboot = faults(reboots=[{"at_s": 30.0}])
    flight, journal = await fly_journalled(tmp_path, flavour, reboot)
    assert flight.outcome.phase is MissionPhase.ABORTED, flight.outcome.events
    failsafe = flight.outcome.failsafe
    assert failsafe is not None
    assert failsafe.kind == "autopilot_reboot" and "disarmed" in failsafe.message
    if flavour is Flavour.ARDUPILOT:  # it streams only heartbeats until asked again: no
        # clock to see start again, but back disarmed after the silence, as no failsafe is
        assert "without a link" in failsafe.message
    end = soak_check.vehicle_end(journal)
    assert end is not None and end.safe and end.on_ground and not end.armed, end
    tally = soak_check.tally_readings(journal, [flight.record_path])
    assert tally.lost == [] and tally.expected > 50
    states = [r for r in soak_check.records(journal) if r.get("kind") == "state"]
    assert any(r["rebooting"] for r in states)
    after = [r for r in states if r["t"] > 30.0 and not r["rebooting"]]
    assert after and not any(r["armed"] for r in after)  # never armed again
    assert flight.fake.vehicle.time_boot_ms(flight.sim_t) < 1000 * (flight.sim_t - 30.0)


async def test_a_reboot_while_holding_for_the_sensor_is_not_called_a_pilot_takeover(
    tmp_path: Path,
) -> None:
    """The soak's missions 50 and 52: PX4 rebooted while the companion held position for
    a silent sensor; the mode after it (Hold) was taken for a pilot's."""
    dropout = {"dropouts": [{"start_s": 31.0, "duration_s": 5.0}]}
    flight, journal = await fly_journalled(
        tmp_path, Flavour.PX4, faults(reboots=[{"at_s": 34.9}], sensor=dropout)
    )
    failsafe = flight.outcome.failsafe
    assert failsafe is not None and failsafe.kind == "autopilot_reboot", flight.outcome.events
    assert not any("pilot took over" in e for e in flight.outcome.events)
    end = soak_check.vehicle_end(journal)
    assert end is not None and end.on_ground and not end.armed
    assert soak_check.tally_readings(journal, [flight.record_path]).lost == []
