"""Finding the autopilot on the link, and asking it for the telemetry the companion needs.

`discover_autopilot` waits for a HEARTBEAT that `identify_autopilot` accepts
(already-received heartbeats count). `request_telemetry` then sets each
needed message's rate with MAV_CMD_SET_MESSAGE_INTERVAL (511), which PX4 and
ArduPilot both honour per message; on ArduPilot it first sends the older
REQUEST_DATA_STREAM too, which ArduPilot uses to start its stream groups
(``SRn_*`` parameters) on a link it has not streamed on yet.

Examples
--------
>>> from companion.mavlink.autopilot import Autopilot, AutopilotInfo
>>> [r.params for r in interval_requests(AutopilotInfo(1, 1, Autopilot.PX4, 2), {"ATTITUDE": 50})]
[(30.0, 20000.0)]
"""

from __future__ import annotations

import logging
from collections.abc import Mapping

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.errors import AutopilotNotFound, CommandError
from companion.mavlink.autopilot import Autopilot, AutopilotInfo, identify_autopilot
from companion.mavlink.codec import Message
from companion.mavlink.command import CommandAck, Commander, CommandRequest
from companion.mavlink.connection import MavLink

__all__ = [
    "ARDUPILOT_EXTRA_TELEMETRY_HZ",
    "TELEMETRY_HZ",
    "data_stream_request",
    "discover_autopilot",
    "interval_requests",
    "request_telemetry",
]

logger = logging.getLogger(__name__)

TELEMETRY_HZ: dict[str, float] = {
    "GLOBAL_POSITION_INT": 20.0,  # readings are placed by it: the faster, the sooner
    "LOCAL_POSITION_NED": 10.0,
    "ATTITUDE": 10.0,
    "SYS_STATUS": 2.0,
    "EXTENDED_SYS_STATE": 2.0,
    "GPS_RAW_INT": 2.0,
    "BATTERY_STATUS": 1.0,
    "HOME_POSITION": 0.5,
}
"""Messages the vehicle state needs, and their rates [Hz], on every autopilot."""

ARDUPILOT_EXTRA_TELEMETRY_HZ: dict[str, float] = {"EKF_STATUS_REPORT": 2.0}
"""Added on ArduPilot: its estimator readiness is only in EKF_STATUS_REPORT."""


async def discover_autopilot(
    link: MavLink, *, timeout_s: float, system_id: int | None = None
) -> AutopilotInfo:
    """Wait for an autopilot's HEARTBEAT and say who it is.

    Parameters
    ----------
    link
        An open link.
    timeout_s
        How long to wait [s, clock].
    system_id
        Only accept an autopilot with this system id (None: any).

    Returns
    -------
    AutopilotInfo

    Raises
    ------
    AutopilotNotFound
        If no autopilot heartbeat arrives in time.
    """
    with link.subscribe("HEARTBEAT", system_id=system_id) as heartbeats:
        seen = sorted(link.latest_by_source("HEARTBEAT").values(), key=lambda r: r[1])
        for msg, _ in seen:
            found = identify_autopilot(msg)
            if found is not None and system_id in (None, found.system_id):
                return _found(found)
        try:
            async with link.clock.timeout(timeout_s):
                async for msg in heartbeats:
                    found = identify_autopilot(msg)
                    if found is not None:
                        return _found(found)
        except TimeoutError:
            raise AutopilotNotFound(timeout_s) from None
    raise AutopilotNotFound(timeout_s)  # the link closed while waiting


def _found(info: AutopilotInfo) -> AutopilotInfo:
    logger.info(
        "autopilot %s at %d/%d (MAV_TYPE %d)",
        info.autopilot.name,
        info.system_id,
        info.component_id,
        info.vehicle_type,
    )
    return info


def interval_requests(
    autopilot: AutopilotInfo, rates_hz: Mapping[str, float]
) -> list[CommandRequest]:
    """MAV_CMD_SET_MESSAGE_INTERVAL commands for `rates_hz` (message name -> [Hz]).

    A rate of 0 stops the message (interval -1); the interval is in [us].
    """
    requests = []
    for name, rate_hz in rates_hz.items():
        msg_id = getattr(mavlink, f"MAVLINK_MSG_ID_{name}")
        interval_us = -1.0 if rate_hz <= 0 else 1e6 / rate_hz
        requests.append(
            CommandRequest(
                mavlink.MAV_CMD_SET_MESSAGE_INTERVAL,
                (float(msg_id), interval_us),
                *autopilot.target,
            )
        )
    return requests


def data_stream_request(autopilot: AutopilotInfo, rate_hz: float) -> Message:
    """REQUEST_DATA_STREAM for all of ArduPilot's stream groups at `rate_hz` [Hz]."""
    return mavlink.MAVLink_request_data_stream_message(
        autopilot.system_id,
        autopilot.component_id,
        mavlink.MAV_DATA_STREAM_ALL,
        max(1, round(rate_hz)),
        1,
    )


async def request_telemetry(
    commander: Commander,
    autopilot: AutopilotInfo,
    rates_hz: Mapping[str, float] | None = None,
    *,
    data_stream_rate_hz: float = 4.0,
) -> dict[str, CommandAck | CommandError]:
    """Ask the autopilot for the telemetry the vehicle state needs.

    Parameters
    ----------
    commander
        Sends the commands.
    autopilot
        Who to ask.
    rates_hz
        Message name -> rate [Hz]; default `TELEMETRY_HZ`, plus
        `ARDUPILOT_EXTRA_TELEMETRY_HZ` on ArduPilot.
    data_stream_rate_hz
        Rate for ArduPilot's REQUEST_DATA_STREAM [Hz].

    Returns
    -------
    dict
        Message name -> its `CommandAck`, or the `CommandError` if the
        autopilot refused or did not answer. A refusal is logged, not
        raised: the caller decides whether the missing message matters.
    """
    if rates_hz is None:
        rates_hz = dict(TELEMETRY_HZ)
        if autopilot.autopilot is Autopilot.ARDUPILOT:
            rates_hz.update(ARDUPILOT_EXTRA_TELEMETRY_HZ)
    if autopilot.autopilot is Autopilot.ARDUPILOT:
        commander.link.send(data_stream_request(autopilot, data_stream_rate_hz))
    outcome: dict[str, CommandAck | CommandError] = {}
    for name, request in zip(rates_hz, interval_requests(autopilot, rates_hz), strict=True):
        try:
            outcome[name] = await commander.command_long(
                request.target_system_component, request.command, *request.params
            )
        except CommandError as exc:
            logger.warning("%s at %g Hz: %s", name, rates_hz[name], exc)
            outcome[name] = exc
    return outcome
