"""The command line as users run it: a subprocess, its tlog, the standalone sensor, the truth."""

from __future__ import annotations

import asyncio
import csv
import math
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fakekit import MavClient, free_port, heartbeats
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.config import load_sim_mission
from fakeautopilot.cli import main as cli_main
from fakeautopilot.field import RadiationField
from fakeautopilot.modes import Flavour
from fakeautopilot.server import FakeAutopilot

BIN = Path(sys.executable).parent
MISSION = """\
origin: {lat_deg: 36.4440, lon_deg: 136.5930, alt_m: 0.0}
sensor: {rate_hz: 5.0}
sim:
  vehicle: {estimator_warmup_s: 1.0, home_m: [1.5, 2.0]}
"""


def mission_file(tmp_path: Path, text: str = MISSION) -> Path:
    path = tmp_path / "mission.yaml"
    path.write_text(text)
    return path


def command(*args: str) -> list[str]:
    script = BIN / "fakeautopilot"
    if script.exists():
        return [str(script), *args]
    return [sys.executable, "-m", "fakeautopilot.cli", *args]


async def stop(proc: asyncio.subprocess.Process, sig: int = signal.SIGTERM) -> int:
    if proc.returncode is None:
        proc.send_signal(sig)
    async with asyncio.timeout(15):
        return await proc.wait()


async def test_cli_serves_and_writes_a_tlog_that_mavlogdump_reads(
    tmp_path: Path, client: MavClient
) -> None:
    port = free_port()
    tlog = tmp_path / "flight.tlog"
    proc = await asyncio.create_subprocess_exec(
        *command(
            str(mission_file(tmp_path)),
            "--listen",
            f"udpin:127.0.0.1:{port}",
            "--flavour",
            "px4",
            "--speedup",
            "5",
            "--tlog",
            str(tlog),
            "--deny",
            "COMPONENT_ARM_DISARM",
        ),
        stderr=asyncio.subprocess.PIPE,
    )
    try:
        await client.udp("127.0.0.1", port)
        async with asyncio.TaskGroup() as tasks:
            beat = tasks.create_task(heartbeats(client, 0.2))
            await client.wait("HEARTBEAT", lambda m: m.get_srcComponent() == 1, timeout=20.0)
            await client.wait(
                "SYS_STATUS",
                lambda m: m.onboard_control_sensors_health & mavlink.MAV_SYS_STATUS_PREARM_CHECK,
            )
            # --deny: the first arm attempt is refused, the second goes through
            assert (
                await client.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1)
                == mavlink.MAV_RESULT_TEMPORARILY_REJECTED
            )
            assert (
                await client.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1)
                == mavlink.MAV_RESULT_ACCEPTED
            )
            await client.wait("NAMED_VALUE_FLOAT", lambda m: m.get_srcComponent() == 158)
            beat.cancel()
    finally:
        assert await stop(proc, signal.SIGINT) == 0  # Ctrl-C shuts down cleanly: the tlog is closed
    assert proc.stderr is not None
    stderr = (await proc.stderr.read()).decode()
    assert "Traceback" not in stderr
    dump = subprocess.run(
        [
            sys.executable,
            str(BIN / "mavlogdump.py"),
            "--types",
            "HEARTBEAT,COMMAND_ACK,NAMED_VALUE_FLOAT",
            str(tlog),
        ],
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
    )
    lines = dump.stdout.splitlines()
    assert any("HEARTBEAT" in line and "MAV_AUTOPILOT_PX4" in line for line in lines) or any(
        "HEARTBEAT" in line and "autopilot : 12" in line for line in lines
    )
    assert any("NAMED_VALUE_FLOAT" in line and "RAD_CPS" in line for line in lines)
    assert sum("COMMAND_ACK" in line for line in lines) >= 2
    assert any(
        line.startswith("20") for line in lines
    )  # timestamps on the sim clock's epoch (2026-)


