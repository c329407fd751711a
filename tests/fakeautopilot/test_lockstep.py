"""Lockstep: the fake never steps past what its companion has taken in, by more than its lead."""

from __future__ import annotations

import asyncio

import pytest
from fakekit import MavClient, sim_mission
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from fakeautopilot.modes import Flavour
from fakeautopilot.server import FakeAutopilot


async def test_the_sim_waits_for_a_client_that_reports_and_not_for_one_gone_silent(
    client: MavClient,
) -> None:
    fake = FakeAutopilot(
        sim_mission(), flavour=Flavour.PX4, listen=["udpin:127.0.0.1:0"], speedup=1000.0,
        lockstep=True,
    )  # fmt: skip
    assert fake.lockstep is not None
    fake.lockstep.grace_s = 0.5
    lead_s = fake.lockstep.lead_s
    async with fake:
        await client.udp(*fake.address("udpin:127.0.0.1:0"))
        client.heartbeat()
        await client.wait("HEARTBEAT")
        reported_s = fake.clock.t
        client.send(mavlink.MAVLink_system_time_message(0, round(reported_s * 1000)))
        # from now on the sim steps only as far as the client has said, plus the lead
        tick = await client.wait("SYSTEM_TIME", lambda m: m.time_unix_usec > 0)
        await asyncio.sleep(0.2)  # 200 s of sim at 1000x, were it free running
        assert fake.clock.t <= reported_s + lead_s + fake.tick_s + 1e-9
        assert tick.time_boot_ms <= round((reported_s + lead_s + fake.tick_s) * 1000)
        # each report lets it on by as much
        client.send(mavlink.MAVLink_system_time_message(0, round((reported_s + 1.0) * 1000)))
        async with asyncio.timeout(5):
            while fake.clock.t < reported_s + 1.0:
                await asyncio.sleep(0.01)
        await asyncio.sleep(0.1)
        assert fake.clock.t <= reported_s + 1.0 + lead_s + fake.tick_s + 1e-9
        # silent for longer than the grace: the autopilot runs on without it
        async with asyncio.timeout(10):
            while fake.clock.t < reported_s + 5.0:
                await asyncio.sleep(0.05)
    assert fake.lockstep.waited_wall_s >= 0.5
    assert fake.handler_errors == 0


async def test_without_lockstep_a_report_is_an_ordinary_message(client: MavClient) -> None:
    fake = FakeAutopilot(
        sim_mission(), flavour=Flavour.PX4, listen=["udpin:127.0.0.1:0"], speedup=100.0
    )
    async with fake:
        await client.udp(*fake.address("udpin:127.0.0.1:0"))
        client.heartbeat()
        await client.wait("HEARTBEAT")
        client.send(mavlink.MAVLink_system_time_message(0, 0))
        start = fake.clock.t
        async with asyncio.timeout(10):
            while fake.clock.t < start + 5.0:  # never held
                await asyncio.sleep(0.01)
    assert fake.lockstep is None and fake.handler_errors == 0


async def test_the_sims_time_reaches_a_client_through_any_loss_and_across_a_reboot(
    client: MavClient,
) -> None:
    """Every packet of the autopilot's lost, and a reboot at 0.5 s that restarts its time.

    The sim's SYSTEM_TIME to a lockstep client and the client's reports are the sim's own
    business: no link fault stalls them (one lost would hold both sides), and a report in
    the new boot's time lets the sim on.
    """
    faults = {"link": {"loss_down_probability": 1.0}, "reboots": [{"at_s": 0.5}]}
    fake = FakeAutopilot(
        sim_mission(faults=faults, vehicle={"reboot_silence_s": 0.5}),
        flavour=Flavour.PX4, listen=["udpin:127.0.0.1:0"], speedup=1000.0, lockstep=True,
    )  # fmt: skip
    assert fake.lockstep is not None
    fake.lockstep.grace_s = 60.0  # it must step because we report, not because it gave up
    async with fake:
        await client.udp(*fake.address("udpin:127.0.0.1:0"))
        client.send(mavlink.MAVLink_system_time_message(0, 0))
        boots = []
        async with asyncio.timeout(20):
            while fake.clock.t < 2.0:
                tick = await client.wait("SYSTEM_TIME", lambda m: m.time_unix_usec > 0)
                boots.append(tick.time_boot_ms)
                client.send(mavlink.MAVLink_system_time_message(0, tick.time_boot_ms))
    assert fake.vehicle.boot_t == pytest.approx(1.0)  # rebooted at 0.5 s, silent 0.5 s
    assert max(boots) >= 900 and boots[-1] < 1100  # its time went back, and on again
    assert {m.get_type() for m in client.received} == {"SYSTEM_TIME"}  # all else was lost
