"""Real transports on loopback (127.0.0.1 only) and on a pseudo-terminal."""

from __future__ import annotations

import asyncio
import os
import sys

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.errors import LinkClosed, LinkLost
from companion.mavlink.clock import FakeClock, ScaledClock
from companion.mavlink.codec import Codec
from companion.mavlink.connection import MavLink
from companion.mavlink.peer import any_heartbeat
from companion.mavlink.serial_port import SerialTransport
from companion.mavlink.tcp import TcpTransport
from companion.mavlink.transport import open_transport
from companion.mavlink.udp import UdpInTransport, UdpOutTransport

WAIT_S = 2.0  # [s, real]; only reached if the test fails


def statustext(link: MavLink, text: str) -> None:
    link.send(link.codec.mav.statustext_encode(mavlink.MAV_SEVERITY_INFO, text.encode()))


async def test_udpin_and_udpout_talk_over_loopback() -> None:
    clock = ScaledClock()
    server = open_transport("udpin:127.0.0.1:0")
    assert isinstance(server, UdpInTransport)
    # the vehicle's end pins the first component whose HEARTBEAT it hears
    pin_any = {"peer": any_heartbeat}
    async with MavLink(
        server, clock=clock, component_id=1, heartbeat_rate_hz=0, **pin_any
    ) as vehicle:
        host, port = server.local_address
        assert host == "127.0.0.1"
        statustext(vehicle, "nobody to send to yet")  # dropped: no peer
        assert server.dropped_sends == 1
        client = open_transport(f"udpout:127.0.0.1:{port}")
        assert isinstance(client, UdpOutTransport)
        async with MavLink(client, clock=clock, heartbeat_rate_hz=0) as companion:
            with vehicle.subscribe("STATUSTEXT") as at_vehicle:
                statustext(companion, "before the heartbeat: not taken")
                companion.send(companion.codec.mav.heartbeat_encode(18, 8, 0, 0, 4))
                statustext(companion, "hello vehicle")
                async with asyncio.timeout(WAIT_S):
                    got = await at_vehicle.get()
            assert got.text == "hello vehicle"
            assert server.peer == client.local_address  # udpin learned where to reply
            with companion.subscribe("STATUSTEXT", system_id=1, component_id=1) as at_companion:
                statustext(vehicle, "hello companion")
                async with asyncio.timeout(WAIT_S):
                    assert (await at_companion.get()).text == "hello companion"


async def test_udpout_to_nobody_does_not_kill_the_link() -> None:
    probe = UdpInTransport("127.0.0.1", 0)
    await probe.open()
    port = probe.local_address[1]
    await probe.close()  # now nothing listens there
    async with MavLink(UdpOutTransport("127.0.0.1", port), heartbeat_rate_hz=0) as link:
        for _ in range(3):
            statustext(link, "anyone?")
            await asyncio.sleep(0.005)
        assert link.failure is None


async def test_udpin_on_a_busy_port_is_link_lost() -> None:
    first = UdpInTransport("127.0.0.1", 0)
    await first.open()
    try:
        with pytest.raises(LinkLost, match=r"udpin:127\.0\.0\.1"):
            await UdpInTransport("127.0.0.1", first.local_address[1]).open()
    finally:
        await first.close()


async def test_tcp_client_talks_and_reconnects() -> None:
    autopilot = Codec(1, 1)
    connections: list[asyncio.StreamWriter] = []
    received = bytearray()

    async def serve(reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        connections.append(writer)
        writer.write(autopilot.encode(autopilot.mav.statustext_encode(6, b"connected")))
        while data := await reader.read(4096):
            received.extend(data)

    server = await asyncio.start_server(serve, "127.0.0.1", 0)
    port = server.sockets[0].getsockname()[1]
    clock = FakeClock()
    transport = TcpTransport("127.0.0.1", port, clock=clock, reconnect_interval_s=1.0)
    async with server, MavLink(transport, clock=clock, heartbeat_rate_hz=0) as link:
        with link.subscribe("STATUSTEXT") as texts:
            async with asyncio.timeout(WAIT_S):
                assert (await texts.get()).text == "connected"
                statustext(link, "to the autopilot")
                while b"to the autopilot" not in received:
                    await asyncio.sleep(0.001)
                connections[0].close()  # the server drops us
                while transport.connected:
                    await asyncio.sleep(0.001)
                statustext(link, "lost in the gap")  # dropped, not raised
                assert transport.dropped_sends == 1
                while len(connections) < 2:  # reconnect after 1 s of clock time
                    await clock.advance(1.0)
                    await asyncio.sleep(0.001)
                assert (await texts.get()).text == "connected"
        assert transport.connects == 2
    for writer in connections:
        writer.close()
        await writer.wait_closed()


async def test_tcp_to_nobody_fails_at_open() -> None:
    probe = await asyncio.start_server(lambda r, w: None, "127.0.0.1", 0)
    port = probe.sockets[0].getsockname()[1]
    probe.close()
    await probe.wait_closed()
    with pytest.raises(LinkLost, match=f"tcp:127.0.0.1:{port}"):
        async with MavLink(TcpTransport("127.0.0.1", port)):
            pass


@pytest.mark.skipif(sys.platform == "win32", reason="serial transport is POSIX-only")
async def test_serial_over_a_pseudo_terminal() -> None:
    controller, device_fd = os.openpty()
    device = os.ttyname(device_fd)
    autopilot = Codec(1, 1)
    transport = open_transport(f"serial:{device}:57600")
    assert isinstance(transport, SerialTransport)
    try:
        async with MavLink(transport, heartbeat_rate_hz=0) as link:
            with link.subscribe("STATUSTEXT") as texts:
                frame = autopilot.encode(autopilot.mav.statustext_encode(6, b"over serial"))
                os.write(controller, frame[:7])  # in two pieces, as a UART delivers
                os.write(controller, frame[7:])
                async with asyncio.timeout(WAIT_S):
                    assert (await texts.get()).text == "over serial"
            statustext(link, "back over serial")
            loop = asyncio.get_running_loop()
            out = bytearray()
            async with asyncio.timeout(WAIT_S):
                while b"back over serial" not in out:
                    out += await loop.run_in_executor(None, os.read, controller, 1024)
            [msg] = Codec(1, 1).receive_data(bytes(out))
            assert msg.get_type() == "STATUSTEXT"
    finally:
        os.close(controller)
        os.close(device_fd)
    with pytest.raises(LinkClosed):
        transport.send(b"x")


async def test_serial_device_missing_is_link_lost() -> None:
    with pytest.raises(LinkLost, match="serial:/dev/does-not-exist:57600"):
        await SerialTransport("/dev/does-not-exist", 57600).open()
