"""Any source republished as the sensor's NAMED_VALUE_FLOAT on a MAVLink link.

For a detector plugged into another computer of the vehicle than the
companion's: :func:`publish` reads the source there and sends each reading as
NAMED_VALUE_FLOAT ``sensor.name`` from component ``sensor.component_id`` of
the autopilot's system, its ``time_boot_ms`` the autopilot's time the reading
was measured, which is what the companion's default ``mavlink`` source takes
in (docs/mavlink.md). It follows the autopilot's clock from the timed
messages the link carries (`companion.mavlink.clock.AutopilotClock`), as the
simulator's standalone sensor does; until the autopilot is heard a reading
has no time on its clock and is not sent (counted ``no_clock``).
"""

from __future__ import annotations

import contextlib
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field

from companion.config import SensorConfig
from companion.errors import IsolineError
from companion.mavlink.clock import AutopilotClock
from companion.mavlink.connection import MavLink
from companion.mavlink.discovery import discover_autopilot
from companion.sensors import SensorSource, open_source, reopened

__all__ = ["Published", "publish"]

_DISCOVER_S = 3600.0  # wait this long for the autopilot's heartbeat [s]


@dataclass
class Published:
    """What :func:`publish` did: readings sent, and those not sent by reason."""

    sent: int = 0
    not_sent: Counter[str] = field(default_factory=Counter)
    system_id: int | None = None  # the autopilot's, whose component the sensor speaks as


async def publish(
    sensor: SensorConfig,
    url: str,
    *,
    source: SensorSource | None = None,
    say: Callable[[str], None] = print,
    count: int | None = None,
    clock: AutopilotClock | None = None,
    done: Published | None = None,
) -> Published:
    """Republish ``sensor.source`` (or ``source``) on the link at ``url``; see the module.

    Runs until ``count`` readings have been sent (None: until cancelled),
    counting into ``done`` as it goes (a caller that cancels it keeps that).
    Raises `LinkUrlError` for a URL that does not parse, `LinkLost` for a
    link that will not open.
    """
    clock = clock or AutopilotClock(1.0)
    done = done if done is not None else Published()
    async with MavLink.from_url(url, component_id=sensor.component_id, clock=clock) as link:
        if source is None:
            source = open_source(sensor, clock.autopilot_ms)
        if source is None:
            raise ValueError("sensor.source is mavlink: there is nothing to republish")
        say(f"sensor: {source.where}; waiting for the autopilot on {url}")
        found = await discover_autopilot(link, timeout_s=_DISCOVER_S)
        clock.follow(found.system_id)
        link.codec.mav.srcSystem = done.system_id = found.system_id  # its component, as 158
        say(
            f"autopilot: system {found.system_id}: sending {sensor.name} as component "
            f"{sensor.component_id}"
        )
        name = sensor.name.encode()
        async for item in reopened(source, sleep=clock.sleep, say=say):
            if item.value is None or item.time_boot_ms is None:
                done.not_sent[item.problem or "no_clock"] += 1
                continue
            msg = link.codec.mav.named_value_float_encode(
                item.time_boot_ms & 0xFFFFFFFF, name, item.value
            )
            with contextlib.suppress(IsolineError):  # a link that failed: its reader says so
                link.send(msg)
                done.sent += 1
            if count is not None and done.sent >= count:
                break
    return done
