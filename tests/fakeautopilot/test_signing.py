"""The fake autopilot's MAVLink 2 signing: PX4's MAV_SIGN_CFG, ArduPilot's SETUP_SIGNING.

A ground station here is plain pymavlink (its own signer, not the
companion's), on an attached in-memory link of a `FakeAutopilot`.
"""

from __future__ import annotations

import asyncio
import struct
from typing import Any

import pytest
from fakekit import MISSIONS
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.config import VehicleConfig, load_sim_mission
from fakeautopilot.modes import Flavour
from fakeautopilot.params import ParamTable
from fakeautopilot.server import FakeAutopilot
from fakeautopilot.signing import AutopilotSigning, timestamp_now

KEY = bytes(range(1, 33))


class Station:
    """A pymavlink ground station (255/190) on one attached link; signs if given a key."""

    def __init__(self, fake: FakeAutopilot, key: bytes | None = None) -> None:
        self.fake = fake
        self.heard: list[Any] = []
        self.parser = mavlink.MAVLink(None)
        self.parser.robust_parsing = True
        self.link = fake.attach(self._received, name="gcs")
        self.mav = mavlink.MAVLink(None, 255, 190)
        if key is not None:
            self.sign(key)

    def sign(self, key: bytes) -> None:
        self.mav.signing.secret_key = key
        self.mav.signing.sign_outgoing = True
        self.mav.signing.timestamp = timestamp_now()
        self.parser.signing.secret_key = key

    def _received(self, data: bytes) -> None:
        self.heard += [
            m for m in self.parser.parse_buffer(data) or [] if m.get_type() != "BAD_DATA"
        ]

    def send(self, msg: mavlink.MAVLink_message) -> bytes:
        frame = bytes(msg.pack(self.mav))
        self.fake.receive(self.link, frame)
        return frame

    def command(self, command: int, *params: float) -> bytes:
        p = [*params, *([0.0] * (7 - len(params)))]
        return self.send(mavlink.MAVLink_command_long_message(1, 1, command, 0, *p))

    def acks(self) -> list[Any]:
        return [m for m in self.heard if m.get_type() == "COMMAND_ACK"]


def _fake(flavour: Flavour, key: bytes | None = None) -> FakeAutopilot:
    mission = load_sim_mission(MISSIONS / "paper-scene2.yaml")
    return FakeAutopilot(mission, flavour=flavour, listen=[], ticking=False, signing_key=key)


HOME = mavlink.MAV_CMD_GET_HOME_POSITION


async def test_px4_signs_and_requires_signing_once_mav_sign_cfg_is_set() -> None:
    async with _fake(Flavour.PX4, KEY) as fake:
        gcs = Station(fake)
        gcs.command(HOME)
        assert len(gcs.acks()) == 1 and not fake.signing.active  # a key, MAV_SIGN_CFG 0
        bytewise_2 = struct.unpack("<f", struct.pack("<i", 2))[0]  # PX4's INT32 encoding
        gcs.send(mavlink.MAVLink_param_set_message(1, 1, b"MAV_SIGN_CFG", bytewise_2, 6))
        fake.run_until(0.1)
        assert fake.vehicle.params.get("MAV_SIGN_CFG") == 2 and fake.signing.active
        gcs.command(HOME)  # unsigned: dropped
        fake.run_until(0.2)
        assert len(gcs.acks()) == 1 and fake.signing.dropped["unsigned"] == 1
        assert [m for m in gcs.heard[-5:] if m._signed] == []  # we cannot check its signatures
        gcs.sign(KEY)
        gcs.heard.clear()
        fake.run_until(1.5)
        assert gcs.heard and all(m._signed for m in gcs.heard)  # every frame signed
        replay = gcs.command(HOME)
        fake.receive(gcs.link, replay)  # the same frame again
        assert len(gcs.acks()) == 1 and fake.signing.dropped["replayed"] == 1


async def test_px4_takes_an_unsigned_heartbeat_and_ignores_setup_signing() -> None:
    async with _fake(Flavour.PX4, KEY) as fake:
        fake.vehicle.params.set("MAV_SIGN_CFG", 1)
        fake.run_until(0.1)
        gcs = Station(fake)
        gcs.send(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3))
        assert fake.signing.accepted_unsigned == 1 and not fake.signing.dropped
        gcs.sign(KEY)
        gcs.send(mavlink.MAVLink_setup_signing_message(1, 1, bytes(32), 0))
        fake.run_until(0.2)
        assert fake.signing.key == KEY  # PX4 takes SETUP_SIGNING on USB only


