"""MAVProxy 1.8 as a router between the fake and a pymavlink client."""

from __future__ import annotations

import asyncio
import sys
from pathlib import Path

from fakekit import MavClient, fly_with_pymavlink, free_port, sim_mission
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from fakeautopilot.modes import Flavour
from fakeautopilot.server import FakeAutopilot

SPEEDUP = 4.0
MAVPROXY = Path(sys.executable).parent / "mavproxy.py"


# MAVProxy is a dev dependency (pyproject.toml): missing, this test fails rather than skips.
async def test_mavproxy_routes_a_pymavlink_flight(client: MavClient) -> None:
    master, out = free_port(), free_port()
    await client.udp("127.0.0.1", out, listen=True)
    proxy = await asyncio.create_subprocess_exec(
        str(MAVPROXY),
        f"--master=udpin:127.0.0.1:{master}",
        f"--out=udpout:127.0.0.1:{out}",
        "--daemon",
        "--non-interactive",
        "--no-state",
        "--default-modules=",
        stdin=asyncio.subprocess.DEVNULL,
        stdout=asyncio.subprocess.DEVNULL,
        stderr=asyncio.subprocess.DEVNULL,
    )
    mission = sim_mission(vehicle={"estimator_warmup_s": 1.0})
    fake = FakeAutopilot(
        mission, flavour=Flavour.ARDUPILOT, listen=[f"udpout:127.0.0.1:{master}"], speedup=SPEEDUP
    )
    try:
        async with fake:
            # MAVProxy forwards the fake's heartbeat once it has seen it
            hb = await client.wait("HEARTBEAT", lambda m: m.get_srcComponent() == 1, timeout=20.0)
            assert hb.autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
            seen = await fly_with_pymavlink(client, Flavour.ARDUPILOT, SPEEDUP)
    finally:
        proxy.terminate()
        async with asyncio.timeout(10):
            await proxy.wait()
    assert seen["arrival_m"] < 0.5
    assert seen["landed_state"] == mavlink.MAV_LANDED_STATE_ON_GROUND
    assert seen["nvf"].get_srcComponent() == 158
    # the fake heard the client's own ids through MAVProxy, which forwards with the sender's ids
    assert (255, 190) in fake.router.known
    assert fake.handler_errors == 0
