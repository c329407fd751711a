"""What the fake vehicle does with each MAVLink message it hears: one handler a type.

``_HANDLERS`` maps a message type to its handler; :meth:`FakeVehicle.handle
<fakeautopilot.vehicle.FakeVehicle.handle>` calls it with the vehicle, the
message, the time, the link and the list it appends its answers to. Commands
(COMMAND_LONG, COMMAND_INT) are decoded here and executed in
:mod:`fakeautopilot.vehicle_commands`; SET_MODE, the parameter protocol,
position targets (local and global, each flavour's frames and type masks),
ArduPilot's REQUEST_DATA_STREAM, PX4's NAMED_VALUE_FLOAT, PING and TIMESYNC
are answered here. A message a handler does not know is ignored, as both
autopilots do.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from fakeautopilot.dynamics import Command, PositionCommand, VelocityCommand
from fakeautopilot.modes import Flavour, decode_custom_mode
from fakeautopilot.telemetry import ARDUPILOT_STREAM_GROUPS
from fakeautopilot.vehicle_state import (
    AUTOPILOT_COMPONENT,
    LinkId,
    Outgoing,
    _CommandRequest,
    _NamedValue,
)

if TYPE_CHECKING:
    from fakeautopilot.vehicle import FakeVehicle

__all__: list[str] = []

# SET_POSITION_TARGET_* type_mask bits
_IGNORE_POSITION = 0b111
_IGNORE_VELOCITY = 0b111000
_IGNORE_YAW = 1024


def _target_ok(system: int, component: int, me: int) -> bool:
    return system in (0, me) and component in (0, AUTOPILOT_COMPONENT)


# -- message handlers -----------------------------------------------------------------


def _on_command_long(
    v: FakeVehicle, msg: mavlink.MAVLink_message, now: float, link: LinkId, out: list[Outgoing]
) -> None:
    if not _target_ok(msg.target_system, msg.target_component, v.system_id):
        return
    params = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7)
    request = _CommandRequest(
        msg.command, params, (msg.get_srcSystem(), msg.get_srcComponent()), link, msg.confirmation
    )
    out.extend(v._command(request, now))


def _on_command_int(
    v: FakeVehicle, msg: mavlink.MAVLink_message, now: float, link: LinkId, out: list[Outgoing]
) -> None:
    if not _target_ok(msg.target_system, msg.target_component, v.system_id):
        return
    global_frames = (
        mavlink.MAV_FRAME_GLOBAL,
        mavlink.MAV_FRAME_GLOBAL_INT,
        mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
        mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    )
    scale = 1e-7 if msg.frame in global_frames else 1.0
    x = math.nan if msg.x == 0x7FFFFFFF else msg.x * scale
    y = math.nan if msg.y == 0x7FFFFFFF else msg.y * scale
    z = msg.z
    if msg.frame in (
        mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
        mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    ):
        z = z + v.home_geodetic[2] if math.isfinite(z) else z
    params = (msg.param1, msg.param2, msg.param3, msg.param4, x, y, z)
    request = _CommandRequest(
        msg.command, params, (msg.get_srcSystem(), msg.get_srcComponent()), link, 0, msg.frame
    )
    out.extend(v._command(request, now))


def _on_set_mode(
    v: FakeVehicle, msg: mavlink.MAVLink_message, now: float, link: LinkId, out: list[Outgoing]
) -> None:
    if msg.target_system not in (0, v.system_id):
        return
    if not msg.base_mode & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
        return
    result = v._request_mode(decode_custom_mode(v.flavour, msg.custom_mode), now)
    # SET_MODE has no ack of its own; both autopilots answer with COMMAND_ACK for DO_SET_MODE
    ack = mavlink.MAVLink_command_ack_message(
        mavlink.MAV_CMD_DO_SET_MODE, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()
    )
    out.append(Outgoing(ack, link))


def _on_param_request_list(
    v: FakeVehicle, msg: mavlink.MAVLink_message, now: float, link: LinkId, out: list[Outgoing]
) -> None:
    if _target_ok(msg.target_system, msg.target_component, v.system_id):
        out.extend(Outgoing(v.params.value_message(name), link) for name in v.params.names)


def _on_param_request_read(
    v: FakeVehicle, msg: mavlink.MAVLink_message, now: float, link: LinkId, out: list[Outgoing]
) -> None:
    if not _target_ok(msg.target_system, msg.target_component, v.system_id):
        return
    names = v.params.names
    if msg.param_index >= 0:
        name = names[msg.param_index] if msg.param_index < len(names) else None
    else:
        name = _param_name(msg.param_id)
    if name is not None and name in v.params:
        out.append(Outgoing(v.params.value_message(name), link))


def _on_param_set(
    v: FakeVehicle, msg: mavlink.MAVLink_message, now: float, link: LinkId, out: list[Outgoing]
) -> None:
    if not _target_ok(msg.target_system, msg.target_component, v.system_id):
        return
    name = _param_name(msg.param_id)
    if name not in v.params:
        return  # both autopilots stay silent about unknown names
    v.params.set(name, float(v.params.decode_wire(name, msg.param_value)))
    out.append(Outgoing(v.params.value_message(name)))  # broadcast, as both do


def _param_name(raw: bytes | str) -> str:
    text = raw.decode("ascii", "replace") if isinstance(raw, bytes) else raw
    return text.split("\x00", 1)[0]


def _mask_command(
    v: FakeVehicle,
    type_mask: int,
    position: tuple[float, float, float],
    velocity: tuple[float, float, float],
    yaw: float,
) -> Command:
    yaw_rad = None if type_mask & _IGNORE_YAW else yaw
    if type_mask & _IGNORE_POSITION == 0:
        # position and velocity both given: the velocity is the trajectory's feed-forward
        feed_forward = velocity if type_mask & _IGNORE_VELOCITY == 0 else None
        return PositionCommand(position, yaw_rad, velocity_ff_ned_m_s=feed_forward)
    if type_mask & _IGNORE_POSITION == _IGNORE_POSITION and type_mask & _IGNORE_VELOCITY == 0:
        return VelocityCommand(velocity, yaw_rad)
    return None  # partial masks and acceleration-only targets are not flown


def _on_position_target_local(
    v: FakeVehicle, msg: mavlink.MAVLink_message, now: float, link: LinkId, out: list[Outgoing]
) -> None:
    if not _target_ok(msg.target_system, msg.target_component, v.system_id):
        return
    frame = msg.coordinate_frame
    kin = v.kinematics
    position = (msg.x, msg.y, msg.z)
    velocity = (msg.vx, msg.vy, msg.vz)
    yaw = kin.yaw_rad
    c, s = math.cos(yaw), math.sin(yaw)
    body = frame in (
        mavlink.MAV_FRAME_BODY_NED,
        mavlink.MAV_FRAME_BODY_OFFSET_NED,
        mavlink.MAV_FRAME_BODY_FRD,
    )
    offset = frame in (mavlink.MAV_FRAME_LOCAL_OFFSET_NED, mavlink.MAV_FRAME_BODY_OFFSET_NED)
    if v.flavour is Flavour.PX4:
        supported = frame in (
            mavlink.MAV_FRAME_LOCAL_NED,
            mavlink.MAV_FRAME_BODY_NED,
            mavlink.MAV_FRAME_BODY_FRD,
        )
        if frame != mavlink.MAV_FRAME_LOCAL_NED and msg.type_mask & _IGNORE_POSITION == 0:
            supported = False  # PX4 flies body-frame velocities only
    else:
        supported = frame in (
            mavlink.MAV_FRAME_LOCAL_NED,
            mavlink.MAV_FRAME_LOCAL_OFFSET_NED,
            mavlink.MAV_FRAME_BODY_NED,
            mavlink.MAV_FRAME_BODY_OFFSET_NED,
        )
    if not supported:
        return
    if body:
        velocity = (c * msg.vx - s * msg.vy, s * msg.vx + c * msg.vy, msg.vz)
        position = (c * msg.x - s * msg.y, s * msg.x + c * msg.y, msg.z)
    if offset or (body and v.flavour is Flavour.ARDUPILOT):
        pn, pe, pd = kin.position_ned_m
        position = (pn + position[0], pe + position[1], pd + position[2])
    v._setpoint(_mask_command(v, msg.type_mask, position, velocity, msg.yaw), now)


def _on_position_target_global(
    v: FakeVehicle, msg: mavlink.MAVLink_message, now: float, link: LinkId, out: list[Outgoing]
) -> None:
    if not _target_ok(msg.target_system, msg.target_component, v.system_id):
        return
    frame = msg.coordinate_frame
    if frame == mavlink.MAV_FRAME_GLOBAL_INT:
        alt = msg.alt
    elif frame in (
        mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
    ):
        alt = msg.alt + v.home_geodetic[2]  # flat ground: terrain height is home height
    else:
        return
    east, north, up = v.ekf_frame.from_geodetic(msg.lat_int * 1e-7, msg.lon_int * 1e-7, alt)
    v._setpoint(
        _mask_command(v, msg.type_mask, (north, east, -up), (msg.vx, msg.vy, msg.vz), msg.yaw), now
    )


def _on_request_data_stream(
    v: FakeVehicle, msg: mavlink.MAVLink_message, now: float, link: LinkId, out: list[Outgoing]
) -> None:
    if v.flavour is not Flavour.ARDUPILOT or msg.target_system not in (0, v.system_id):
        return
    if msg.req_stream_id == mavlink.MAV_DATA_STREAM_ALL:
        groups: Sequence[int] = tuple(ARDUPILOT_STREAM_GROUPS)
    else:
        groups = (msg.req_stream_id,) if msg.req_stream_id in ARDUPILOT_STREAM_GROUPS else ()
    streams = v._links[link].streams
    for group in groups:
        for name in ARDUPILOT_STREAM_GROUPS[group]:
            on = msg.start_stop and msg.req_message_rate > 0
            streams.set_interval(name, 1.0 / msg.req_message_rate if on else None)


def _on_named_value_float(
    v: FakeVehicle, msg: mavlink.MAVLink_message, now: float, link: LinkId, out: list[Outgoing]
) -> None:
    own = (msg.get_srcSystem(), msg.get_srcComponent()) == (v.system_id, AUTOPILOT_COMPONENT)
    if v.flavour is not Flavour.PX4 or own:
        return
    count = 1 if v._named_value is None else v._named_value.count + 1
    # PX4 stamps the debug value on reception, on its own clock
    v._named_value = _NamedValue(
        _param_name(msg.name), float(msg.value), v.time_boot_ms(now), count
    )


def _on_ping(
    v: FakeVehicle, msg: mavlink.MAVLink_message, now: float, link: LinkId, out: list[Outgoing]
) -> None:
    if msg.target_system == 0 and msg.target_component == 0:
        reply = mavlink.MAVLink_ping_message(
            msg.time_usec, msg.seq, msg.get_srcSystem(), msg.get_srcComponent()
        )
        out.append(Outgoing(reply, link))


def _on_timesync(
    v: FakeVehicle, msg: mavlink.MAVLink_message, now: float, link: LinkId, out: list[Outgoing]
) -> None:
    if msg.tc1 == 0:
        reply = mavlink.MAVLink_timesync_message(round((now - v._state.boot_t) * 1e9), msg.ts1)
        out.append(Outgoing(reply, link))


_HANDLERS = {
    "COMMAND_LONG": _on_command_long,
    "COMMAND_INT": _on_command_int,
    "SET_MODE": _on_set_mode,
    "PARAM_REQUEST_LIST": _on_param_request_list,
    "PARAM_REQUEST_READ": _on_param_request_read,
    "PARAM_SET": _on_param_set,
    "SET_POSITION_TARGET_LOCAL_NED": _on_position_target_local,
    "SET_POSITION_TARGET_GLOBAL_INT": _on_position_target_global,
    "REQUEST_DATA_STREAM": _on_request_data_stream,
    "NAMED_VALUE_FLOAT": _on_named_value_float,
    "PING": _on_ping,
    "TIMESYNC": _on_timesync,
}
