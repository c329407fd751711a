"""The fake without sockets or wall time: an attached byte link, stepped by the caller."""

from __future__ import annotations

import pytest
from fakekit import sim_mission
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from fakeautopilot.modes import Flavour
from fakeautopilot.server import FakeAutopilot


def _decode(chunks: list[bytes]) -> list[mavlink.MAVLink_message]:
    parser = mavlink.MAVLink(None)
    return [m for c in chunks for m in parser.parse_buffer(c) or []]


async def test_an_attached_link_is_stepped_by_sim_time_and_answers_commands() -> None:
    fake = FakeAutopilot(sim_mission(), flavour=Flavour.PX4, listen=[], ticking=False)
    sent: list[bytes] = []
    async with fake:
        link = fake.attach(sent.append, name="memory")
        fake.run_until(3.0)
        assert fake.clock.t == pytest.approx(3.0)
        heartbeats = [m for m in _decode(sent) if m.get_type() == "HEARTBEAT"]
        assert len(heartbeats) in (3, 4)  # 1 Hz of sim time, from t = 0
        gcs = mavlink.MAVLink(None, 255, 190)
        ask = mavlink.MAVLink_command_long_message(1, 1, 520, 0, 1, 0, 0, 0, 0, 0, 0)
        sent.clear()
        fake.receive(link, ask.pack(gcs))  # handled at once, at sim time now
        acks = [m for m in _decode(sent) if m.get_type() == "COMMAND_ACK"]
        assert [(a.command, a.result) for a in acks] == [(520, mavlink.MAV_RESULT_ACCEPTED)]
        fake.run_until(2.0)  # never back
        assert fake.clock.t == pytest.approx(3.0)
    assert link.closed


async def test_run_until_needs_a_fake_without_its_tick_loop() -> None:
    fake = FakeAutopilot(sim_mission(), flavour=Flavour.PX4, listen=["udpin:127.0.0.1:0"])
    async with fake:
        with pytest.raises(RuntimeError, match="ticking=False"):
            fake.run_until(1.0)
    with pytest.raises(ValueError, match="at least one endpoint"):
        FakeAutopilot(sim_mission(), flavour=Flavour.PX4, listen=[])
    with pytest.raises(RuntimeError, match="attach while running"):
        FakeAutopilot(sim_mission(), flavour=Flavour.PX4, listen=[], ticking=False).attach(print)
