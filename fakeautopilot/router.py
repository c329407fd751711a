"""MAVLink routing between the autopilot's links, as PX4 and ArduPilot do it.

Pure: ``Router.route(link, msg)`` says whether the autopilot itself should
process a message that arrived on ``link`` and to which other links its bytes
are forwarded unchanged (with the sender's ids). The router learns, from each
message, which system and component sit behind which link.

- A broadcast (no target, or target system 0) is processed and forwarded to
  every other link the router has heard from. A link nobody has spoken on
  gets nothing forwarded (PX4 forwards only to links whose peer has sent
  something; ArduPilot only to links it has heard from).
- A message for this autopilot (target ``(own system, 0 or 1)``) is processed
  and not forwarded.
- A message for another system or component is forwarded only to the links
  where that target was seen (component 0: any component of the system).

PX4's re-emission of NAMED_VALUE_FLOAT under its own ids is not routing; the
vehicle does it (``FakeVehicle``).

>>> from pymavlink.dialects.v20 import ardupilotmega as mavlink
>>> router = Router(system_id=1)
>>> hb = mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3)
>>> hb._header = mavlink.MAVLink_header(0, srcSystem=255, srcComponent=190)
>>> router.route("gcs", hb)
Route(to_autopilot=True, forward=())
>>> router.route("sensor", hb)
Route(to_autopilot=True, forward=('gcs',))
"""

from __future__ import annotations

from collections.abc import Hashable
from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mavlink

__all__ = ["Route", "Router", "message_target"]

LinkId = Hashable


@dataclass(frozen=True)
class Route:
    """Where one received message goes."""

    to_autopilot: bool
    forward: tuple[LinkId, ...]


def message_target(msg: mavlink.MAVLink_message) -> tuple[int, int]:
    """``(target_system, target_component)``; 0 where the message has none."""
    return int(getattr(msg, "target_system", 0) or 0), int(getattr(msg, "target_component", 0) or 0)


class Router:
    """Routing table of one autopilot (``system_id``, component 1)."""

    def __init__(self, system_id: int = 1, component_id: int = 1) -> None:
        self.system_id = system_id
        self.component_id = component_id
        self._seen: dict[tuple[int, int], set[LinkId]] = {}
        self._heard: list[LinkId] = []

    @property
    def heard(self) -> tuple[LinkId, ...]:
        """Links that have received at least one message, in order of first contact."""
        return tuple(self._heard)

    @property
    def known(self) -> frozenset[tuple[int, int]]:
        """Every (system, component) the router has seen a message from."""
        return frozenset(key for key, links in self._seen.items() if links)

    def forget(self, link: LinkId) -> None:
        """Drop a closed link."""
        if link in self._heard:
            self._heard.remove(link)
        for links in self._seen.values():
            links.discard(link)

    def learn(self, link: LinkId, msg: mavlink.MAVLink_message) -> None:
        if link not in self._heard:
            self._heard.append(link)
        self._seen.setdefault((msg.get_srcSystem(), msg.get_srcComponent()), set()).add(link)

    def route(self, link: LinkId, msg: mavlink.MAVLink_message) -> Route:
        """Learn from ``msg`` (arrived on ``link``) and say where it goes."""
        self.learn(link, msg)
        system, component = message_target(msg)
        others = tuple(other for other in self._heard if other != link)
        if system == 0:
            return Route(True, others)
        if system == self.system_id and component in (0, self.component_id):
            forward = self._links_of(system, component, link) if component == 0 else ()
            return Route(True, forward)
        return Route(False, self._links_of(system, component, link))

    def _links_of(self, system: int, component: int, source: LinkId) -> tuple[LinkId, ...]:
        found: list[LinkId] = []
        for (sys_id, comp_id), links in self._seen.items():
            if sys_id == system and (component == 0 or comp_id == component):
                found.extend(other for other in links if other != source and other not in found)
        # keep the order of first contact, so forwarding is deterministic
        return tuple(other for other in self._heard if other in found)
