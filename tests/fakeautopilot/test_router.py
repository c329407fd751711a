"""Routing rules (pure), as PX4 and ArduPilot forward between links."""

from __future__ import annotations

from fakekit import wire
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from fakeautopilot.router import Route, Router


def heartbeat(system: int, component: int):
    return wire(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3), system, component)


def test_broadcast_goes_only_to_links_that_have_spoken() -> None:
    router = Router()
    assert router.route("sensor", heartbeat(1, 158)) == Route(True, ())  # nobody else spoke yet
    router.route("gcs", heartbeat(255, 190))
    nvf = wire(mavlink.MAVLink_named_value_float_message(1, b"RAD_CPS", 3.0), 1, 158)
    assert router.route("sensor", nvf) == Route(True, ("gcs",))
    router.route("companion", heartbeat(1, 191))
    assert router.route("sensor", nvf) == Route(True, ("gcs", "companion"))
    router.forget("gcs")
    assert router.route("sensor", nvf) == Route(True, ("companion",))


def test_messages_for_the_autopilot_are_not_forwarded() -> None:
    router = Router()
    router.route("a", heartbeat(255, 190))
    router.route("b", heartbeat(254, 190))
    cmd = wire(mavlink.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0))
    assert router.route("a", cmd) == Route(True, ())


def test_targeted_messages_go_only_where_the_target_was_seen() -> None:
    router = Router()
    router.route("sensor", heartbeat(1, 158))
    router.route("gcs", heartbeat(255, 190))
    router.route("other", heartbeat(254, 190))
    to_sensor = wire(mavlink.MAVLink_command_long_message(1, 158, 512, 0, 0, 0, 0, 0, 0, 0, 0))
    assert router.route("gcs", to_sensor) == Route(False, ("sensor",))
    to_gcs = wire(mavlink.MAVLink_command_ack_message(400, 0, 0, 0, 255, 190), 1, 158)
    assert router.route("sensor", to_gcs) == Route(False, ("gcs",))
    nowhere = wire(mavlink.MAVLink_command_long_message(42, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0))
    assert router.route("gcs", nowhere) == Route(False, ())
    # target component 0 of our system: processed and also sent where our components are
    any_component = wire(mavlink.MAVLink_command_long_message(1, 0, 512, 0, 0, 0, 0, 0, 0, 0, 0))
    assert router.route("gcs", any_component) == Route(True, ("sensor",))
