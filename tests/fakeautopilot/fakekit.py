"""Shared test kit of the fake autopilot's tests (imported by the test modules).

``Gcs`` drives a pure ``FakeVehicle`` the way a ground station would: it packs
each message from (255, 190), decodes it back (so the vehicle sees real
header ids) and collects what the vehicle answers. ``MavClient`` is a
pymavlink-only asyncio client over real loopback UDP or TCP, written here and
not with ``fakeautopilot.links`` so that a green test says something about
the wire, not about our own codec.
"""

from __future__ import annotations

import asyncio
import math
import socket
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.config import (
    FaultsConfig,
    Origin,
    SensorConfig,
    SimConfig,
    SimMissionFile,
    VehicleConfig,
)
from fakeautopilot.faults import FaultPlan
from fakeautopilot.modes import Flavour
from fakeautopilot.vehicle import FakeVehicle, Outgoing

ORIGIN = Origin(lat_deg=36.4440, lon_deg=136.5930, alt_m=10.0)
MISSIONS = Path(__file__).resolve().parents[2] / "missions"


class StubField:
    """A field whose reading is ``100 + 10 x + y``; remembers where it was read."""

    def __init__(self) -> None:
        self.positions: list[tuple[float, float]] = []

    def reading(self, xy_m: np.ndarray, rng: np.random.Generator) -> float:
        self.positions.append((float(xy_m[0]), float(xy_m[1])))
        return 100.0 + 10.0 * float(xy_m[0]) + float(xy_m[1])


def wire(msg: mavlink.MAVLink_message, system: int = 255, component: int = 190) -> Any:
    """``msg`` as it arrives: packed from (system, component), then decoded."""
    packer = mavlink.MAVLink(None, system, component)
    data = msg.pack(packer)
    parser = mavlink.MAVLink(None)
    decoded = parser.parse_buffer(data)
    assert decoded is not None and len(decoded) == 1
    return decoded[0]


class Gcs:
    """A ground station wired straight to a pure vehicle; time is data.

    Of ArduPilot it asks for every stream group at 4 Hz, as MAVProxy does on
    connecting: ArduPilot streams nothing on a port that has not asked
    (``ask_streams=False`` keeps it so).
    """

    def __init__(
        self,
        vehicle: FakeVehicle,
        link: str = "gcs",
        system: int = 255,
        component: int = 190,
        *,
        ask_streams: bool = True,
    ) -> None:
        self.vehicle = vehicle
        self.link = link
        self.system = system
        self.component = component
        self.t = 0.0
        self.inbox: list[Outgoing] = []
        vehicle.add_link(link)
        if ask_streams and vehicle.flavour is Flavour.ARDUPILOT:
            self.send(
                mavlink.MAVLink_request_data_stream_message(1, 1, mavlink.MAV_DATA_STREAM_ALL, 4, 1)
            )

    def send(self, msg: mavlink.MAVLink_message) -> list[Outgoing]:
        out = self.vehicle.handle(wire(msg, self.system, self.component), self.t, self.link)
        self.inbox.extend(out)
        return out

    def command(self, command: int, *params: float, confirmation: int = 0) -> int:
        """Send COMMAND_LONG; return the result of the ack addressed to us."""
        p = [*params, *([0.0] * (7 - len(params)))]
        msg = mavlink.MAVLink_command_long_message(1, 1, command, confirmation, *p)
        acks = [
            o.message
            for o in self.send(msg)
            if o.message.get_type() == "COMMAND_ACK" and o.message.command == command
        ]
        assert len(acks) == 1, acks
        ack = acks[0]
        assert (ack.target_system, ack.target_component) == (self.system, self.component)
        return int(ack.result)

    def run(
        self, seconds: float, dt: float = 0.02, until: Callable[[], bool] | None = None
    ) -> list[Outgoing]:
        """Tick the vehicle for ``seconds`` of sim time (or until ``until()``)."""
        out: list[Outgoing] = []
        end = self.t + seconds
        while self.t < end - 1e-9:
            self.t = round(self.t + dt, 9)
            out.extend(self.vehicle.tick(self.t))
            if until is not None and until():
                break
        self.inbox.extend(out)
        return out

    def run_streaming(
        self, seconds: float, setpoint: mavlink.MAVLink_message, rate_hz: float = 20.0
    ) -> None:
        """Tick while streaming ``setpoint`` at ``rate_hz``."""
        steps = round(seconds * rate_hz)
        for _ in range(steps):
            self.send(setpoint)
            self.run(1.0 / rate_hz)

    def messages(self, kind: str, out: list[Outgoing] | None = None) -> list[Any]:
        return [
            o.message for o in (self.inbox if out is None else out) if o.message.get_type() == kind
        ]

    def last(self, kind: str) -> Any:
        found = self.messages(kind)
        assert found, f"no {kind} received"
        return found[-1]

    def texts(self) -> list[str]:
        return [_text(m.text) for m in self.messages("STATUSTEXT")]

    def arm(self) -> int:
        return self.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1.0)

    def set_mode_px4(self, main: int, sub: int = 0) -> int:
        return self.command(mavlink.MAV_CMD_DO_SET_MODE, 1.0, float(main), float(sub))

    def set_mode_ardupilot(self, number: int) -> int:
        return self.command(mavlink.MAV_CMD_DO_SET_MODE, 1.0, float(number))


