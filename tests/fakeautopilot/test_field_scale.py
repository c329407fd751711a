"""Fields at survey scale: raster maps, the aerial detector, ground truth under a cap."""

import logging
from pathlib import Path

import contourpy
import numpy as np
import pytest
from scipy.special import exp1

from companion.config import MissionFile, SensorConfig, SimMissionFile, load_sim_mission
from companion.config.dose import DetectorCalibration, count_rate_at_height
from fakeautopilot.detector import AerialDetector, DoseComponent, GroundMap
from fakeautopilot.field import AerialField, build_field
from fakeautopilot.raster import RasterMap
from fakeautopilot.sensor import RadiationSensor
from fakeautopilot.truth import FieldTooLargeError

ROOT = Path(__file__).resolve().parents[2]
EANR = ROOT / "missions" / "maps" / "eanr_tgdr_bohemia_10km.csv"
CAL = DetectorCalibration(cps_per_uSv_h=1400.0, background_cps=20.0)


def _mission(raster: dict, **sim) -> SimMissionFile:
    return SimMissionFile.model_validate(
        {
            "sensor": {"calibration": {}},
            "sim": {"field": {"raster": raster}, "detector": {"model": "aerial"}, **sim},
        }
    )


def _write_geotiff(path: Path, xs, ys, z, crs=None, shift=(0.0, 0.0)) -> None:
    import rasterio
    from affine import Affine

    step = float(xs[1] - xs[0])
    transform = Affine(
        step, 0.0, xs[0] - step / 2 + shift[0], 0.0, -step, ys[-1] + step / 2 + shift[1]
    )
    with rasterio.open(
        path, "w", driver="GTiff", height=len(ys), width=len(xs), count=1,
        dtype="float64", crs=crs, transform=transform,
    ) as dst:  # fmt: skip
        dst.write(z[::-1], 1)  # rows from the north


def test_a_raster_reads_the_same_from_csv_and_geotiff(tmp_path):
    csv = RasterMap.from_config(
        _mission({"path": str(EANR), "units": "nSv/h"}).sim.field.raster, None
    )
    tif = tmp_path / "eanr.tif"
    _write_geotiff(tif, csv.xs_m, csv.ys_m, csv.values)
    geo = RasterMap.from_config(
        _mission({"path": str(tif), "units": "nSv/h"}).sim.field.raster, None
    )
    rng = np.random.default_rng(3)
    pts = rng.uniform(0.0, 490_000.0, size=(500, 2))
    np.testing.assert_allclose(geo.value(pts), csv.value(pts), rtol=1e-12)


def test_a_geotiff_in_a_projected_crs_lands_round_the_origin(tmp_path):
    # the EANR values on 100 m cells in a transverse Mercator centred on the origin
    csv = _mission({"path": str(EANR), "units": "nSv/h", "scale": 0.01}).sim.field.raster
    local = RasterMap.from_config(csv, None)
    crs = "+proj=tmerc +lat_0=47.2064 +lon_0=11.5744 +k=1 +x_0=0 +y_0=0 +ellps=WGS84"
    tif = tmp_path / "eanr_tm.tif"
    _write_geotiff(tif, local.xs_m, local.ys_m, local.values, crs=crs)
    mission = SimMissionFile.model_validate(
        {
            "origin": {"lat_deg": 47.2064, "lon_deg": 11.5744},
            "sim": {"field": {"raster": {"path": str(tif), "units": "nSv/h"}}},
        }
    )
    geo = build_field(mission)
    pts = np.random.default_rng(4).uniform(300.0, 4600.0, size=(300, 2))
    # grid convergence over 5 km moves points by about a metre on 100 m cells
    np.testing.assert_allclose(geo.expected(pts), local.value(pts), rtol=0.01)


