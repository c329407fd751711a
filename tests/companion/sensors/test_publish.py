"""``companion sensor ... --publish``: a source republished as the autopilot's RAD_CPS.

The autopilot is a UDP socket on 127.0.0.1 speaking MAVLink (system 7, its
heartbeat and its clock); the detector a TCP probe on 127.0.0.1. What comes
out must be what the companion's default ``mavlink`` source takes in: the
intake, given the frames received, accepts them as the configured sensor's.
"""

from __future__ import annotations

import asyncio
import socket
from typing import Any

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.cli import main
from companion.config import SensorConfig
from companion.flight import sensor_from_words
from companion.mission.intake import ReadingIntake
from companion.sensors.publish import publish

_WAIT_S = 20.0  # a bound on the test, never a measurement
_TICK_S = 0.02  # the autopilot's clock message every this [s, wall]


async def test_a_tcp_probe_is_republished_as_rad_cps_of_the_autopilots_system_on_its_clock(
    tcp_probe: Any,
) -> None:
    probe = tcp_probe(b"CPS, 42, CPM, 2520\nbad line\nCPS, 43, CPM, 2580\n")
    probe_port, _ = await probe.__aenter__()
    sensor = sensor_from_words(
        ["lines", f"tcp=127.0.0.1:{probe_port}", "regex=CPS, (?P<value>[0-9]+)", "units=cps"]
    )
    autopilot = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    autopilot.bind(("127.0.0.1", 0))
    autopilot.setblocking(False)
    port = autopilot.getsockname()[1]
    mav = mavlink.MAVLink(None, srcSystem=7, srcComponent=1)
    parser = mavlink.MAVLink(None)
    said: list[str] = []
    loop = asyncio.get_running_loop()
    received: list[tuple[int, int, object]] = []
    sent_ms: list[int] = []

    async def be_the_autopilot() -> None:
        peer = None
        boot_ms = 60_000
        while True:
            try:
                data, peer = await asyncio.wait_for(loop.sock_recvfrom(autopilot, 2048), _TICK_S)
                for msg in parser.parse_buffer(data) or []:
                    received.append((msg.get_srcSystem(), msg.get_srcComponent(), msg))
            except TimeoutError:
                pass
            if peer is not None:
                boot_ms += round(_TICK_S * 1000)
                sent_ms.append(boot_ms)
                for msg in (
                    mav.heartbeat_encode(mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4,
                                         0, 0, mavlink.MAV_STATE_ACTIVE),
                    mav.system_time_encode(0, boot_ms),
                ):  # fmt: skip
                    autopilot.sendto(msg.pack(mav), peer)

    serving = asyncio.create_task(be_the_autopilot())
    try:
        async with asyncio.timeout(_WAIT_S):
            done = await publish(sensor, f"udpout:127.0.0.1:{port}", count=2, say=said.append)
        await asyncio.sleep(0.1)  # the last frame's way to the socket
    finally:
        serving.cancel()
        autopilot.close()
        await probe.__aexit__(None, None, None)
    assert done.sent == 2 and done.not_sent == {"unparsed": 1} and done.system_id == 7
    readings = [m for s, c, m in received if m.get_type() == "NAMED_VALUE_FLOAT"]
    assert [m.value for m in readings] == [42.0, 43.0]
    assert {(s, c) for s, c, m in received if m.get_type() == "NAMED_VALUE_FLOAT"} == {(7, 158)}
    for m in readings:  # stamped on the autopilot's clock, within what it had said
        assert sent_ms[0] - 1_000 <= m.time_boot_ms <= sent_ms[-1] + 1_000
    # the companion's intake takes them as its sensor's: from 158 of the autopilot's system
    intake = ReadingIntake(SensorConfig(), autopilot_system_id=7)
    assert all(intake.accept(m, 7, 158) is not None for m in readings)
    assert "autopilot: system 7: sending RAD_CPS as component 158" in said


def test_the_command_refuses_a_source_it_cannot_read_naming_the_key(capsys) -> None:
    assert main(["sensor", "lines", "tcp=127.0.0.1:4001", "--publish", "udpout:127.0.0.1:1"]) == 2
    assert "companion sensor: sensor.source: give the line's format" in capsys.readouterr().err
    assert main(["sensor", "lines", "port=/dev/x", "csv_column=1", "--publish", "nowhere"]) == 2
    assert "error: --publish: " in capsys.readouterr().err


@pytest.mark.parametrize("kind", ["mavlink"])
def test_the_mavlink_source_is_already_on_mavlink(kind: str, capsys) -> None:
    assert main(["sensor", kind, "--publish", "udpout:127.0.0.1:1"]) == 2
    assert "already on MAVLink" in capsys.readouterr().err