def _text(raw: Any) -> str:
    return raw.decode() if isinstance(raw, bytes) else str(raw)


def position_target_local(
    north: float,
    east: float,
    down: float,
    frame: int = mavlink.MAV_FRAME_LOCAL_NED,
    yaw: float = 0.0,
    velocity: tuple[float, float, float] | None = None,
) -> mavlink.MAVLink_set_position_target_local_ned_message:
    """Position + yaw (MAVSDK's set_position_ned); with ``velocity``, set_position_velocity_ned."""
    mask = 0b0000_1101_1111_1000 if velocity is None else 0b0000_1101_1100_0000
    vn, ve, vd = velocity or (0.0, 0.0, 0.0)
    return mavlink.MAVLink_set_position_target_local_ned_message(
        0, 1, 1, frame, mask, north, east, down, vn, ve, vd, 0, 0, 0, yaw, 0
    )


def velocity_target_local(
    vn: float, ve: float, vd: float, frame: int = mavlink.MAV_FRAME_LOCAL_NED
) -> mavlink.MAVLink_set_position_target_local_ned_message:
    mask = 0b0000_1101_1100_0111  # velocity + yaw
    return mavlink.MAVLink_set_position_target_local_ned_message(
        0, 1, 1, frame, mask, 0, 0, 0, vn, ve, vd, 0, 0, 0, 0.0, 0
    )


def make_vehicle(
    flavour: Flavour, faults: dict[str, Any] | None = None, **vehicle: Any
) -> FakeVehicle:
    vehicle.setdefault("estimator_warmup_s", 1.0)
    plan = FaultPlan(FaultsConfig.model_validate(faults or {}))
    return FakeVehicle(flavour, VehicleConfig(**vehicle), ORIGIN, faults=plan)


def flying(flavour: Flavour, height_m: float = 2.5, **kwargs: Any) -> Gcs:
    """A vehicle armed and hovering at ``height_m`` (in Hold / GUIDED)."""
    gcs = Gcs(make_vehicle(flavour, **kwargs))
    gcs.run(1.2)
    if flavour is Flavour.PX4:
        assert gcs.arm() == mavlink.MAV_RESULT_ACCEPTED
        alt = ORIGIN.alt_m + height_m
        assert (
            gcs.command(
                mavlink.MAV_CMD_NAV_TAKEOFF, math.nan, 0, 0, math.nan, math.nan, math.nan, alt
            )
            == 0
        )
    else:
        assert gcs.set_mode_ardupilot(4) == mavlink.MAV_RESULT_ACCEPTED
        assert gcs.arm() == mavlink.MAV_RESULT_ACCEPTED
        assert gcs.command(mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, height_m) == 0
    gcs.run(10.0, until=lambda: abs(gcs.vehicle.kinematics.height_m - height_m) < 0.05)
    gcs.run(1.0)
    assert abs(gcs.vehicle.kinematics.height_m - height_m) < 0.05
    return gcs


