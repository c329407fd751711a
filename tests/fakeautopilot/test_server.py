"""The asyncio shell over real loopback: pymavlink-only clients fly the fake."""

from __future__ import annotations

import asyncio
import math

import pytest
from fakekit import MavClient, StubField, fly_with_pymavlink, free_port, heartbeats, sim_mission
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from fakeautopilot.field import RadiationField
from fakeautopilot.modes import Flavour
from fakeautopilot.server import FakeAutopilot, ServerState

SPEEDUP = 5.0
VEHICLE = {"estimator_warmup_s": 1.0}


@pytest.mark.parametrize("flavour", list(Flavour))
async def test_pymavlink_flight_over_udp(flavour: Flavour, client: MavClient) -> None:
    fake = FakeAutopilot(
        sim_mission(vehicle=VEHICLE), flavour=flavour, listen=["udpin:127.0.0.1:0"], speedup=SPEEDUP
    )
    assert isinstance(fake.sensor.field, RadiationField)  # the product reads the real field
    async with fake:
        await client.udp(*fake.address("udpin:127.0.0.1:0"))
        seen = await fly_with_pymavlink(client, flavour, SPEEDUP)
    assert fake.state is ServerState.CLOSED
    assert seen["arrival_m"] < 0.5
    assert seen["landed_state"] == mavlink.MAV_LANDED_STATE_ON_GROUND
    nvf = seen["nvf"]
    assert nvf.name == "RAD_CPS" and nvf.value >= 0 and nvf.get_srcSystem() == 1
    if flavour is Flavour.PX4:
        assert seen["nvf_1_1"].get_srcSystem() == 1 and seen["nvf_1_1"].name == "RAD_CPS"
    assert fake.handler_errors == 0


@pytest.mark.parametrize("flavour", list(Flavour))
async def test_pymavlink_flight_over_tcp(flavour: Flavour, client: MavClient) -> None:
    fake = FakeAutopilot(
        sim_mission(vehicle=VEHICLE), flavour=flavour, listen=["tcpin:127.0.0.1:0"], speedup=SPEEDUP
    )
    async with fake:
        await client.tcp(*fake.address("tcpin:127.0.0.1:0"))
        seen = await fly_with_pymavlink(client, flavour, SPEEDUP)
    assert seen["arrival_m"] < 0.5
    assert seen["landed_state"] == mavlink.MAV_LANDED_STATE_ON_GROUND
    assert fake.handler_errors == 0


async def test_udpout_streams_before_anyone_speaks_and_time_follows_speedup(
    client: MavClient,
) -> None:
    port = free_port()
    await client.udp("127.0.0.1", port, listen=True)
    fake = FakeAutopilot(
        sim_mission(),
        flavour=Flavour.PX4,
        listen=[f"udpout:127.0.0.1:{port}"],
        speedup=10.0,
        field=StubField(),
    )
    async with fake:
        first = await client.wait("ATTITUDE", timeout=5.0)
        await asyncio.sleep(0.5)
        last = await client.wait("ATTITUDE", timeout=5.0)
    elapsed_sim_ms = last.time_boot_ms - first.time_boot_ms
    assert 3500 < elapsed_sim_ms < 7000  # 0.5 s wall at 10x, plus scheduling slack
    # PX4 forwards the sensor's own frames only to links that have spoken; this one never did
    assert not [m for m in client.received if m.get_srcComponent() == 158]