def test_bilinear_is_exact_on_a_linear_map_and_the_edge_holds_outside(caplog):
    xs, ys = np.array([0.0, 10.0, 30.0]), np.array([0.0, 5.0, 20.0])
    xx, yy = np.meshgrid(xs, ys)
    m = RasterMap(xs, ys, 2.0 + 0.5 * xx - 0.25 * yy, "uSv/h", source="linear")
    pts = np.random.default_rng(0).uniform([0.0, 0.0], [30.0, 20.0], size=(200, 2))
    np.testing.assert_allclose(m.value(pts), 2.0 + 0.5 * pts[:, 0] - 0.25 * pts[:, 1])
    with caplog.at_level(logging.WARNING, logger="fakeautopilot.raster"):
        assert float(m.value([40.0, 10.0])) == pytest.approx(2.0 + 15.0 - 2.5)
        m.value([-5.0, -5.0])
    assert [r.message for r in caplog.records if "past the map's edge" in r.message] != []
    assert len(caplog.records) == 1  # logged once
    assert m.covers((1.0, 29.0, 1.0, 19.0)) and not m.covers((1.0, 31.0, 1.0, 19.0))


@pytest.mark.parametrize("height_m", [1.0, 10.0, 30.0, 80.0])
def test_the_aerial_detector_reads_a_uniform_map_at_the_height_corrected_rate(height_m):
    dose = 0.23
    field = AerialField(AerialDetector(GroundMap(uniform_uSv_h=dose), CAL), height_m=height_m)
    mu = CAL.air_attenuation_per_m
    want = 1400.0 * dose * exp1(mu * height_m) / exp1(mu) + 20.0
    assert field.rate_cps([5.0, 5.0]) == pytest.approx(want, rel=1e-9)
    assert want == pytest.approx(count_rate_at_height(dose, height_m, CAL))
    rng = np.random.default_rng(1)
    readings = [field.reading([0.0, 0.0], rng, period_s=1.0) for _ in range(2000)]
    assert np.mean(readings) == pytest.approx(want, rel=0.02)
    assert np.var(readings) == pytest.approx(want, rel=0.15)  # Poisson: variance = mean


@pytest.mark.parametrize("height_m", [16.0, 28.35, 31.5, 55.0])
def test_a_reading_off_the_missions_altitude_is_corrected_to_it(height_m):
    # an autopilot holds its altitude to a metre or two (PX4 SIH: 28.35 m for 30 m); the
    # reading there is corrected to what the detector would read at 30 m, which beta is
    mission = MissionFile.model_validate(
        {
            "sensor": {"calibration": {}},
            "mission": {
                "start_m": [0.0, 0.0],
                "altitude_m": 30.0,
                "threshold": {"value": 0.23, "units": "uSv/h"},
            },
        }
    )
    ground = GroundMap(uniform_uSv_h=0.4)
    read = AerialField(AerialDetector(ground, CAL), height_m=height_m).rate_cps([0.0, 0.0])
    at_30 = AerialField(AerialDetector(ground, CAL), height_m=30.0).rate_cps([0.0, 0.0])
    assert mission.at_altitude(read, height_m) == pytest.approx(at_30, rel=1e-9)
    assert mission.at_altitude(read, None) == read  # no height known: as read
    assert mission.at_altitude(read, 70.0) == read  # over twice the altitude: as read
    counts = mission.model_copy(
        update={"mission": mission.mission.model_copy(update={"threshold": 95.0})}
    )
    assert counts.at_altitude(read, height_m) == read  # a threshold in counts: no kernel


def _fwhm_m(xs, z) -> float:
    above = xs[z - z.min() >= 0.5 * (z.max() - z.min())]
    return float(above.max() - above.min())


def test_a_point_source_footprint_widens_with_height():
    source = DoseComponent(5.0, np.zeros(2), np.diag([0.25, 0.25]))  # 0.5 m wide
    det = AerialDetector(GroundMap(components=[source]), CAL)
    xs = np.linspace(-300.0, 300.0, 1201)
    widths = [_fwhm_m(xs, det.expected_cps(np.stack([xs, 0 * xs], -1), h)) for h in (10, 30, 60)]
    assert widths[0] < widths[1] < widths[2]
    assert 20.0 < widths[1] < 80.0  # at 30 m the detector sees a disc tens of metres wide
    assert widths[2] / widths[0] > 4.0


def test_the_reading_grid_by_fft_matches_the_point_quadrature():
    ground = GroundMap(
        uniform_uSv_h=0.05,
        components=[
            DoseComponent(0.5, np.array([0.0, 0.0]), np.array([[900.0, 300.0], [300.0, 400.0]])),
            DoseComponent(1.0, np.array([40.0, 0.0]), np.diag([1.0, 1.0])),
        ],
    )
    det = AerialDetector(ground, CAL)
    xs = np.arange(-100.0, 100.1, 2.5)
    grid = det.blurred_grid(xs, xs, 30.0)
    pts = np.stack(np.meshgrid(xs, xs), axis=-1)[::8, ::8]
    np.testing.assert_allclose(grid[::8, ::8], det.expected_cps(pts, 30.0), rtol=1e-3)