def sim_mission(**sim: Any) -> SimMissionFile:
    return SimMissionFile(
        origin=ORIGIN, sensor=SensorConfig(rate_hz=5.0), sim=SimConfig.model_validate(sim)
    )


def free_port(kind: int = socket.SOCK_DGRAM) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class MavClient:
    """A pymavlink-only asyncio client: raw sockets, ``parse_buffer``, no mavutil."""

    def __init__(self, system: int = 255, component: int = 190) -> None:
        self.mav = mavlink.MAVLink(None, system, component)
        self.parser = mavlink.MAVLink(None)
        self.parser.robust_parsing = True
        self.received: list[Any] = []
        self._waiters: list[tuple[Callable[[Any], bool], asyncio.Future[Any]]] = []
        self._send: Callable[[bytes], None] = lambda data: None
        self._close: Callable[[], None] = lambda: None

    def _feed(self, data: bytes) -> None:
        for msg in self.parser.parse_buffer(data) or []:
            if msg.get_type() == "BAD_DATA":
                continue
            self.received.append(msg)
            for predicate, future in list(self._waiters):
                if not future.done() and predicate(msg):
                    future.set_result(msg)

    async def udp(self, host: str, port: int, listen: bool = False) -> None:
        """``listen``: bind host:port (the fake sends to it); else send to it."""
        loop = asyncio.get_running_loop()
        client = self

        class Proto(asyncio.DatagramProtocol):
            def datagram_received(self, data: bytes, addr: Any) -> None:
                client._peer = addr
                client._feed(data)

        self._peer: Any = None if listen else (host, port)
        local = (host, port) if listen else ("127.0.0.1", 0)
        transport, _ = await loop.create_datagram_endpoint(Proto, local_addr=local)
        self._send = lambda data: transport.sendto(data, self._peer) if self._peer else None
        self._close = transport.close

    async def tcp(self, host: str, port: int) -> None:
        reader, writer = await asyncio.open_connection(host, port)

        async def pump() -> None:
            while data := await reader.read(4096):
                self._feed(data)

        self._pump = asyncio.get_running_loop().create_task(pump())
        self._send = writer.write
        self._close = writer.close

    def close(self) -> None:
        self._close()
        pump = getattr(self, "_pump", None)
        if pump is not None:
            pump.cancel()

    def send(self, msg: mavlink.MAVLink_message) -> None:
        self._send(msg.pack(self.mav))
        self.mav.seq = (self.mav.seq + 1) % 256

    def heartbeat(self) -> None:
        self.send(
            mavlink.MAVLink_heartbeat_message(
                mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 4, 3
            )
        )

    async def wait(
        self, kind: str, predicate: Callable[[Any], bool] = lambda m: True, timeout: float = 10.0
    ) -> Any:
        future: asyncio.Future[Any] = asyncio.get_running_loop().create_future()
        entry = (lambda m: m.get_type() == kind and predicate(m), future)
        self._waiters.append(entry)
        try:
            async with asyncio.timeout(timeout):
                return await future
        finally:
            self._waiters.remove(entry)

    async def command(
        self, command: int, *params: float, timeout: float = 5.0, target: int = 1
    ) -> int:
        """COMMAND_LONG, retransmitted every 0.5 s until acked; returns the result."""
        p = [*params, *([0.0] * (7 - len(params)))]
        async with asyncio.timeout(timeout):
            while True:
                self.send(mavlink.MAVLink_command_long_message(1, target, command, 0, *p))
                try:
                    ack = await self.wait(
                        "COMMAND_ACK", lambda m: m.command == command, timeout=0.5
                    )
                    return int(ack.result)
                except TimeoutError:
                    continue


PREARM = mavlink.MAV_SYS_STATUS_PREARM_CHECK


async def heartbeats(client: MavClient, period_s: float = 0.5) -> None:
    while True:
        client.heartbeat()
        await asyncio.sleep(period_s)


async def stream_setpoints(client: MavClient, setpoint: Any, period_s: float) -> None:
    while True:
        client.send(setpoint)
        await asyncio.sleep(period_s)


