"""The parameter protocol and each flavour's table."""

from __future__ import annotations

import math
import struct

from fakekit import Gcs, make_vehicle, position_target_local
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.config import VehicleConfig
from fakeautopilot.modes import Flavour, FlightMode
from fakeautopilot.params import ParamTable


def _names(out: list) -> list[str]:
    return [o.message.param_id for o in out if o.message.get_type() == "PARAM_VALUE"]


def test_request_list_sends_every_param_with_index_and_count() -> None:
    for flavour in Flavour:
        gcs = Gcs(make_vehicle(flavour))
        out = gcs.send(mavlink.MAVLink_param_request_list_message(1, 1))
        values = gcs.messages("PARAM_VALUE", out)
        count = len(ParamTable(flavour, VehicleConfig()))
        assert len(values) == count >= 8
        assert [v.param_index for v in values] == list(range(count))
        assert {v.param_count for v in values} == {count}


def test_request_read_by_name_and_by_index() -> None:
    gcs = Gcs(make_vehicle(Flavour.PX4))
    out = gcs.send(mavlink.MAVLink_param_request_read_message(1, 1, b"COM_OF_LOSS_T", -1))
    assert _names(out) == ["COM_OF_LOSS_T"]
    assert gcs.messages("PARAM_VALUE", out)[0].param_value == 1.0
    out = gcs.send(mavlink.MAVLink_param_request_read_message(1, 1, b"", 0))
    assert _names(out) == [ParamTable(Flavour.PX4, VehicleConfig()).names[0]]
    assert gcs.send(mavlink.MAVLink_param_request_read_message(1, 1, b"NO_SUCH", -1)) == []


def test_px4_int_params_are_bytewise_ardupilot_cast() -> None:
    px4 = Gcs(make_vehicle(Flavour.PX4))
    value = px4.messages(
        "PARAM_VALUE",
        px4.send(mavlink.MAVLink_param_request_read_message(1, 1, b"COM_OBL_RC_ACT", -1)),
    )[0]
    assert value.param_type == mavlink.MAV_PARAM_TYPE_INT32
    assert struct.unpack("<i", struct.pack("<f", value.param_value))[0] == 4
    # set Return (3) bytewise
    wire_value = struct.unpack("<f", struct.pack("<i", 3))[0]
    out = px4.send(
        mavlink.MAVLink_param_set_message(
            1, 1, b"COM_OBL_RC_ACT", wire_value, mavlink.MAV_PARAM_TYPE_INT32
        )
    )
    assert px4.vehicle.params.get("COM_OBL_RC_ACT") == 3
    assert out[0].link is None  # PARAM_VALUE echoed on every link
    ap = Gcs(make_vehicle(Flavour.ARDUPILOT))
    ap.send(
        mavlink.MAVLink_param_set_message(1, 1, b"RTL_ALT", 800.0, mavlink.MAV_PARAM_TYPE_INT32)
    )
    assert ap.vehicle.params.get("RTL_ALT") == 800
    assert ap.vehicle.params.si("return_alt_m") == 8.0


def test_unknown_param_set_is_ignored_and_values_are_clamped() -> None:
    gcs = Gcs(make_vehicle(Flavour.PX4))
    assert gcs.send(mavlink.MAVLink_param_set_message(1, 1, b"NOPE", 1.0, 9)) == []
    gcs.send(mavlink.MAVLink_param_set_message(1, 1, b"MPC_XY_VEL_MAX", 500.0, 9))
    assert gcs.vehicle.params.get("MPC_XY_VEL_MAX") == 20.0


def test_speed_param_limits_the_flight() -> None:
    from fakekit import flying

    gcs = flying(Flavour.PX4)
    gcs.send(mavlink.MAVLink_param_set_message(1, 1, b"MPC_XY_VEL_MAX", 0.5, 9))
    setpoint = position_target_local(5.0, 0.0, -2.5)
    gcs.run_streaming(1.2, setpoint)
    assert gcs.set_mode_px4(6) == mavlink.MAV_RESULT_ACCEPTED
    peak = 0.0
    for _ in range(60):
        gcs.run_streaming(0.1, setpoint)
        peak = max(peak, math.hypot(*gcs.vehicle.kinematics.velocity_ned_m_s[:2]))
    assert 0.45 < peak <= 0.5 + 1e-6
    assert gcs.vehicle.mode is FlightMode.OFFBOARD
