"""Each fault: the seeded plan alone, then its effect on the vehicle."""

from __future__ import annotations

import math

import pytest
from fakekit import Gcs, StubField, flying, make_vehicle, position_target_local
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.config import FaultsConfig, SensorConfig
from fakeautopilot.faults import FaultPlan
from fakeautopilot.modes import Flavour, FlightMode
from fakeautopilot.sensor import RadiationSensor


def plan(**cfg) -> FaultPlan:
    return FaultPlan(FaultsConfig.model_validate(cfg))


def test_same_seed_same_faults_and_streams_are_independent() -> None:
    cfg = {"seed": 3, "link": {"loss_up_probability": 0.3, "loss_down_probability": 0.3}}
    a, b = plan(**cfg), plan(**cfg)
    ups_a = [a.uplink(0.01 * k) for k in range(200)]
    assert ups_a == [b.uplink(0.01 * k) for k in range(200)]
    c = plan(**cfg)
    for k in range(50):
        c.downlink(0.01 * k)  # drawing downlink decisions does not shift uplink ones
    assert [c.uplink(0.01 * k) for k in range(200)] == ups_a


@pytest.mark.parametrize("direction", ["up", "down"])
def test_loss_per_direction(direction: str) -> None:
    p = plan(link={f"loss_{direction}_probability": 0.25})
    lossy = p.uplink if direction == "up" else p.downlink
    clean = p.downlink if direction == "up" else p.uplink
    lost = sum(1 for k in range(4000) if lossy(k * 0.001) == ())
    assert 850 < lost < 1150
    assert all(clean(k * 0.001) == (0.0,) for k in range(500))
    records = p.drain()
    assert {r.kind for r in records} == {f"loss_{direction}"} and len(records) == lost
    assert records[0].t_s >= 0.0


def test_duplication_reordering_latency_and_jitter() -> None:
    p = plan(link={"duplicate_probability": 1.0})
    assert p.downlink(1.0) == (0.0, 0.0)
    p = plan(link={"reorder_probability": 1.0, "reorder_delay_s": 0.2, "latency_s": 0.05})
    assert p.uplink(1.0) == pytest.approx((0.25,))
    p = plan(link={"latency_s": 0.1, "jitter_s": 0.05})
    delays = [p.downlink(0.0)[0] for _ in range(200)]
    assert min(delays) >= 0.1 and max(delays) <= 0.15 and len(set(delays)) > 100


def test_blackout_drops_both_directions_in_its_window_only() -> None:
    p = plan(link={"blackouts": [{"start_s": 5.0, "duration_s": 2.0}]})
    assert p.uplink(4.99) == (0.0,) and p.downlink(4.99) == (0.0,)
    assert p.uplink(5.0) == () and p.downlink(6.9) == ()
    assert p.uplink(7.0) == (0.0,)
    assert [r.kind for r in p.drain()] == ["blackout_up", "blackout_down"]


def test_sensor_dropouts_and_each_kind_of_garbage() -> None:
    p = plan(sensor={"dropouts": [{"start_s": 1.0, "duration_s": 1.0}]})
    assert p.sensor_reading(10.0, 1.5) is None and p.sensor_reading(10.0, 2.5) == 10.0
    for kind in ("nan", "negative", "spike"):
        p = plan(sensor={"garbage_probability": 1.0, "garbage_kinds": [kind], "spike_factor": 10})
        value = p.sensor_reading(20.0, 0.0)
        assert value is not None
        if kind == "nan":
            assert math.isnan(value)
        elif kind == "negative":
            assert value < 0
        else:
            assert value == 210.0
        assert p.drain()[0].kind == "sensor_garbage"
    p = plan(sensor={"dropout_probability": 0.5})
    dropped = sum(p.sensor_reading(1.0, 0.0) is None for _ in range(1000))
    assert 420 < dropped < 580


def test_sensor_applies_its_faults_to_published_readings() -> None:
    faults = plan(sensor={"dropouts": [{"start_s": 1.0, "duration_s": 1.0}]})
    sensor = RadiationSensor(SensorConfig(rate_hz=10.0), StubField(), faults)
    published = []
    for k in range(30):
        t = 0.1 * k
        published += [
            m for m in sensor.tick(t, (0.0, 0.0), 0) if m.get_type() == "NAMED_VALUE_FLOAT"
        ]
    assert 19 <= len(published) <= 21  # 1 s of 3 s dropped


def test_first_arm_attempt_is_denied() -> None:
    gcs = Gcs(
        make_vehicle(Flavour.PX4, faults={"deny_commands": [{"command": "COMPONENT_ARM_DISARM"}]})
    )
    gcs.run(1.2)
    assert gcs.arm() == mavlink.MAV_RESULT_TEMPORARILY_REJECTED
    assert not gcs.vehicle.armed
    assert gcs.arm() == mavlink.MAV_RESULT_ACCEPTED
    assert [r.kind for r in gcs.vehicle.faults.drain()] == ["command_denied"]


def test_unknown_command_name_is_a_config_error() -> None:
    with pytest.raises(ValueError, match="unknown MAVLink command"):
        FaultsConfig.model_validate({"deny_commands": [{"command": "FLY_TO_MOON"}]})


