"""Discovery, telemetry requests and the Vehicle against a scripted autopilot in memory."""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from contextlib import AbstractAsyncContextManager
from typing import Any

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.errors import AutopilotNotFound, CommandDenied, StateTimeout, UnsupportedMode
from companion.mavlink.autopilot import Autopilot
from companion.mavlink.clock import FakeClock
from companion.mavlink.codec import Message
from companion.mavlink.connection import MavLink
from companion.mavlink.discovery import TELEMETRY_HZ, discover_autopilot
from companion.mavlink.vehicle import Vehicle

Wired = Callable[..., AbstractAsyncContextManager[tuple[MavLink, MavLink]]]


class ScriptedAutopilot:
    """Just enough of an autopilot: heartbeats, acks, modes; refuses to arm if told to."""

    def __init__(self, link: MavLink, autopilot: int, custom_mode: int) -> None:
        self.link = link
        self.autopilot = autopilot
        self.custom_mode = custom_mode
        self.refuse_arm = False
        self.ignore_mode_changes = False
        self.armed = False
        self.received: list[Message] = []

    def heartbeat(self) -> None:
        base = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if self.armed:
            base |= mavlink.MAV_MODE_FLAG_SAFETY_ARMED
        self.link.send(
            self.link.codec.mav.heartbeat_encode(
                mavlink.MAV_TYPE_QUADROTOR, self.autopilot, base, self.custom_mode, 3
            )
        )

    async def run(self) -> None:
        with self.link.subscribe(system_id=1, component_id=191) as inbox:
            async for msg in inbox:
                self.received.append(msg)
                if msg.get_type() == "COMMAND_LONG":
                    self.on_command(msg)

    def on_command(self, cmd: Message) -> None:
        result = mavlink.MAV_RESULT_ACCEPTED
        if cmd.command == mavlink.MAV_CMD_COMPONENT_ARM_DISARM:
            if self.refuse_arm:
                result = mavlink.MAV_RESULT_TEMPORARILY_REJECTED
            else:
                self.armed = cmd.param1 == 1.0
        elif cmd.command == mavlink.MAV_CMD_DO_SET_MODE and not self.ignore_mode_changes:
            if self.autopilot == mavlink.MAV_AUTOPILOT_PX4:
                self.custom_mode = (int(cmd.param2) << 16) | (int(cmd.param3) << 24)
            else:
                self.custom_mode = int(cmd.param2)
        self.link.send(self.link.codec.mav.command_ack_encode(cmd.command, result, 0, 0, 1, 191))
        self.heartbeat()


async def test_discovery_skips_gcs_and_companions(wired: Wired, clock: FakeClock) -> None:
    async with wired() as (companion, vehicle):
        task = asyncio.create_task(discover_autopilot(companion, timeout_s=5.0))
        await clock.settle()
        mav = vehicle.codec.mav
        vehicle.send(
            mav.heartbeat_encode(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 4)
        )
        vehicle.send(
            mav.heartbeat_encode(
                mavlink.MAV_TYPE_ONBOARD_CONTROLLER, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 4
            )
        )
        await clock.settle()
        assert not task.done()
        vehicle.send(
            mav.heartbeat_encode(
                mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 4, 3
            )
        )
        info = await task
    assert (info.system_id, info.component_id, info.autopilot) == (1, 1, Autopilot.ARDUPILOT)


async def test_discovery_uses_a_heartbeat_already_received(wired: Wired, clock: FakeClock) -> None:
    async with wired() as (companion, vehicle):
        ScriptedAutopilot(vehicle, mavlink.MAV_AUTOPILOT_PX4, 0).heartbeat()
        await clock.settle()
        info = await discover_autopilot(companion, timeout_s=0.0)
    assert info.autopilot is Autopilot.PX4


async def test_discovery_times_out(wired: Wired, clock: FakeClock) -> None:
    async with wired() as (companion, _):
        task = asyncio.create_task(discover_autopilot(companion, timeout_s=3.0))
        await clock.advance(3.0)
        with pytest.raises(AutopilotNotFound, match="within 3 s"):
            await task


