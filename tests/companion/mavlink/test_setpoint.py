"""Position setpoints: type_mask, frame, units, and what arrives at the vehicle."""

from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.mavlink.codec import Codec
from companion.mavlink.setpoint import (
    POSITION_ONLY_TYPE_MASK,
    POSITION_YAW_TYPE_MASK,
    global_position_target,
    local_position_target,
)

M = mavlink


def ignored(mask: int) -> set[str]:
    names = M.enums["POSITION_TARGET_TYPEMASK"]
    return {
        names[bit].name.removeprefix("POSITION_TARGET_TYPEMASK_")
        for bit in names
        if bit & (bit - 1) == 0 and mask & bit  # single bits, not ENUM_END
    }


def test_masks_ignore_everything_but_position_and_maybe_yaw() -> None:
    everything_but_position = {
        "VX_IGNORE",
        "VY_IGNORE",
        "VZ_IGNORE",
        "AX_IGNORE",
        "AY_IGNORE",
        "AZ_IGNORE",
        "YAW_RATE_IGNORE",
    }
    assert ignored(POSITION_YAW_TYPE_MASK) == everything_but_position
    assert ignored(POSITION_ONLY_TYPE_MASK) == everything_but_position | {"YAW_IGNORE"}
    assert (POSITION_ONLY_TYPE_MASK, POSITION_YAW_TYPE_MASK) == (3576, 2552)


def test_global_target_arrives_as_sent() -> None:
    companion, vehicle = Codec(), Codec(1, 1)
    msg = global_position_target(
        -33.8688197, 151.2092955, 25.5, target=(1, 1), time_boot_ms=2**32 + 5, yaw_rad=1.25
    )
    [got] = vehicle.receive_data(companion.encode(msg))
    assert got.get_type() == "SET_POSITION_TARGET_GLOBAL_INT"
    assert (got.target_system, got.target_component) == (1, 1)
    assert got.coordinate_frame == M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    assert (got.lat_int, got.lon_int) == (-338688197, 1512092955)
    assert got.alt == 25.5
    assert got.yaw == pytest.approx(1.25)
    assert got.type_mask == POSITION_YAW_TYPE_MASK
    assert got.time_boot_ms == 5


def test_local_target_arrives_as_sent() -> None:
    msg = local_position_target(12.0, -3.5, -30.0, target=(1, 1), time_boot_ms=1000)
    [got] = Codec(1, 1).receive_data(Codec().encode(msg))
    assert got.get_type() == "SET_POSITION_TARGET_LOCAL_NED"
    assert got.coordinate_frame == M.MAV_FRAME_LOCAL_NED
    assert (got.x, got.y, got.z) == (12.0, -3.5, -30.0)
    assert got.type_mask == POSITION_ONLY_TYPE_MASK


def test_a_velocity_is_sent_as_the_feed_forward_and_unmasked() -> None:
    companion, vehicle = Codec(), Codec(1, 1)
    for msg in (
        global_position_target(
            45.0, 7.0, 5.0, target=(1, 1), time_boot_ms=0, velocity_ned_m_s=(0.6, -0.8, 0.0)
        ),
        local_position_target(
            1.0, 2.0, -5.0, target=(1, 1), time_boot_ms=0, velocity_ned_m_s=(0.6, -0.8, 0.0)
        ),
    ):
        [got] = vehicle.receive_data(companion.encode(msg))
        assert ignored(got.type_mask) == {
            "AX_IGNORE", "AY_IGNORE", "AZ_IGNORE", "YAW_IGNORE", "YAW_RATE_IGNORE"
        }  # fmt: skip
        assert (got.vx, got.vy, got.vz) == pytest.approx((0.6, -0.8, 0.0))


def test_a_velocity_that_is_not_finite_is_refused() -> None:
    with pytest.raises(ValueError, match="ve must be finite"):
        local_position_target(
            1.0, 2.0, -5.0, target=(1, 1), time_boot_ms=0, velocity_ned_m_s=(0.0, math.nan, 0.0)
        )


@pytest.mark.parametrize(
    ("lat", "lon", "alt"),
    [(91.0, 0.0, 10.0), (0.0, -181.0, 10.0), (math.nan, 0.0, 10.0), (0.0, 0.0, math.inf)],
)
def test_bad_global_targets_are_refused(lat: float, lon: float, alt: float) -> None:
    with pytest.raises(ValueError):
        global_position_target(lat, lon, alt, target=(1, 1), time_boot_ms=0)


def test_bad_local_targets_are_refused() -> None:
    with pytest.raises(ValueError, match="down_m must be finite"):
        local_position_target(0.0, 0.0, math.nan, target=(1, 1), time_boot_ms=0)
    with pytest.raises(ValueError, match="yaw_rad must be finite"):
        local_position_target(0.0, 0.0, -5.0, target=(1, 1), time_boot_ms=0, yaw_rad=math.inf)
