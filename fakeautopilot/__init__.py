"""A fake PX4 / ArduPilot copter speaking MAVLink 2, with a radiation sensor and faults.

The pure core (``FakeVehicle``, ``RadiationSensor``, ``FaultPlan``, ``Router``)
takes time as data; ``FakeAutopilot`` is the asyncio shell that serves it on
UDP and TCP links. It never imports ``companion``.
"""

from fakeautopilot.faults import FaultPlan, FaultsConfig
from fakeautopilot.modes import Flavour, FlightMode
from fakeautopilot.router import Router
from fakeautopilot.sensor import RadiationSensor
from fakeautopilot.server import FakeAutopilot
from fakeautopilot.vehicle import FakeVehicle
from fakeautopilot.vehicle_config import VehicleConfig

__all__ = [
    "FakeAutopilot",
    "FakeVehicle",
    "FaultPlan",
    "FaultsConfig",
    "Flavour",
    "FlightMode",
    "RadiationSensor",
    "Router",
    "VehicleConfig",
]