def test_the_ground_isoline_of_a_raster_is_contourpys():
    mission = _mission({"path": str(EANR), "units": "nSv/h", "scale": 0.01})
    field = build_field(mission, altitude_m=30.0)
    assert isinstance(field, AerialField)
    raster = field.ground.raster
    start = (2850.0, 2570.0)  # inside the largest 110 nSv/h region at 1:100, ~370 m across
    ring = field.ground_boundary(110.0, start, units="nSv/h")
    lines = contourpy.contour_generator(raster.xs_m, raster.ys_m, raster.values).lines(110.0)
    assert any(
        len(line) == len(ring) and np.allclose(np.sort(line, 0), np.sort(ring, 0)) for line in lines
    )
    assert np.allclose(field.ground_dose(ring) * 1e3, 110.0, atol=1e-6)
    # what the detector sees at 30 m is the blurred map's isoline, close but not the same
    beta = count_rate_at_height(0.110, 30.0, mission.sensor.calibration)
    seen = field.truth_boundary(beta, start)
    assert seen.shape[1] == 2 and np.allclose(field.expected(seen[::20]), beta, rtol=0.01)


def test_a_field_too_large_to_compute_is_an_error_naming_the_key():
    tiny = DoseComponent(1.0, np.zeros(2), np.diag([0.01, 0.01]))  # 10 cm wide
    wide = DoseComponent(0.1, np.zeros(2), np.diag([1e6, 1e6]))  # 4 km across
    field = AerialField(AerialDetector(GroundMap(components=[tiny, wide]), CAL), height_m=30.0)
    with pytest.raises(FieldTooLargeError, match=r"sim\.field") as err:
        field.ground_boundary(0.05, interior_m=(0.0, 0.0))
    assert err.value.key.startswith("sim.field")
    assert isinstance(err.value, ValueError)


class _Step:
    """A step edge: 100 cps east of x = 0, 0 west; counts are their mean (no noise)."""

    integrate = True

    def rate_cps(self, xy_m, height_m=None):
        return 100.0 if xy_m[0] >= 0.0 else 0.0

    def counts_cps(self, mean_cps, period_s, rng):
        return mean_cps

    def reading(self, xy_m, rng):
        return self.rate_cps(xy_m)


def test_a_reading_integrates_over_its_period_while_the_vehicle_moves():
    sensor = RadiationSensor(SensorConfig(rate_hz=1.0), _Step())
    values = []
    for k in range(0, 201):  # 0.01 s ticks, 10 m/s from x = -5 m: crosses the edge at 0.5 s
        t = 0.01 * k
        for msg in sensor.tick(t, (-5.0 + 10.0 * t, 0.0), int(t * 1000), 30.0):
            if msg.get_type() == "NAMED_VALUE_FLOAT":
                values.append(msg.value)
    assert values[0] == 0.0  # the first reading: no period behind it
    assert values[1] == pytest.approx(50.0, abs=8.0)  # half the period each side, 10 samples
    assert values[2] == pytest.approx(100.0)


def test_a_raster_path_is_relative_to_the_mission_file(tmp_path):
    (tmp_path / "maps").mkdir()
    (tmp_path / "maps" / "m.csv").write_text(EANR.read_text())
    (tmp_path / "m.yaml").write_text(
        "sensor: {calibration: {}}\n"
        "sim:\n  detector: {model: aerial}\n"
        "  field: {raster: {path: maps/m.csv, units: nSv/h, scale: 0.01}}\n"
    )
    mission = load_sim_mission(tmp_path / "m.yaml")
    assert mission.sim.field.raster.path == tmp_path / "maps" / "m.csv"
    assert mission.sim.field.components == ()
    (tmp_path / "bad.yaml").write_text(
        "sim:\n  detector: {model: aerial}\n  field: {raster: {path: maps/m.csv, units: cps}}\n"
    )
    with pytest.raises(ValueError, match="units cps"):
        load_sim_mission(tmp_path / "bad.yaml")
