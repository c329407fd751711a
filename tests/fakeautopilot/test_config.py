"""sim.vehicle / sim.faults in mission files: defaults, errors naming file and field."""

from __future__ import annotations

from pathlib import Path

import pytest
from fakekit import MISSIONS

from companion.config import ConfigError, FaultsConfig, VehicleConfig, load_sim_mission
from fakeautopilot.clock import SimClock


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "m.yaml"
    path.write_text(text)
    return path


def test_every_mission_file_loads_with_defaults() -> None:
    paths = sorted(MISSIONS.glob("*.yaml"))
    assert paths
    for path in paths:
        mission = load_sim_mission(path)
        assert isinstance(mission.sim.vehicle, VehicleConfig)
        assert isinstance(mission.sim.faults, FaultsConfig)


def test_vehicle_and_faults_sections_are_typed(tmp_path: Path) -> None:
    path = write(
        tmp_path,
        "origin: {lat_deg: 1, lon_deg: 2}\n"
        "sim:\n"
        "  vehicle: {home_m: [1.0, 2.0], max_speed_horizontal_m_s: 0.5}\n"
        "  faults:\n"
        "    seed: 9\n"
        "    link: {loss_up_probability: 0.1, blackouts: [{start_s: 1, duration_s: 2}]}\n"
        "    deny_commands: [{command: 400}]\n",
    )
    mission = load_sim_mission(path)
    assert mission.sim.vehicle.home_m == (1.0, 2.0)
    assert mission.sim.faults.link.blackouts[0].duration_s == 2
    assert mission.sim.faults.deny_commands[0].command_id == 400


@pytest.mark.parametrize(
    ("yaml_text", "field", "message"),
    [
        ("sim: {vehicle: {max_speed_m_s: 1}}", "sim.vehicle.max_speed_m_s", "unknown key"),
        ("sim: {vehicle: {takeoff_alt_m: -1}}", "sim.vehicle.takeoff_alt_m", "greater than 0"),
        (
            "sim: {faults: {link: {loss_up_probability: 2}}}",
            "sim.faults.link.loss_up_probability",
            "less than or equal to 1",
        ),
        ("sim: {faults: {reboots: [{at: 3}]}}", "sim.faults.reboots.0.at_s", "Field required"),
        ("sim: {vehicle: {battery_full_v: 10}}", "sim.vehicle", "battery_empty_v must be below"),
    ],
)
def test_errors_name_file_and_dotted_field(
    tmp_path: Path, yaml_text: str, field: str, message: str
) -> None:
    path = write(tmp_path, yaml_text)
    with pytest.raises(ConfigError) as info:
        load_sim_mission(path)
    assert info.value.path == str(path) and info.value.field == field
    assert message in info.value.message
    assert str(info.value).startswith(f"{path}: {field}: ")


def test_clock_steps_behind_when_it_cannot_keep_up() -> None:
    clock = SimClock(speedup=4.0, wall_start_s=10.0)
    assert clock.deadline_s(2.0) == 10.5
    clock.advance(2.0)
    clock.advance(1.0)  # never backwards
    assert clock.t == 2.0
    assert clock.lag_s(10.5) == 0.0 and clock.lag_s(11.0) == 2.0
    with pytest.raises(ValueError):
        SimClock(speedup=0)
