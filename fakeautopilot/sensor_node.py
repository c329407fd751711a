"""The radiation sensor as a standalone process attached to any autopilot link.

``SensorNode`` opens one link (``udpin:``, ``udpout:`` or ``tcp:``), follows
the autopilot's GLOBAL_POSITION_INT and clock (``AutopilotTracker``), and
publishes its heartbeat and NAMED_VALUE_FLOAT readings into the link as
component 158 of the autopilot's system, so a companion on another link of
that autopilot receives them through its routing. It works against the fake
and against a real SITL's spare MAVLink port alike.

Until it has heard the autopilot it sends heartbeats as system
``system_id`` (so a ``udpin`` autopilot port learns it) but no readings.
It reads the field where the autopilot says the vehicle is: it cannot know
the estimate's GNSS error, which the in-process sensor of the fake
autopilot reads past (``FakeVehicle.true_xy_m``).
"""

from __future__ import annotations

import asyncio
import contextlib
import itertools
import logging
import time

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from fakeautopilot.config import SimMissionFile
from fakeautopilot.faults import FaultPlan
from fakeautopilot.geodesy import LocalFrame
from fakeautopilot.links import Endpoint, Link, LinkHub, parse_endpoint
from fakeautopilot.sensor import AutopilotTracker, FieldModel, RadiationSensor

__all__ = ["SensorNode"]

logger = logging.getLogger(__name__)


class SensorNode:
    """Standalone sensor: one link, one tracker, one ``RadiationSensor``.

    Parameters
    ----------
    mission
        The mission (``origin`` places GLOBAL_POSITION_INT, ``sensor`` and ``sim.field``).
    attach
        The autopilot link to attach to.
    speedup
        The autopilot's sim speedup, so rates follow its clock.
    field
        The radiation field; by default the mission's.
    system_id
        System id to use until the autopilot's is known.
    """

    def __init__(
        self,
        mission: SimMissionFile,
        attach: str | Endpoint,
        *,
        speedup: float = 1.0,
        field: FieldModel | None = None,
        system_id: int = 1,
        tick_s: float = 0.02,
    ) -> None:
        self.endpoint = attach if isinstance(attach, Endpoint) else parse_endpoint(attach)
        if field is None:
            from fakeautopilot.field import RadiationField

            field = RadiationField.from_config(mission.sim.field)
        origin = mission.origin
        self.tracker = AutopilotTracker(LocalFrame(origin.lat_deg, origin.lon_deg, origin.alt_m))
        self.sensor = RadiationSensor(
            mission.sensor, field, FaultPlan(mission.sim.faults), seed=mission.sim.field.seed
        )
        self.speedup = speedup
        self.tick_s = tick_s
        self.default_system_id = system_id
        self.hub = LinkHub(self._on_message, lambda link: None, lambda link: None)
        self._start = 0.0
        self._task: asyncio.Task[None] | None = None

    def _local_t(self) -> float:
        return (time.monotonic() - self._start) * self.speedup

    def _on_message(self, link: Link, msg: mavlink.MAVLink_message) -> None:
        self.tracker.apply(msg, self._local_t())

    async def __aenter__(self) -> SensorNode:
        self._start = time.monotonic()
        await self.hub.open(self.endpoint)
        self._task = asyncio.create_task(self._loop(), name="sensor")
        return self

    async def __aexit__(self, *exc: object) -> None:
        if self._task is not None:
            self._task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._task
        self.hub.close()

    async def wait_closed(self) -> None:
        if self._task is not None:
            await self._task

    async def _loop(self) -> None:
        wall_tick = self.tick_s / self.speedup
        for k in itertools.count(1):
            delay = self._start + k * wall_tick - time.monotonic()
            await asyncio.sleep(delay if delay > 0 else 0)
            self._step(self._local_t())

    def _step(self, t: float) -> None:
        link = self.hub.links[0] if self.hub.links else None
        if link is None:
            return
        system_id = self.tracker.system_id or self.default_system_id
        xy = self.tracker.position_xy_m(t)
        boot_ms = self.tracker.time_boot_ms(t)
        known = xy is not None and boot_ms is not None
        messages = self.sensor.tick(t, xy if known else None, boot_ms or 0)
        for msg in messages:
            link.send(link.encode(msg, system_id, self.sensor.component_id))
