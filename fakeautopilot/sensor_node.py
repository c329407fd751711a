"""The radiation sensor as a standalone process attached to any autopilot link.

``SensorNode`` opens one link (``udpin:``, ``udpout:`` or ``tcp:``), follows
the autopilot's GLOBAL_POSITION_INT and clock (``AutopilotTracker``), and
publishes its heartbeat and NAMED_VALUE_FLOAT readings into the link as
component 158 of the autopilot's system, so a companion on another link of
that autopilot receives them through its routing. It works against the fake
and against a real SITL's spare MAVLink port alike.

Until it has heard the autopilot it sends heartbeats as system
``system_id`` (so a ``udpin`` autopilot port learns it) but no readings.
Once it has, it asks for the position and the clock it needs on its port,
every ``REQUEST_EVERY_S`` until GLOBAL_POSITION_INT arrives: ArduPilot
streams nothing on a port until that port asks (REQUEST_DATA_STREAM, or
MAV_CMD_SET_MESSAGE_INTERVAL per message, which PX4 honours too). It says
on stderr (logging, INFO) what it has heard and what it sent.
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

from companion.config import SimMissionFile
from fakeautopilot.faults import FaultPlan
from fakeautopilot.geodesy import LocalFrame
from fakeautopilot.links import Endpoint, Link, LinkHub, parse_endpoint
from fakeautopilot.sensor import AutopilotTracker, FieldModel, RadiationSensor
from fakeautopilot.signing import AutopilotSigning

__all__ = ["SensorNode"]

logger = logging.getLogger(__name__)

REQUEST_EVERY_S = 2.0  # ask again this often [s, sim] while no position comes
HOLD_S = 0.25  # between the autopilot's messages its time runs on by this at most [s] ...
STALL_S = 1.0  # ... until this much wall time has passed with none [s]
MIN_WALL_TICK_S = 0.002  # the loop's tick at a high speed-up [s, wall]: readings run on sim time
POSITION_HZ = 10.0  # GLOBAL_POSITION_INT asked for at this rate [Hz]
CLOCK_HZ = 1.0  # SYSTEM_TIME [Hz]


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
    signing_key
        A 32-byte MAVLink 2 signing key: sign every frame, drop what is not
        signed with it (counted in ``signing.dropped``). None: no signing.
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
        signing_key: bytes | None = None,
    ) -> None:
        self.endpoint = attach if isinstance(attach, Endpoint) else parse_endpoint(attach)
        if field is None:
            from fakeautopilot.field import build_field

            field = build_field(mission)
        origin = mission.origin
        self.tracker = AutopilotTracker(LocalFrame(origin.lat_deg, origin.lon_deg, origin.alt_m))
        self.sensor = RadiationSensor(
            mission.sensor, field, FaultPlan(mission.sim.faults), seed=mission.sim.field.seed
        )
        self.speedup = speedup
        self.tick_s = tick_s
        self.default_system_id = system_id
        self.signing = AutopilotSigning(None, key=signing_key)
        self.hub = LinkHub(self._on_message, lambda link: None, lambda link: None, self.signing)
        self._start = 0.0
        self._task: asyncio.Task[None] | None = None
        self._asked_t: float | None = None  # when the stream requests last went out [s]
        self._ap_time: tuple[float, float] | None = None  # the autopilot's time [s], when [wall]
        self.requests_sent = 0
        self._heard: bool = False  # the autopilot's heartbeat, said once
        self._publishing: bool | None = None  # readings going out, said on each change

    def _local_t(self) -> float:
        """The sensor's time [s]: the autopilot's once heard, else the wall's times ``speedup``.

        The autopilot's last ``time_boot_ms``, run on by at most ``HOLD_S``
        until ``STALL_S`` of wall time pass with nothing heard: a lockstep
        SITL on a loaded host runs slower than ``speedup`` and stalls, and a
        sensor on the wall's time would take its positions for stale and its
        readings' times for the future.
        """
        wall = time.monotonic()
        if self._ap_time is None:
            return (wall - self._start) * self.speedup
        boot_s, heard_wall = self._ap_time
        quiet = wall - heard_wall
        ahead = min(quiet * self.speedup, HOLD_S)
        if quiet > STALL_S:
            ahead = HOLD_S + (quiet - STALL_S) * self.speedup
        return boot_s + ahead

    def _on_message(self, link: Link, msg: mavlink.MAVLink_message) -> None:
        boot_ms = getattr(msg, "time_boot_ms", None)
        if (
            isinstance(boot_ms, int)
            and msg.get_type() != "NAMED_VALUE_FLOAT"  # PX4 re-sends readings with ours
            and self.tracker.system_id is not None
            and (msg.get_srcSystem(), msg.get_srcComponent()) == (self.tracker.system_id, 1)
            and (
                self._ap_time is None
                or boot_ms / 1000.0 >= self._ap_time[0]
                or boot_ms / 1000.0 < self._ap_time[0] - 1.0  # it rebooted
            )
        ):
            self._ap_time = (boot_ms / 1000.0, time.monotonic())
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
        wall_tick = max(self.tick_s / self.speedup, MIN_WALL_TICK_S)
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
        if self.tracker.system_id is not None:
            self._ask(link, t, known)
        if known != self._publishing:
            self._say_publishing(known)
        height = self.tracker.fix.height_m if self.tracker.fix is not None else None
        messages = self.sensor.tick(t, xy if known else None, boot_ms or 0, height)
        for msg in messages:
            link.send(link.encode(msg, system_id, self.sensor.component_id))

    def _ask(self, link: Link, t: float, known: bool) -> None:
        """Ask the autopilot for its position and clock, until they come."""
        target = self.tracker.system_id
        assert target is not None
        if not self._heard:
            self._heard = True
            kind = _AUTOPILOT_NAMES.get(self.tracker.autopilot or 0, "an autopilot")
            logger.info("heard %s, system %d, on %s", kind, target, self.endpoint)
        if known or (self._asked_t is not None and t - self._asked_t < REQUEST_EVERY_S):
            return
        self._asked_t = t
        own = (target, self.sensor.component_id)
        for message_id, hz in (
            (mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, POSITION_HZ),
            (mavlink.MAVLINK_MSG_ID_SYSTEM_TIME, CLOCK_HZ),
        ):
            ask = mavlink.MAVLink_command_long_message(
                target, 1, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
                float(message_id), 1e6 / hz, 0, 0, 0, 0, 0,
            )  # fmt: skip
            link.send(link.encode(ask, *own))
        asked = f"GLOBAL_POSITION_INT at {POSITION_HZ:g} Hz and SYSTEM_TIME at {CLOCK_HZ:g} Hz"
        if self.tracker.autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA:
            for stream in (mavlink.MAV_DATA_STREAM_POSITION, mavlink.MAV_DATA_STREAM_EXTRA3):
                rate = POSITION_HZ if stream == mavlink.MAV_DATA_STREAM_POSITION else CLOCK_HZ
                ask = mavlink.MAVLink_request_data_stream_message(target, 1, stream, int(rate), 1)
                link.send(link.encode(ask, *own))
            asked += " (MAV_CMD_SET_MESSAGE_INTERVAL and REQUEST_DATA_STREAM)"
        else:
            asked += " (MAV_CMD_SET_MESSAGE_INTERVAL)"
        self.requests_sent += 1
        logger.info("no position from the autopilot yet: asked for %s", asked)

    def _say_publishing(self, known: bool) -> None:
        if known:
            logger.info(
                "the autopilot's position and clock are here: publishing %s at %g Hz as "
                "component %d",
                self.sensor.config.name,
                self.sensor.config.rate_hz,
                self.sensor.component_id,
            )
        elif self._publishing is not None:
            logger.info("no GLOBAL_POSITION_INT for 1 s: readings held until it comes back")
        self._publishing = known


_AUTOPILOT_NAMES = {
    mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA: "ArduPilot",
    mavlink.MAV_AUTOPILOT_PX4: "PX4",
}
