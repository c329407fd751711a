"""MAVLink link, commands and vehicle state: the layer the mission runner sits on.

Pure core (no I/O, no clock, time passed in): `Codec`, `CommandTransaction`,
`VehicleStateTracker`, the mode tables in `autopilot`, the setpoint builders.
Thin asyncio shell: the transports, `MavLink` (one reader that fans out, our
heartbeat), `Commander`, `discover_autopilot`, `Vehicle`.

Modules: ``codec`` (frames <-> messages), ``signing`` (MAVLink 2 signing:
sign, check, drop and count), ``url`` (connection URLs),
``transport``/``udp``/``tcp``/``serial_port`` (byte transports, the in-memory
pair), ``clock`` (real, scaled and fake time), ``fanout`` (subscriptions),
``connection`` (`MavLink`), ``command`` (COMMAND_LONG/ACK), ``autopilot``
(PX4 vs ArduPilot, flight modes), ``discovery`` (find the autopilot, ask for
telemetry), ``state`` and ``history`` (the vehicle's state, where it was
when), ``setpoint`` (position targets), ``vehicle`` (`Vehicle`).
"""

from companion.mavlink.autopilot import Autopilot, AutopilotInfo
from companion.mavlink.clock import Clock, FakeClock, ScaledClock
from companion.mavlink.codec import Codec
from companion.mavlink.command import CommandAck, Commander, CommandTransaction
from companion.mavlink.connection import LinkState, MavLink
from companion.mavlink.discovery import discover_autopilot
from companion.mavlink.fanout import Subscription
from companion.mavlink.setpoint import global_position_target, local_position_target
from companion.mavlink.state import VehicleState, VehicleStateTracker
from companion.mavlink.transport import MemoryTransport, Transport, memory_pair, open_transport
from companion.mavlink.vehicle import Vehicle

__all__ = [
    "Autopilot",
    "AutopilotInfo",
    "Clock",
    "Codec",
    "CommandAck",
    "CommandTransaction",
    "Commander",
    "FakeClock",
    "LinkState",
    "MavLink",
    "MemoryTransport",
    "ScaledClock",
    "Subscription",
    "Transport",
    "Vehicle",
    "VehicleState",
    "VehicleStateTracker",
    "discover_autopilot",
    "global_position_target",
    "local_position_target",
    "memory_pair",
    "open_transport",
]
