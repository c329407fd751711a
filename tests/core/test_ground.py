"""The ground's field from the air (`companion.tracking.ground`, issue 33).

The companion's kernel is held against the simulator's detector
(`fakeautopilot.detector.AerialDetector`, another code) on the same ground;
the ground model is held to a case with a known answer: a round hotspot on a
flat background, read on lines over the whole box (the readings a lawnmower
takes), whose ground line it must find nearer than the isoline the detector
sees, inside a band that holds it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from companion.config.dose import CS137_AIR_ATTENUATION_PER_M, DetectorCalibration
from companion.evaluation import hausdorff_m
from companion.simulation import band_coverage
from companion.tracking.ground import DetectorKernel, GroundEstimate, fit_ground
from fakeautopilot.detector import AerialDetector, DoseComponent, GroundMap

CAL = DetectorCalibration(1400.0, 20.0, CS137_AIR_ATTENUATION_PER_M)
HEIGHT_M = 30.0
KERNEL = DetectorKernel(1400.0, 20.0, CS137_AIR_ATTENUATION_PER_M, HEIGHT_M)
GROUND = GroundMap(  # wider than the footprint: where the two detectors' codes differ most
    uniform_uSv_h=0.06, components=[DoseComponent(1.2, np.zeros(2), np.diag([60.0**2] * 2))]
)
HOTSPOT = GroundMap(  # the ground line 100 m round, the detector's isoline 16 m outside it
    uniform_uSv_h=0.06, components=[DoseComponent(2.0, np.zeros(2), np.diag([45.0**2] * 2))]
)
THRESHOLD = 0.23  # [uSv/h at 1 m]
# the ground line: 0.06 + 2 exp(-r^2 / 2 45^2) = 0.23
GROUND_R_M = 45.0 * math.sqrt(2.0 * math.log(2.0 / (THRESHOLD - 0.06)))


def _circle(r_m: float, n: int = 360) -> np.ndarray:
    a = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    ring = np.c_[r_m * np.cos(a), r_m * np.sin(a)]
    return np.vstack([ring, ring[:1]])


def test_the_companions_kernel_reads_the_ground_as_the_simulator_does() -> None:
    """Two codes, one answer: a grid sum against the fake's Gauss-Legendre in E1.

    Within 3 %: the fake takes the last 2 % of the kernel's weight (hundreds of metres
    out) at the map's value under the detector, which over a peak reads it up to 2.8 %
    high; the companion's sum takes the map where it is. Over a uniform plane, where the
    two agree by construction, within 0.5 %.
    """
    detector = AerialDetector(GROUND, CAL)
    points = np.array([[0.0, 0.0], [118.0, 0.0], [0.0, -120.0], [300.0, 300.0]])
    mine = KERNEL.expected_cps(GROUND.dose, points, cell_m=2.0)
    theirs = detector.expected_cps(points, HEIGHT_M)
    assert np.allclose(mine, theirs, rtol=0.03), (mine, theirs)
    flat = GroundMap(uniform_uSv_h=0.2)
    plane = KERNEL.expected_cps(flat.dose, points[:1], cell_m=2.0)
    assert plane[0] == pytest.approx(
        AerialDetector(flat, CAL).expected_cps(points[:1], HEIGHT_M)[0], rel=0.005
    )
    assert plane[0] == pytest.approx(20.0 + 0.2 * KERNEL.plane_cps_per_uSv_h, rel=0.005)


def test_readings_over_the_box_put_the_ground_line_nearer_than_the_one_the_detector_sees() -> None:
    detector = AerialDetector(HOTSPOT, CAL)
    axis = np.arange(-250.0, 251.0, 20.0)
    xx, yy = np.meshgrid(axis, axis)
    grid = np.c_[xx.ravel(), yy.ravel()]
    rng = np.random.default_rng(33)
    readings = rng.poisson(detector.expected_cps(grid, HEIGHT_M)).astype(np.float64)  # 1 s each
    model = fit_ground(KERNEL, grid, readings, 1.0, scale_m=50.0)
    truth = _circle(GROUND_R_M)
    # the detector's isoline at the threshold's reading over a plane: what a follower flies
    beta = 20.0 + THRESHOLD * KERNEL.plane_cps_per_uSv_h
    radii = np.linspace(1.0, 250.0, 500)
    seen = detector.expected_cps(np.c_[radii, np.zeros_like(radii)], HEIGHT_M)
    visible_r = float(np.interp(-beta, -seen, radii))
    footprint_only = abs(visible_r - GROUND_R_M)
    assert footprint_only > 12.0, footprint_only  # the footprint moves the line that far
    estimate = GroundEstimate.of(model, THRESHOLD, _circle(visible_r), margin_m=150.0, cell_m=5.0)
    assert estimate is not None and estimate.inner_m is not None and estimate.outer_m is not None
    assert hausdorff_m(estimate.ring_m, truth) <= 0.6 * footprint_only
    assert band_coverage(truth, estimate.inner_m, estimate.outer_m) >= 0.9