async def fly(
    wired: Wired, clock: FakeClock, autopilot: int, body: Callable[..., Any]
) -> ScriptedAutopilot:
    async with wired() as (companion, vehicle_link):
        fake = ScriptedAutopilot(vehicle_link, autopilot, 0)
        runner = asyncio.create_task(fake.run())
        fake.heartbeat()
        await clock.settle()
        async with await Vehicle.connect(companion, timeout_s=1.0) as vehicle:
            await body(vehicle, fake)
        runner.cancel()
    return fake


async def test_px4_telemetry_mode_and_denied_arm(wired: Wired, clock: FakeClock) -> None:
    async def body(vehicle: Vehicle, fake: ScriptedAutopilot) -> None:
        assert vehicle.state.mode == "UNKNOWN(main=0,sub=0)"  # custom_mode 0 is no PX4 mode
        outcome = await vehicle.request_telemetry()
        assert set(outcome) == set(TELEMETRY_HZ)
        assert all(not isinstance(v, Exception) for v in outcome.values())
        state = await vehicle.set_mode("HOLD")
        assert state.mode == "AUTO.LOITER"
        fake.refuse_arm = True
        with pytest.raises(CommandDenied) as info:
            await vehicle.arm()
        assert info.value.result == mavlink.MAV_RESULT_TEMPORARILY_REJECTED
        assert not vehicle.state.armed
        fake.refuse_arm = False
        await vehicle.arm()
        state = await vehicle.wait_until(lambda s: s.armed, what="armed", timeout_s=1.0)
        assert state.armed
        with pytest.raises(UnsupportedMode):
            await vehicle.set_mode("GUIDED")

    fake = await fly(wired, clock, mavlink.MAV_AUTOPILOT_PX4, body)
    intervals = {
        int(m.param1): m.param2
        for m in fake.received
        if m.get_type() == "COMMAND_LONG" and m.command == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL
    }
    assert intervals[mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT] == pytest.approx(50_000)  # 20 Hz
    assert mavlink.MAVLINK_MSG_ID_EKF_STATUS_REPORT not in intervals
    assert not any(m.get_type() == "REQUEST_DATA_STREAM" for m in fake.received)


async def test_ardupilot_gets_data_streams_and_ekf_report(wired: Wired, clock: FakeClock) -> None:
    async def body(vehicle: Vehicle, fake: ScriptedAutopilot) -> None:
        outcome = await vehicle.request_telemetry()
        assert "EKF_STATUS_REPORT" in outcome
        assert (await vehicle.set_mode("GUIDED")).mode == "GUIDED"

    fake = await fly(wired, clock, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, body)
    kinds = [m.get_type() for m in fake.received]
    assert kinds.index("REQUEST_DATA_STREAM") < kinds.index("COMMAND_LONG")
    ids = {int(m.param1) for m in fake.received if m.get_type() == "COMMAND_LONG"}
    assert mavlink.MAVLINK_MSG_ID_EKF_STATUS_REPORT in ids


async def test_mode_change_accepted_but_not_shown_times_out(wired: Wired, clock: FakeClock) -> None:
    async def body(vehicle: Vehicle, fake: ScriptedAutopilot) -> None:
        fake.ignore_mode_changes = True
        task = asyncio.create_task(vehicle.set_mode("OFFBOARD", confirm_timeout_s=2.0))
        await clock.advance(2.0)
        with pytest.raises(StateTimeout, match="mode OFFBOARD"):
            await task

    await fly(wired, clock, mavlink.MAV_AUTOPILOT_PX4, body)


async def test_state_follows_the_autopilot_and_position_history(
    wired: Wired, clock: FakeClock
) -> None:
    async def body(vehicle: Vehicle, fake: ScriptedAutopilot) -> None:
        mav = fake.link.codec.mav
        for t_ms in range(0, 1000, 100):
            fake.link.send(mav.local_position_ned_encode(t_ms, t_ms / 100, 0, -10, 10, 0, 0))
        state = await vehicle.wait_until(
            lambda s: s.local_position is not None and s.local_position.time_boot_ms == 900,
            what="position",
            timeout_s=1.0,
        )
        assert state.velocity is not None and state.velocity.north_m_s == 10
        p = vehicle.position_at(450)
        assert p is not None and p.north_m == pytest.approx(4.5)

    await fly(wired, clock, mavlink.MAV_AUTOPILOT_PX4, body)
