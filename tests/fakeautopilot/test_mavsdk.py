"""Real MAVSDK (the native ``mavsdk`` 4.x binding, its C++ core bundled) flies the fake.

MAVSDK listens on ``udpin://127.0.0.1:PORT`` and the fake sends there
(``udpout:``), as PX4 SITL does on its offboard port. Every wait has a timeout.
"""

from __future__ import annotations

import asyncio
import json
import math

import pytest
from fakekit import free_port, mavsdk_request_all_streams, sim_mission
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.mavlink_direct import MavlinkDirectAsync
from mavsdk.asyncio.plugins.offboard import OffboardAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
from mavsdk.plugins.offboard import PositionNedYaw, VelocityNedYaw
from mavsdk.plugins.telemetry import LandedState

from fakeautopilot.modes import Flavour, FlightMode
from fakeautopilot.server import FakeAutopilot

SPEEDUP = 5.0
TARGET = (1.0, 2.0, -2.5)  # north, east, down [m]


@pytest.mark.parametrize("flavour", list(Flavour))
async def test_mavsdk_flies_the_fake(flavour: Flavour) -> None:
    port = free_port()
    mission = sim_mission(vehicle={"estimator_warmup_s": 2.0, "takeoff_alt_m": 1.5})
    fake = FakeAutopilot(
        mission, flavour=flavour, listen=[f"udpout:127.0.0.1:{port}"], speedup=SPEEDUP
    )
    async with fake:
        config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
        async with Mavsdk(config) as sdk:
            await sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
            system = await sdk.first_autopilot(10.0)
            assert system is not None
            telemetry, action = TelemetryAsync(system), ActionAsync(system)
            offboard, direct = OffboardAsync(system), MavlinkDirectAsync(system)
            try:
                await _fly(fake, flavour, telemetry, action, offboard, direct)
            finally:
                for plugin in (direct, offboard, action, telemetry):
                    plugin.destroy()
    assert fake.handler_errors == 0


async def _fly(fake, flavour, telemetry, action, offboard, direct) -> None:
    if flavour is Flavour.ARDUPILOT:
        # ArduPilot streams nothing on a port until it asks, and MAVSDK asks for
        # no stream: its user does, as for ArduCopter SITL (docs/mavlink.md)
        await direct.send_message(mavsdk_request_all_streams(4))
    async with asyncio.timeout(15):
        async for health in telemetry.subscribe_health():
            flags = vars(health)
            if all(flags.values()):
                break
    assert set(flags) >= {"is_armable", "is_home_position_ok", "is_global_position_ok"}

    async with asyncio.timeout(10):
        await action.set_takeoff_altitude(2.5)  # PX4: PARAM_SET MIS_TAKEOFF_ALT
        await action.arm()
        await action.takeoff()
    async with asyncio.timeout(15):
        async for position in telemetry.subscribe_position():
            if position.relative_altitude_m > 2.3:
                break
    if flavour is Flavour.PX4:
        assert fake.vehicle.params.get("MIS_TAKEOFF_ALT") == 2.5

    # MAVSDK's offboard example: a first setpoint, then at once start (PX4 v1.17 accepts it)
    await offboard.set_position_ned(PositionNedYaw(*TARGET, 0.0))
    async with asyncio.timeout(10):
        await offboard.start()
    expected = FlightMode.OFFBOARD if flavour is Flavour.PX4 else FlightMode.GUIDED
    assert fake.vehicle.mode is expected

    async with asyncio.timeout(20):
        async for pv in telemetry.subscribe_position_velocity_ned():
            p = pv.position
            distance = math.dist((p.north_m, p.east_m, p.down_m), TARGET)
            if distance < 0.5:
                break
    assert distance < 0.5

    # position with a velocity feed-forward (set_position_velocity_ned): the vehicle
    # flies the sum k_p e + v_ff, so with the point held it settles v_ff / k_p past it
    await offboard.set_position_velocity_ned(
        PositionNedYaw(*TARGET, 0.0), VelocityNedYaw(0.0, 0.3, 0.0, 0.0)
    )
    async with asyncio.timeout(20):
        async for pv in telemetry.subscribe_position_velocity_ned():
            if pv.position.east_m > TARGET[1] + 0.15:
                break
    assert abs(pv.position.north_m - TARGET[0]) < 0.3

    async with asyncio.timeout(10):
        async for message in direct.subscribe_message("NAMED_VALUE_FLOAT"):
            if message.component_id == 158:
                break
    fields = json.loads(message.fields_json)
    assert fields["name"] == "RAD_CPS" and fields["value"] >= 0 and message.system_id == 1
    assert fields["time_boot_ms"] > 0

    async with asyncio.timeout(10):
        await offboard.stop()
        await action.land()
    async with asyncio.timeout(30):
        async for armed in telemetry.subscribe_armed():
            if not armed:
                break
    async with asyncio.timeout(10):
        async for landed in telemetry.subscribe_landed_state():
            if landed == LandedState.ON_GROUND:
                break
    assert fake.vehicle.kinematics.on_ground and not fake.vehicle.armed
