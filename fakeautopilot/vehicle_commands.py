"""What the fake vehicle does with a command: MAV_CMD_* executed, acked once.

:meth:`VehicleCommands._command` answers one COMMAND_LONG or COMMAND_INT
(already decoded into a ``_CommandRequest`` by
:mod:`fakeautopilot.vehicle_messages`): a retransmission is acked and not
acted on again, a command the fault plan denies gets its denial, and the rest
go to :meth:`VehicleCommands._execute`, one branch per MAV_CMD (arm and
disarm, take-off, land, return, set mode, request message, message
intervals, reboot, set home, change speed). A part of
:class:`~fakeautopilot.vehicle.FakeVehicle`, which owns the state and the
flight logic these commands start.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from fakeautopilot.faults import FaultPlan
from fakeautopilot.modes import Flavour, FlightMode, decode_set_mode
from fakeautopilot.params import ParamTable
from fakeautopilot.telemetry import MESSAGE_IDS, MESSAGE_NAMES, build
from fakeautopilot.vehicle_state import LinkId, Outgoing, _CommandRequest
from fakeautopilot.vehicle_telemetry import VehicleTelemetry

__all__ = ["FORCE_MAGIC", "RETRANSMIT_WINDOW_S", "VehicleCommands"]

FORCE_MAGIC = 21196  # MAV_CMD_COMPONENT_ARM_DISARM param2 to force
RETRANSMIT_WINDOW_S = 2.0


class VehicleCommands(VehicleTelemetry):
    """Command execution, acks and retransmissions (a part of the vehicle)."""

    # the vehicle's state this reads and steers (FakeVehicle.__init__ sets it)
    params: ParamTable
    faults: FaultPlan
    _last_t: float

    if TYPE_CHECKING:  # the vehicle's flight logic, which the commands start

        def _arm(self, now: float, force: bool) -> int: ...

        def _disarm(self, now: float, force: bool, reason: str) -> int: ...

        def _takeoff(self, request: _CommandRequest, now: float) -> int: ...

        def _set_mode(self, mode: FlightMode, now: float) -> None: ...

        def _request_mode(self, mode: FlightMode | None, now: float) -> int: ...

        def _begin_reboot(self, now: float) -> None: ...

    def _command(self, request: _CommandRequest, now: float) -> list[Outgoing]:
        # A retransmission is the same command again from the same sender with
        # nothing else in between, within a short window: ack it, act once.
        key = (request.command, tuple(_param_key(p) for p in request.params))
        last = self._state.accepted.get(request.source)
        if last is not None and last[0] == key and now - last[1] <= RETRANSMIT_WINDOW_S:
            return [self._ack(request, mavlink.MAV_RESULT_ACCEPTED)]
        self._state.accepted.pop(request.source, None)
        denial = self.faults.command_denial(request.command, now)
        if denial is not None:
            return [self._ack(request, denial)]
        replies: list[Outgoing] = []
        result = self._execute(request, now, replies)
        if result == mavlink.MAV_RESULT_ACCEPTED:
            self._state.accepted[request.source] = (key, now)
        return [self._ack(request, result), *replies]

    def _ack(self, request: _CommandRequest, result: int) -> Outgoing:
        ack = mavlink.MAVLink_command_ack_message(
            request.command, result, 0, 0, request.source[0], request.source[1]
        )
        return Outgoing(ack, request.link)

    def _execute(self, r: _CommandRequest, now: float, replies: list[Outgoing]) -> int:
        p1, p2, p3, _, p5, p6, p7 = r.params
        c = r.command
        if c == mavlink.MAV_CMD_COMPONENT_ARM_DISARM:
            force = _whole(p2) == FORCE_MAGIC
            if p1 >= 0.5:
                return self._arm(now, force)
            return self._disarm(now, force, "Disarmed by external command")
        if c == mavlink.MAV_CMD_NAV_TAKEOFF:
            return self._takeoff(r, now)
        if c == mavlink.MAV_CMD_NAV_LAND:
            if self.kinematics.on_ground and not self._state.armed:
                return (
                    mavlink.MAV_RESULT_ACCEPTED
                    if self.flavour is Flavour.PX4
                    else mavlink.MAV_RESULT_FAILED
                )
            self._set_mode(FlightMode.LAND, now)
            return mavlink.MAV_RESULT_ACCEPTED
        if c == mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            return self._request_mode(FlightMode.RETURN, now)
        if c == mavlink.MAV_CMD_DO_SET_MODE:
            return self._request_mode(decode_set_mode(self.flavour, p1, p2, p3), now)
        if c in (mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES):
            message_id = (
                _whole(p1)
                if c == mavlink.MAV_CMD_REQUEST_MESSAGE
                else MESSAGE_IDS["AUTOPILOT_VERSION"]
            )
            return self._request_message(message_id, now, r.link, replies)
        if c == mavlink.MAV_CMD_GET_HOME_POSITION:
            return self._request_message(MESSAGE_IDS["HOME_POSITION"], now, r.link, replies)
        if c == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL:
            return self._set_message_interval(_whole(p1), _finite(p2), r.link)
        if c == mavlink.MAV_CMD_GET_MESSAGE_INTERVAL:
            return self._get_message_interval(_whole(p1), r.link, replies)
        if c == mavlink.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN:
            if _whole(p1) == 0:
                return mavlink.MAV_RESULT_ACCEPTED
            if _whole(p1) != 1:
                return mavlink.MAV_RESULT_UNSUPPORTED
            if self._state.armed:
                return mavlink.MAV_RESULT_DENIED
            self._begin_reboot(now)
            return mavlink.MAV_RESULT_ACCEPTED
        if c == mavlink.MAV_CMD_DO_SET_HOME:
            return self._set_home(_whole(p1) == 1, p5, p6, p7)
        if c == mavlink.MAV_CMD_DO_CHANGE_SPEED:
            if p2 > 0:
                name = "MPC_XY_VEL_MAX" if self.flavour is Flavour.PX4 else "WPNAV_SPEED"
                scale = 1.0 if self.flavour is Flavour.PX4 else 100.0
                self.params.set(name, p2 * scale)
            return mavlink.MAV_RESULT_ACCEPTED
        return mavlink.MAV_RESULT_UNSUPPORTED

    def _request_message(
        self, message_id: int, now: float, link: LinkId, replies: list[Outgoing]
    ) -> int:
        name = MESSAGE_NAMES.get(message_id)
        message = None if name is None else self._build(name, self._snapshot(now), link)
        if message is None:
            return mavlink.MAV_RESULT_UNSUPPORTED
        replies.append(Outgoing(message, link))
        return mavlink.MAV_RESULT_ACCEPTED

    def _set_message_interval(self, message_id: int, interval_us: float, link: LinkId) -> int:
        name = MESSAGE_NAMES.get(message_id)
        if name is None or name in ("AUTOPILOT_VERSION", "HEARTBEAT"):
            return mavlink.MAV_RESULT_UNSUPPORTED
        if name == "NAMED_VALUE_FLOAT":
            streamable = self.flavour is Flavour.PX4
        else:
            streamable = build(name, self._snapshot(self._last_t)) is not None
        if not streamable:
            return mavlink.MAV_RESULT_UNSUPPORTED
        streams = self._links[link].streams
        if interval_us < 0:
            streams.set_interval(name, None)
        elif interval_us == 0:
            streams.reset_default(name)
        else:
            streams.set_interval(name, interval_us / 1e6)
        return mavlink.MAV_RESULT_ACCEPTED

    def _get_message_interval(self, message_id: int, link: LinkId, replies: list[Outgoing]) -> int:
        name = MESSAGE_NAMES.get(message_id)
        if name is None:
            return mavlink.MAV_RESULT_UNSUPPORTED
        if name == "HEARTBEAT":
            interval_us = 1_000_000
        else:
            interval = self._links[link].streams.interval_s(name)
            interval_us = -1 if interval is None else round(interval * 1e6)
        replies.append(
            Outgoing(mavlink.MAVLink_message_interval_message(message_id, interval_us), link)
        )
        return mavlink.MAV_RESULT_ACCEPTED

    def _set_home(self, use_current: bool, lat: float, lon: float, alt: float) -> int:
        if use_current:
            n, e, d = self.kinematics.position_ned_m
        else:
            if not (math.isfinite(lat) and math.isfinite(lon)):
                return mavlink.MAV_RESULT_DENIED
            east, north, up = self.ekf_frame.from_geodetic(
                lat, lon, alt if math.isfinite(alt) else self.ekf_frame.alt_m
            )
            n, e, d = north, east, -up
        self.home_ned_m = (n, e, d)
        self.home_geodetic = self.ekf_frame.to_geodetic(e, n, -d)
        return mavlink.MAV_RESULT_ACCEPTED


def _whole(value: float) -> int:
    """A command param as an integer; NaN (MAVSDK's "unused") is 0."""
    return round(value) if math.isfinite(value) else 0


def _finite(value: float) -> float:
    return value if math.isfinite(value) else 0.0


def _param_key(value: float) -> float | str:
    return "nan" if math.isnan(value) else round(value, 5)
