"""The ``sim.vehicle`` section: the simulated copter's limits, battery and start-up.

Every key has a default sized for the paper's scenes (a few metres across), so
an empty section flies. Units are in the key names; all values are SI.

>>> cfg = VehicleConfig()
>>> cfg.home_m, cfg.max_speed_horizontal_m_s
((0.0, 0.0), 1.5)
>>> from pydantic import ValidationError
>>> try:
...     VehicleConfig.model_validate({"max_speed_horizontal_m_s": -1})
... except ValidationError as exc:
...     print(exc.errors()[0]["loc"])
('max_speed_horizontal_m_s',)
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

__all__ = ["VehicleConfig"]

Positive = Annotated[float, Field(gt=0)]
NonNegative = Annotated[float, Field(ge=0)]
Fraction = Annotated[float, Field(ge=0, le=1)]


class VehicleConfig(BaseModel):
    """The simulated quadrotor (``sim.vehicle``).

    Attributes
    ----------
    home_m
        Where the vehicle boots, in the mission's local frame (x east, y north)
        [m]; the default is the mission's ``origin``. The autopilot's local NED
        origin (EKF origin) is this point, as on a real vehicle.
    max_speed_horizontal_m_s, max_speed_up_m_s, max_speed_down_m_s
        Speed limits [m/s] (PX4 ``MPC_XY_VEL_MAX``, ``MPC_Z_VEL_MAX_UP/DN``;
        ArduPilot ``WPNAV_SPEED``, ``WPNAV_SPEED_UP/DN``).
    max_accel_horizontal_m_s2, max_accel_vertical_m_s2
        Acceleration limits [m/s^2].
    takeoff_alt_m
        Default take-off height above home [m] (``MIS_TAKEOFF_ALT``).
    land_speed_m_s
        Descent speed when landing [m/s].
    return_alt_m
        Height above home to climb to before returning [m].
    battery_capacity_mah, battery_full_v, battery_empty_v
        The battery pack.
    current_idle_a, current_armed_a, current_flying_a
        Current draw disarmed, armed on the ground, and in the air [A].
    battery_failsafe_fraction, battery_critical_fraction
        Remaining charge at which the vehicle returns, and lands [0..1].
    estimator_warmup_s
        Sim seconds after boot before GPS and EKF are healthy and the vehicle
        is armable (SITL's GPS/EKF settling).
    disarm_unflown_s
        An armed vehicle that has not taken off disarms itself after this
        [s] (PX4 ``COM_DISARM_PRFLT``, ArduPilot ``DISARM_DELAY``).
    disarm_landed_s
        Delay between touchdown and disarm [s] (PX4 ``COM_DISARM_LAND``).
    offboard_stream_min_s
        PX4: setpoints must have streamed this long before OFFBOARD is accepted
        (0: one setpoint within ``COM_OF_LOSS_T`` is enough, as PX4 v1.17 SIH
        accepts MAVSDK's ``set_position_ned`` then at once ``offboard.start()``).
    offboard_loss_timeout_s
        PX4 ``COM_OF_LOSS_T``: setpoint gap that triggers the offboard failsafe.
    offboard_loss_action
        PX4 ``COM_OBL_RC_ACT`` after the hold of ``failsafe_hold_s``.
    failsafe_hold_s
        PX4 ``COM_FAIL_ACT_T``: hold before the failsafe action [s].
    guided_timeout_s
        ArduPilot ``GUID_TIMEOUT``: a velocity target older than this stops
        the vehicle [s].
    reboot_silence_s
        How long a rebooting autopilot sends nothing [s].
    physics_step_s
        Integration step of the point-mass dynamics [s].
    gps_accuracy_m, gps_error_correlation_s, gps_error_seed
        The position estimate's horizontal error: standard deviation [m] per
        axis (reported as GPS_RAW_INT ``h_acc``; 0.01 m is RTK-fixed class, a
        plain GNSS receiver is 0.5-2 m), correlation time [s] and seed
        (``fakeautopilot.gnss``). The vehicle flies its estimate; the
        radiation sensor reads where it truly is.
    """

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    home_m: tuple[float, float] = (0.0, 0.0)
    max_speed_horizontal_m_s: Positive = 1.5
    max_speed_up_m_s: Positive = 1.0
    max_speed_down_m_s: Positive = 0.8
    max_accel_horizontal_m_s2: Positive = 2.0
    max_accel_vertical_m_s2: Positive = 2.0
    takeoff_alt_m: Positive = 2.5
    land_speed_m_s: Positive = 0.7
    return_alt_m: Positive = 3.0
    battery_capacity_mah: Positive = 5000.0
    battery_full_v: Positive = 16.8
    battery_empty_v: Positive = 13.2
    current_idle_a: NonNegative = 0.3
    current_armed_a: NonNegative = 2.0
    current_flying_a: NonNegative = 15.0
    battery_failsafe_fraction: Fraction = 0.15
    battery_critical_fraction: Fraction = 0.05
    estimator_warmup_s: NonNegative = 3.0
    disarm_unflown_s: Positive = 10.0
    disarm_landed_s: NonNegative = 2.0
    offboard_stream_min_s: NonNegative = 0.0
    offboard_loss_timeout_s: Positive = 1.0
    offboard_loss_action: Literal["land", "return", "hold"] = "land"
    failsafe_hold_s: NonNegative = 5.0
    guided_timeout_s: Positive = 3.0
    reboot_silence_s: NonNegative = 2.0
    physics_step_s: Annotated[float, Field(gt=0, le=0.1)] = 0.02
    gps_accuracy_m: NonNegative = 0.01
    gps_error_correlation_s: Positive = 60.0
    gps_error_seed: int = 0
    # PX4 MAV_SIGN_CFG: 0 no signing, 1 signing on every link but USB, 2 on every link
    # (with a key from fakeautopilot --signing-key; the fake has no USB link)
    sign_cfg: int = Field(default=0, ge=0, le=2)

    @model_validator(mode="after")
    def _consistent(self) -> VehicleConfig:
        if not self.battery_empty_v < self.battery_full_v:
            raise ValueError("battery_empty_v must be below battery_full_v")
        if not self.battery_critical_fraction <= self.battery_failsafe_fraction:
            raise ValueError("battery_critical_fraction must not exceed battery_failsafe_fraction")
        return self
