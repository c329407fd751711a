"""The position estimate's GNSS error: what the fake reports, and where its sensor reads."""

from __future__ import annotations

import math

import numpy as np
from fakekit import Gcs, make_vehicle
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from fakeautopilot.gnss import PositionError
from fakeautopilot.modes import Flavour


def test_the_error_is_a_slow_offset_of_the_configured_size():
    # sampled at 1 Hz for 3 h: per axis, the standard deviation is sigma, and a
    # second moves it by sigma sqrt(2 (1 - exp(-1 / 60))), about 0.07 m at 0.5 m
    error = PositionError(0.5, 60.0, seed=4)
    e = np.array([error.at(float(t)) for t in range(10_800)])
    assert np.allclose(e.std(axis=0), 0.5, rtol=0.15)
    step = np.abs(e[1:] - e[:-1]).mean()
    assert 0.05 < step < 0.1
    assert error.at(10_799.0) == tuple(e[-1])  # asking again does not move it


def test_gps_raw_int_reports_the_accuracy_in_h_acc_and_an_rtk_fix_when_that_good():
    rtk = Gcs(make_vehicle(Flavour.PX4))  # the default: 1 cm
    rtk.run(2.0)
    fix = rtk.last("GPS_RAW_INT")
    assert fix.h_acc == 10 and fix.fix_type == mavlink.GPS_FIX_TYPE_RTK_FIXED
    plain = Gcs(make_vehicle(Flavour.ARDUPILOT, gps_accuracy_m=0.8))
    plain.run(2.0)
    fix = plain.last("GPS_RAW_INT")
    assert fix.h_acc == 800 and fix.fix_type == mavlink.GPS_FIX_TYPE_3D_FIX


def test_the_vehicle_is_where_its_estimate_says_less_the_error():
    vehicle = make_vehicle(Flavour.PX4, gps_accuracy_m=0.5, gps_error_seed=3)
    x, y = vehicle.mission_xy_m()
    east, north = vehicle.position_error.at(7.0)
    assert vehicle.true_xy_m(7.0) == (x - east, y - north)
    assert math.hypot(east, north) > 0.0
    exact = make_vehicle(Flavour.PX4, gps_accuracy_m=0.0)
    assert exact.true_xy_m(7.0) == exact.mission_xy_m()