async def test_ardupilot_requires_signing_after_setup_signing_and_stops_on_a_zero_key() -> None:
    async with _fake(Flavour.ARDUPILOT) as fake:
        gcs = Station(fake)
        gcs.command(HOME)
        assert len(gcs.acks()) == 1 and not fake.signing.active
        gcs.send(mavlink.MAVLink_setup_signing_message(1, 1, KEY, timestamp_now()))
        assert fake.signing.active and fake.signing.key == KEY
        gcs.command(HOME)  # unsigned now: dropped, neither handled nor forwarded
        gcs.sign(bytes(range(50, 82)))
        gcs.command(HOME)  # another key
        assert len(gcs.acks()) == 1
        assert dict(fake.signing.dropped) == {"unsigned": 1, "bad_signature": 1}
        gcs.sign(KEY)
        gcs.command(HOME)
        assert len(gcs.acks()) == 2 and gcs.acks()[-1]._signed
        gcs.send(mavlink.MAVLink_setup_signing_message(1, 1, bytes(32), 0))  # signed: taken
        assert not fake.signing.active
        gcs.mav.signing.sign_outgoing = False
        gcs.parser.signing.secret_key = None
        gcs.command(HOME)
        assert len(gcs.acks()) == 3


def test_ardupilot_refuses_setup_signing_while_armed_and_a_key_survives_trailing_zeros() -> None:
    signing = AutopilotSigning(Flavour.ARDUPILOT, ParamTable(Flavour.ARDUPILOT, VehicleConfig()))
    setup = mavlink.MAVLink_setup_signing_message(1, 1, KEY, 5)
    assert signing.setup(setup, armed=True, system_id=1) == "Signing: refused while armed"
    assert not signing.active
    trailing = bytes(range(1, 31)) + b"\x00\x00"
    decoded = mavlink.MAVLink(None).decode(
        bytearray(
            mavlink.MAVLink_setup_signing_message(1, 1, trailing, 5).pack(mavlink.MAVLink(None))
        )
    )
    assert signing.setup(decoded, armed=False, system_id=1) == "Signing: key set"
    assert signing.key == trailing


@pytest.mark.parametrize("flavour", list(Flavour))
async def test_the_sensor_and_everything_else_the_fake_sends_is_signed(flavour: Flavour) -> None:
    async with _fake(flavour, KEY) as fake:
        if flavour is Flavour.PX4:
            fake.vehicle.params.set("MAV_SIGN_CFG", 2)
        gcs = Station(fake, KEY)
        gcs.send(mavlink.MAVLink_request_data_stream_message(1, 1, 0, 4, 1))
        fake.run_until(3.0)
        sources = {(m.get_srcComponent(), m._signed) for m in gcs.heard}
        assert sources == {(1, True), (158, True)}


@pytest.mark.parametrize(("sensor_key", "heard"), [(KEY, True), (bytes(range(9, 41)), False)])
async def test_the_standalone_sensor_signs_over_udp_and_a_wrong_key_is_not_heard(
    sensor_key: bytes, heard: bool
) -> None:
    from fakeautopilot.sensor_node import SensorNode

    mission = load_sim_mission(MISSIONS / "paper-scene2.yaml")
    fake = FakeAutopilot(
        mission,
        flavour=Flavour.ARDUPILOT,
        listen=["udpin:127.0.0.1:0"],
        speedup=10.0,
        with_sensor=False,
        signing_key=KEY,
    )
    async with fake:
        port = fake.address("udpin:127.0.0.1:0")[1]
        node = SensorNode(mission, f"udpout:127.0.0.1:{port}", speedup=10.0, signing_key=sensor_key)
        async with node:
            for _ in range(100):  # up to 10 s of wall time, on a loaded host
                await asyncio.sleep(0.1)
                if node.tracker.fix is not None or fake.signing.dropped["bad_signature"] > 20:
                    break
        link = next(iter(fake.links.values()))
    assert (link.received > 0) is heard
    assert (node.tracker.fix is not None) is heard  # it heard the autopilot's signed position
    if heard:
        assert not fake.signing.dropped and not node.signing.dropped
    else:  # its frames all failed: the autopilot's udpin never took it for its peer
        assert fake.signing.dropped["bad_signature"] > 0
        assert not node.signing.dropped  # so nothing was ever sent back to it