@pytest.mark.parametrize("flavour", list(Flavour))
def test_gps_loss_drops_health_freezes_position_and_lands(flavour: Flavour) -> None:
    gcs = flying(flavour, faults={"gps_loss": [{"start_s": 20.0, "duration_s": 10.0}]})
    if flavour is Flavour.ARDUPILOT:
        gcs.send(position_target_local(3.0, 0.0, -2.5))
    else:
        gcs.run_streaming(1.2, position_target_local(3.0, 0.0, -2.5))
        assert gcs.set_mode_px4(6) == 0
        for _ in range(5):
            gcs.run_streaming(1.0, position_target_local(3.0, 0.0, -2.5))
    gcs.run(20.0 - gcs.t - 0.5)
    gcs.run(1.5)
    assert gcs.vehicle.mode is FlightMode.LAND
    status = gcs.last("SYS_STATUS")
    assert not status.onboard_control_sensors_health & mavlink.MAV_SYS_STATUS_SENSOR_GPS
    assert not status.onboard_control_sensors_health & mavlink.MAV_SYS_STATUS_PREARM_CHECK
    frozen = gcs.last("GLOBAL_POSITION_INT")
    gcs.run(3.0)
    later = gcs.last("GLOBAL_POSITION_INT")
    assert (later.lat, later.lon, later.alt) == (frozen.lat, frozen.lon, frozen.alt)
    assert gcs.last("GPS_RAW_INT").fix_type < mavlink.GPS_FIX_TYPE_2D_FIX
    gcs.run(10.0)
    assert gcs.last("GLOBAL_POSITION_INT").alt != frozen.alt  # fix back: it landed meanwhile
    assert gcs.last("SYS_STATUS").onboard_control_sensors_health & mavlink.MAV_SYS_STATUS_SENSOR_GPS
    kinds = [r.kind for r in gcs.vehicle.faults.drain()]
    assert kinds == ["gps_lost", "gps_restored"]


def test_battery_drop_triggers_return_and_then_critical_lands() -> None:
    faults = {
        "battery_drops": [
            {"at_s": 15.0, "remaining_fraction": 0.12},
            {"at_s": 17.0, "remaining_fraction": 0.04},
        ]
    }
    gcs = flying(Flavour.ARDUPILOT, faults=faults)
    gcs.send(position_target_local(2.0, 0.0, -2.5))
    gcs.run(15.5 - gcs.t)
    assert gcs.vehicle.mode is FlightMode.RETURN
    assert gcs.last("SYS_STATUS").battery_remaining <= 12
    gcs.run(2.0)
    assert gcs.vehicle.mode is FlightMode.LAND
    assert "Battery critical: landing" in gcs.texts()
    assert gcs.last("HEARTBEAT").system_status == mavlink.MAV_STATE_CRITICAL


@pytest.mark.parametrize(
    ("flavour", "custom_mode"), [(Flavour.PX4, 3 << 16), (Flavour.ARDUPILOT, 5)]
)
def test_pilot_takeover_switches_away_from_offboard_or_guided(
    flavour: Flavour, custom_mode: int
) -> None:
    gcs = flying(flavour, faults={"pilot_takeovers": [{"at_s": 25.0}]})
    setpoint = position_target_local(1.0, 1.0, -2.5)
    if flavour is Flavour.PX4:
        gcs.run_streaming(1.2, setpoint)
        assert gcs.set_mode_px4(6) == 0
    while gcs.t < 26.5:
        gcs.run_streaming(0.5, setpoint)
    assert gcs.vehicle.mode is FlightMode.POSITION
    assert gcs.last("HEARTBEAT").custom_mode == custom_mode
    held = gcs.vehicle.kinematics.position_ned_m
    gcs.run_streaming(3.0, position_target_local(-2.0, -2.0, -2.5))  # setpoints no longer fly it
    assert math.dist(held, gcs.vehicle.kinematics.position_ned_m) < 0.1


def test_reboot_goes_silent_then_boots_disarmed_with_a_fresh_clock() -> None:
    gcs = Gcs(make_vehicle(Flavour.PX4, reboot_silence_s=2.0, faults={"reboots": [{"at_s": 5.0}]}))
    gcs.run(1.2)
    assert gcs.arm() == 0
    gcs.run(3.78)  # to t = 4.98
    assert gcs.last("ATTITUDE").time_boot_ms > 4800
    silent = gcs.run(1.98)  # t = 5.0 .. 6.96: the reboot at 5 s lasts 2 s
    assert silent == []
    assert gcs.send(mavlink.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)) == []
    out = gcs.run(1.0)
    assert gcs.messages("ATTITUDE", out)[0].time_boot_ms < 1000
    assert not gcs.vehicle.armed and gcs.vehicle.mode is FlightMode.HOLD
    assert [r.kind for r in gcs.vehicle.faults.drain()] == ["reboot"]


def test_reboot_command_only_when_disarmed() -> None:
    gcs = Gcs(make_vehicle(Flavour.ARDUPILOT))
    gcs.run(1.2)
    gcs.set_mode_ardupilot(4)
    assert gcs.arm() == 0
    assert gcs.command(mavlink.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1) == mavlink.MAV_RESULT_DENIED
    gcs.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0)
    assert gcs.command(mavlink.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1) == mavlink.MAV_RESULT_ACCEPTED
    assert gcs.vehicle.rebooting