async def fly_with_pymavlink(client: MavClient, flavour: Flavour, speedup: float) -> dict[str, Any]:
    """The issue's flight with a plain pymavlink client: arm, take off, go to a point, land.

    Returns what was observed: the arrival distance, NAMED_VALUE_FLOAT sources, last states.
    """
    target = (1.0, 2.0, -2.5)  # north, east, down [m]
    seen: dict[str, Any] = {}
    async with asyncio.TaskGroup() as tasks:
        beat = tasks.create_task(heartbeats(client))
        hb = await client.wait("HEARTBEAT", lambda m: m.get_srcComponent() == 1)
        assert hb.autopilot == flavour.mav_autopilot
        if flavour is Flavour.ARDUPILOT:  # it streams nothing on a port that has not asked
            client.send(mavlink.MAVLink_request_data_stream_message(1, 1, 0, 10, 1))
        await client.wait("SYS_STATUS", lambda m: m.onboard_control_sensors_health & PREARM)
        if flavour is Flavour.ARDUPILOT:
            assert await client.command(mavlink.MAV_CMD_DO_SET_MODE, 1, 4) == 0  # GUIDED
        assert await client.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
        if flavour is Flavour.PX4:
            nan = math.nan
            takeoff = (nan, nan, nan, nan, nan, nan, nan)
        else:
            takeoff = (0, 0, 0, 0, 0, 0, 2.5)
        assert await client.command(mavlink.MAV_CMD_NAV_TAKEOFF, *takeoff) == 0
        await client.wait("GLOBAL_POSITION_INT", lambda m: m.relative_alt > 2300)
        setpoint = mavlink.MAVLink_set_position_target_local_ned_message(
            0,
            1,
            1,
            mavlink.MAV_FRAME_LOCAL_NED,
            0b0000_1101_1111_1000,
            *target,
            0,
            0,
            0,
            0,
            0,
            0,
            0,
            0,
        )
        stream = tasks.create_task(stream_setpoints(client, setpoint, 0.05 / speedup))
        if flavour is Flavour.PX4:
            await asyncio.sleep(1.3 / speedup)  # PX4 wants ~1 s of setpoints first
            assert await client.command(mavlink.MAV_CMD_DO_SET_MODE, 1, 6) == 0  # OFFBOARD
        near = await client.wait(
            "LOCAL_POSITION_NED", lambda m: math.dist((m.x, m.y, m.z), target) < 0.5, timeout=15.0
        )
        seen["arrival_m"] = math.dist((near.x, near.y, near.z), target)
        nvf = await client.wait("NAMED_VALUE_FLOAT", lambda m: m.get_srcComponent() == 158)
        seen["nvf"] = nvf
        if flavour is Flavour.PX4:
            seen["nvf_1_1"] = await client.wait(
                "NAMED_VALUE_FLOAT", lambda m: m.get_srcComponent() == 1
            )
        stream.cancel()
        assert await client.command(mavlink.MAV_CMD_NAV_LAND) == 0
        await client.wait(
            "HEARTBEAT",
            lambda m: (
                m.get_srcComponent() == 1 and not m.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED
            ),
            timeout=20.0,
        )
        landed = await client.wait("EXTENDED_SYS_STATE", lambda m: True)
        seen["landed_state"] = landed.landed_state
        beat.cancel()
    return seen


def mavsdk_request_all_streams(rate_hz: int) -> Any:
    """REQUEST_DATA_STREAM of every group at ``rate_hz``, for MAVSDK's MavlinkDirect to send.

    ArduPilot streams nothing on a port until it asks, and MAVSDK asks for
    no stream: its user must, on the real ArduCopter SITL as on the fake.
    """
    import json

    from mavsdk.plugins.mavlink_direct import MavlinkMessage

    fields = {
        "target_system": 1,
        "target_component": 1,
        "req_stream_id": 0,  # MAV_DATA_STREAM_ALL
        "req_message_rate": rate_hz,
        "start_stop": 1,
    }
    return MavlinkMessage("REQUEST_DATA_STREAM", 245, 190, 1, 1, json.dumps(fields))