async def test_several_links_route_between_each_other() -> None:
    mission = sim_mission(vehicle=VEHICLE)
    a, b = MavClient(255, 190), MavClient(1, 191)
    fake = FakeAutopilot(
        mission,
        flavour=Flavour.ARDUPILOT,
        listen=["udpin:127.0.0.1:0", "tcpin:127.0.0.1:0"],
        speedup=SPEEDUP,
        field=StubField(),
    )
    try:
        async with fake, asyncio.TaskGroup() as tasks:
            await a.udp(*fake.address("udpin:127.0.0.1:0"))
            await b.tcp(*fake.address("tcpin:127.0.0.1:0"))
            beat_a, beat_b = tasks.create_task(heartbeats(a)), tasks.create_task(heartbeats(b))
            # each sees the other's heartbeat, forwarded with the sender's ids
            got = await a.wait(
                "HEARTBEAT", lambda m: (m.get_srcSystem(), m.get_srcComponent()) == (1, 191)
            )
            assert got.type == mavlink.MAV_TYPE_GCS
            await b.wait(
                "HEARTBEAT", lambda m: (m.get_srcSystem(), m.get_srcComponent()) == (255, 190)
            )
            # ArduPilot: the sensor's readings reach both links; it re-emits nothing under 1/1
            await a.wait("NAMED_VALUE_FLOAT", lambda m: m.get_srcComponent() == 158)
            await b.wait("NAMED_VALUE_FLOAT", lambda m: m.get_srcComponent() == 158)
            assert not [
                m
                for m in a.received
                if m.get_type() == "NAMED_VALUE_FLOAT" and m.get_srcComponent() == 1
            ]
            # a command for the autopilot is answered to its sender only, not forwarded
            assert await a.command(mavlink.MAV_CMD_REQUEST_MESSAGE, 148) == 0
            await asyncio.sleep(0.2)
            assert not [m for m in b.received if m.get_type() == "COMMAND_LONG"]
            assert not [m for m in b.received if m.get_type() == "COMMAND_ACK"]
            beat_a.cancel()
            beat_b.cancel()
    finally:
        a.close()
        b.close()
    assert fake.handler_errors == 0


async def test_link_faults_on_the_wire(client: MavClient) -> None:
    faults = {"seed": 1, "link": {"loss_down_probability": 0.5}}
    fake = FakeAutopilot(
        sim_mission(faults=faults),
        flavour=Flavour.PX4,
        listen=["udpin:127.0.0.1:0"],
        speedup=10.0,
        field=StubField(),
    )
    async with fake:
        await client.udp(*fake.address("udpin:127.0.0.1:0"))
        client.heartbeat()
        await client.wait("ATTITUDE")
        await asyncio.sleep(0.5)
    attitudes = [m for m in client.received if m.get_type() == "ATTITUDE"]
    sent_s = (attitudes[-1].time_boot_ms - attitudes[0].time_boot_ms) / 1000.0
    expected = sent_s * 10.0  # 10 Hz stream
    assert 0.3 * expected < len(attitudes) < 0.7 * expected
    assert fake.fault_counts["loss_down"] > 10
    assert all(r.t_s >= 0 for r in fake.fault_log)


async def test_uplink_latency_delays_the_ack(client: MavClient) -> None:
    fake = FakeAutopilot(
        sim_mission(faults={"link": {"latency_s": 1.0}}),
        flavour=Flavour.PX4,
        listen=["udpin:127.0.0.1:0"],
        speedup=4.0,
        field=StubField(),
    )
    async with fake:
        await client.udp(*fake.address("udpin:127.0.0.1:0"))
        client.heartbeat()
        await client.wait("HEARTBEAT", timeout=5.0)
        loop = asyncio.get_running_loop()
        start = loop.time()
        client.send(mavlink.MAVLink_command_long_message(1, 1, 512, 0, 148, 0, 0, 0, 0, 0, 0))
        await client.wait("COMMAND_ACK", timeout=5.0)
        elapsed = loop.time() - start
    # 1 s up + 1 s down of sim time at 4x = 0.5 s wall
    assert 0.4 < elapsed < 1.5


async def test_a_closed_fake_cannot_be_reopened() -> None:
    fake = FakeAutopilot(
        sim_mission(), flavour=Flavour.PX4, listen=["udpin:127.0.0.1:0"], field=StubField()
    )
    async with fake:
        assert fake.state is ServerState.RUNNING
    with pytest.raises(RuntimeError, match="closed"):
        async with fake:
            pass
    assert math.isfinite(fake.clock.t)


async def test_status_line_is_kept_current() -> None:
    import io

    stream = io.StringIO()
    fake = FakeAutopilot(
        sim_mission(),
        flavour=Flavour.ARDUPILOT,
        listen=["udpin:127.0.0.1:0"],
        speedup=5.0,
        field=StubField(),
        status=stream,
    )
    async with fake:
        await asyncio.sleep(0.6)
        line = fake.status_line()
    assert "STABILIZE" in line and "disarmed" in line and "bat=" in line and "links=1" in line
    written = stream.getvalue()
    assert written.count("\r") >= 2 and "\x1b[K" in written and written.endswith("\n")
