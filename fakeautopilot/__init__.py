"""A fake PX4 / ArduPilot copter speaking MAVLink 2, with a radiation sensor and faults.

The pure core (``FakeVehicle``, ``RadiationSensor``, ``FaultPlan``, ``Router``)
takes time as data; ``FakeAutopilot`` is the asyncio shell that serves it on
UDP and TCP links. Of the companion it imports only
the mission file's schema, ``companion.config``.
"""

from fakeautopilot.faults import FaultPlan
from fakeautopilot.modes import Flavour, FlightMode
from fakeautopilot.router import Router
from fakeautopilot.sensor import RadiationSensor
from fakeautopilot.server import FakeAutopilot
from fakeautopilot.vehicle import FakeVehicle

__all__ = [
    "FakeAutopilot",
    "FakeVehicle",
    "FaultPlan",
    "Flavour",
    "FlightMode",
    "RadiationSensor",
    "Router",
]
