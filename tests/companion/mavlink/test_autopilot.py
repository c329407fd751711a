"""Telling an autopilot's heartbeat from the others, and both autopilots' mode tables."""

from __future__ import annotations

from typing import Any

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.errors import UnsupportedMode
from companion.mavlink.autopilot import (
    ARDUCOPTER_MODES,
    PX4_MODES,
    Autopilot,
    AutopilotInfo,
    decode_mode,
    encode_mode,
    identify_autopilot,
)


def px4_custom_mode(main: int, sub: int = 0) -> int:
    return (main << 16) | (sub << 24)


def test_px4_and_ardupilot_autopilots_are_identified(make_source: Any) -> None:
    px4 = make_source(1, 1).heartbeat(mavlink.MAV_AUTOPILOT_PX4)
    ardupilot = make_source(3, 1).heartbeat(
        mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, vehicle_type=mavlink.MAV_TYPE_HEXAROTOR
    )
    assert identify_autopilot(px4) == AutopilotInfo(1, 1, Autopilot.PX4, 2)
    info = identify_autopilot(ardupilot)
    assert info == AutopilotInfo(3, 1, Autopilot.ARDUPILOT, mavlink.MAV_TYPE_HEXAROTOR)
    assert info is not None and info.target == (3, 1)


@pytest.mark.parametrize(
    ("autopilot", "vehicle_type"),
    [
        (mavlink.MAV_AUTOPILOT_INVALID, mavlink.MAV_TYPE_GCS),  # QGroundControl
        (mavlink.MAV_AUTOPILOT_INVALID, mavlink.MAV_TYPE_ONBOARD_CONTROLLER),  # a companion
        (mavlink.MAV_AUTOPILOT_INVALID, mavlink.MAV_TYPE_QUADROTOR),
        (mavlink.MAV_AUTOPILOT_PX4, mavlink.MAV_TYPE_GIMBAL),
        (mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, mavlink.MAV_TYPE_CAMERA),
        (mavlink.MAV_AUTOPILOT_GENERIC, mavlink.MAV_TYPE_GCS),
    ],
)
def test_other_components_are_not_autopilots(
    make_source: Any, autopilot: int, vehicle_type: int
) -> None:
    hb = make_source(1, 154).heartbeat(autopilot, vehicle_type=vehicle_type)
    assert identify_autopilot(hb) is None


def test_a_generic_autopilot_is_found_as_other(make_source: Any) -> None:
    hb = make_source(1, 1).heartbeat(mavlink.MAV_AUTOPILOT_GENERIC)
    info = identify_autopilot(hb)
    assert info is not None and info.autopilot is Autopilot.OTHER


def test_identify_needs_a_heartbeat(make_source: Any) -> None:
    src = make_source(1, 1)
    assert identify_autopilot(src(src.mav.ping_encode(0, 0, 0, 0))) is None


@pytest.mark.parametrize(
    ("main", "sub", "name"),
    [
        (1, 0, "MANUAL"),
        (2, 0, "ALTCTL"),
        (3, 0, "POSCTL"),
        (4, 2, "AUTO.TAKEOFF"),
        (4, 3, "AUTO.LOITER"),
        (4, 4, "AUTO.MISSION"),
        (4, 5, "AUTO.RTL"),
        (4, 6, "AUTO.LAND"),
        (6, 0, "OFFBOARD"),
        (7, 0, "STABILIZED"),
    ],
)
def test_px4_modes(main: int, sub: int, name: str) -> None:
    assert decode_mode(Autopilot.PX4, px4_custom_mode(main, sub)) == name
    assert encode_mode(Autopilot.PX4, name) == (1, main, sub)


def test_px4_low_bits_are_ignored_and_unknowns_are_named() -> None:
    assert decode_mode(Autopilot.PX4, px4_custom_mode(6) | 0xFFFF) == "OFFBOARD"
    assert decode_mode(Autopilot.PX4, px4_custom_mode(4, 0)) == "UNKNOWN(main=4,sub=0)"
    assert decode_mode(Autopilot.PX4, px4_custom_mode(4, 77)) == "UNKNOWN(main=4,sub=77)"
    assert decode_mode(Autopilot.PX4, px4_custom_mode(42)) == "UNKNOWN(main=42,sub=0)"


def test_px4_hold_is_auto_loiter() -> None:
    assert encode_mode(Autopilot.PX4, "HOLD") == encode_mode(Autopilot.PX4, "AUTO.LOITER")
    assert encode_mode(Autopilot.PX4, "offboard") == (1, 6, 0)  # case does not matter


@pytest.mark.parametrize(
    ("number", "name"),
    [
        (0, "STABILIZE"),
        (2, "ALT_HOLD"),
        (3, "AUTO"),
        (4, "GUIDED"),
        (5, "LOITER"),
        (6, "RTL"),
        (9, "LAND"),
        (16, "POSHOLD"),
        (17, "BRAKE"),
    ],
)
def test_arducopter_modes(number: int, name: str) -> None:
    assert decode_mode(Autopilot.ARDUPILOT, number) == name
    assert encode_mode(Autopilot.ARDUPILOT, name) == (1, number, 0)


def test_tables_round_trip() -> None:
    for name in PX4_MODES:
        _, main, sub = encode_mode(Autopilot.PX4, name)
        assert decode_mode(Autopilot.PX4, px4_custom_mode(main, sub)) == name
    for name in ARDUCOPTER_MODES:
        assert decode_mode(Autopilot.ARDUPILOT, encode_mode(Autopilot.ARDUPILOT, name)[1]) == name
    assert decode_mode(Autopilot.ARDUPILOT, 8) == "UNKNOWN(8)"
    assert decode_mode(Autopilot.OTHER, 3) == "UNKNOWN(3)"


@pytest.mark.parametrize(
    ("autopilot", "name"),
    [(Autopilot.PX4, "GUIDED"), (Autopilot.ARDUPILOT, "OFFBOARD"), (Autopilot.OTHER, "AUTO")],
)
def test_unsupported_modes_are_refused(autopilot: Autopilot, name: str) -> None:
    with pytest.raises(UnsupportedMode) as info:
        encode_mode(autopilot, name)
    assert info.value.mode == name and info.value.autopilot == autopilot.name
    assert isinstance(info.value, ValueError)