def test_config_errors_exit_2_naming_file_and_field(tmp_path: Path) -> None:
    path = mission_file(tmp_path, "sim: {vehicle: {warmup_s: 3}}\n")
    result = subprocess.run(
        command(str(path), "--listen", "udpin:127.0.0.1:0", "--flavour", "px4"),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 2
    assert f"{path}: sim.vehicle.warmup_s: unknown key" in result.stderr
    result = subprocess.run(
        command(
            str(mission_file(tmp_path)),
            "--listen",
            "udpin:127.0.0.1:0",
            "--flavour",
            "px4",
            "--loss-up",
            "3",
        ),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 2
    assert "sim.faults.link.loss_up_probability" in result.stderr


@pytest.mark.parametrize(
    ("flags", "said"),
    [
        # TEST-NET-1: no interface of this machine has the address
        (["--listen", "udpin:192.0.2.1:14550"], "udpin:192.0.2.1:14550: Cannot assign"),
        (["--listen", "udpin:127.0.0.1:0", "--tlog", "{file}/x.tlog"], "Not a directory"),
        (["--listen", "udpin:127.0.0.1:0", "--blackout", "soon"], "expected START:DURATION"),
        (["--listen", "udpin:127.0.0.1:0", "--takeover", "x:position"], "expected T:VALUE"),
    ],
)
def test_an_endpoint_a_tlog_or_a_fault_flag_that_cannot_be_used_exits_2_and_says_why(
    flags: list[str], said: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "a-file").write_text("")
    argv = [str(mission_file(tmp_path)), "--flavour", "px4"]
    argv += [f.format(file=tmp_path / "a-file") for f in flags]
    try:
        code = cli_main(argv)
    except SystemExit as exc:  # argparse's own exit, for a flag's value
        code = exc.code
    assert code == 2
    assert said in capsys.readouterr().err


def test_truth_writes_the_closed_boundary_as_csv(tmp_path: Path) -> None:
    out = tmp_path / "truth.csv"
    path = mission_file(tmp_path)
    subprocess.run(
        command("truth", str(path), "--beta", "300", "--out", str(out)), check=True, timeout=60
    )
    with out.open() as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["x_east_m", "y_north_m"]
    ring = np.array(rows[1:], dtype=float)
    assert len(ring) > 20 and np.allclose(ring[0], ring[-1])
    field = RadiationField.from_config(load_sim_mission(path).sim.field)
    assert np.allclose(field.expected(ring), 300.0, rtol=0.02)


async def test_standalone_sensor_publishes_through_the_autopilots_routing(
    tmp_path: Path, client: MavClient
) -> None:
    path = mission_file(tmp_path)
    mission = load_sim_mission(path)
    speedup = 5.0
    fake = FakeAutopilot(
        mission,
        flavour=Flavour.PX4,
        listen=["udpin:127.0.0.1:0", "tcpin:127.0.0.1:0"],
        speedup=speedup,
        with_sensor=False,
    )
    async with fake:
        sensor_port = fake.address("udpin:127.0.0.1:0")[1]
        proc = await asyncio.create_subprocess_exec(
            *command(
                "sensor",
                str(path),
                "--attach",
                f"udpout:127.0.0.1:{sensor_port}",
                "--speedup",
                str(speedup),
            ),
            stderr=asyncio.subprocess.DEVNULL,
        )
        try:
            await client.tcp(*fake.address("tcpin:127.0.0.1:0"))
            async with asyncio.TaskGroup() as tasks:
                beat = tasks.create_task(heartbeats(client, 0.2))
                reading = await client.wait(
                    "NAMED_VALUE_FLOAT", lambda m: m.get_srcComponent() == 158, timeout=30.0
                )
                attitude = await client.wait("ATTITUDE")
                echoed = await client.wait(
                    "NAMED_VALUE_FLOAT", lambda m: m.get_srcComponent() == 1, timeout=10.0
                )
                beat.cancel()
        finally:
            assert await stop(proc) == 0
    field = RadiationField.from_config(mission.sim.field)
    expected = float(field.expected(np.array([1.5, 2.0])))  # home_m: the vehicle sits there
    assert reading.name == "RAD_CPS" and reading.get_srcSystem() == 1
    assert math.isclose(reading.value, expected, rel_tol=0.2)
    assert abs(attitude.time_boot_ms - reading.time_boot_ms) < 1500  # on the autopilot's clock
    assert echoed.name == "RAD_CPS"  # PX4 re-emits it under 1/1
    assert fake.handler_errors == 0
