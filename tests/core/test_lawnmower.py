"""The survey baseline: boustrophedon lines, then the level set of the interpolated readings."""

import math

import numpy as np

from companion.config import LawnmowerConfig, MissionFile
from companion.evaluation import hausdorff_m
from companion.simulation import simulate
from companion.tracking import TrackerState
from companion.tracking.lawnmower import contour_from_readings, survey_waypoints

CENTRE = np.array([1.0, -1.0])


class CircularField:
    def expected(self, xy):
        r2 = float(np.sum((np.asarray(xy) - CENTRE) ** 2))
        return 1000.0 * math.exp(-r2 / (2 * 1.5**2))

    def reading(self, xy, rng):
        return self.expected(xy)


def test_lines_alternate_and_start_at_the_corner_nearest_the_start():
    cfg = LawnmowerConfig(box_m=((0.0, 0.0), (3.0, 1.0)), line_spacing_m=0.5)
    points = survey_waypoints(cfg, start_m=(3.2, 1.1))
    assert points[0] == (3.0, 1.0)
    assert [p[1] for p in points] == [1.0, 1.0, 0.5, 0.5, 0.0, 0.0]
    assert [p[0] for p in points[:4]] == [3.0, 0.0, 0.0, 3.0]


def test_the_survey_recovers_a_circle_of_an_analytic_field():
    beta = CircularField().expected(CENTRE + np.array([2.0, 0.0]))
    m = MissionFile.model_validate(
        {
            "mission": {
                "start_m": [-1.8, -3.8],
                "threshold": beta,
                "tracker": {
                    "method": "lawnmower",
                    "lawnmower": {"box_m": [[-1.8, -3.8], [3.8, 1.8]], "line_spacing_m": 0.4},
                },
            }
        }
    )
    result = simulate(m, field_model=CircularField(), rng=np.random.default_rng(0))
    assert result.status.state is TrackerState.CLOSED
    t = np.linspace(0, 2 * np.pi, 400)
    truth = CENTRE + 2.0 * np.c_[np.cos(t), np.sin(t)]
    assert hausdorff_m(result.estimate_m, truth) < 0.08
    # the whole box was flown: 15 lines of 5.6 m
    assert result.path_length_m > 15 * 5.6


def _survey(box, **lawnmower):
    beta = CircularField().expected(CENTRE + np.array([2.0, 0.0]))  # the circle r = 2 m
    cfg = {"box_m": box, "line_spacing_m": 0.4, **lawnmower}
    m = MissionFile.model_validate(
        {
            "mission": {
                "start_m": list(box[0]),
                "threshold": beta,
                "tracker": {"method": "lawnmower", "lawnmower": cfg},
            }
        }
    )
    return simulate(m, field_model=CircularField(), rng=np.random.default_rng(0))


def _off_circle_m(line):
    return np.abs(np.hypot(*(line - CENTRE).T) - 2.0)


def test_a_region_that_runs_out_of_the_box_leaves_the_line_the_map_has_and_says_why():
    # the box stops at y = -0.5, half-way up the circle: no ring closes, but the
    # lower arc of beta lies inside what was flown, and is kept with its band
    result = _survey([[-1.8, -3.8], [3.8, -0.5]])
    assert result.status.state is TrackerState.CLOSED and result.estimate_m is None
    assert "closes inside lawnmower.box_m" in result.extra["estimate_note"]
    partial = result.partial
    assert partial is not None and partial.half_width_m is not None
    assert partial.length_m > 0.4 * 2 * math.pi * 2.0
    assert _off_circle_m(partial.line_m).max() < 0.05
    assert np.all(partial.line_m[:, 1] <= -0.5 + 0.03)
    assert np.all(partial.half_width_m > 0)


def test_a_survey_cut_short_maps_only_the_lines_it_flew():
    # the budget ends it after about a third of the box: the partial line lies
    # within the rows flown, on the circle
    result = _survey([[-1.8, -3.8], [3.8, 1.8]], max_path_m=40.0)
    assert result.status.state is TrackerState.BUDGET_EXHAUSTED and result.estimate_m is None
    flown_y = max(y for _, y, _ in result.path)
    partial = result.partial
    assert partial is not None
    assert np.all(partial.line_m[:, 1] <= flown_y + 0.03)  # half a grid cell
    assert partial.length_m > 1.0 and _off_circle_m(partial.line_m).max() < 0.1


def test_no_closed_ring_in_the_box_gives_no_estimate():
    xy = np.stack(np.meshgrid(np.linspace(0, 1, 11), np.linspace(0, 1, 11)), -1).reshape(-1, 2)
    z = 10.0 * xy[:, 0]  # a ramp: its level set crosses the box, never closes
    assert contour_from_readings(xy, z, 5.0, ((0.0, 0.0), (1.0, 1.0))) is None


def test_kriging_smooths_counting_noise_that_linear_interpolation_passes_through():
    # readings on survey lines 0.5 m apart over a Gaussian, each a Poisson count:
    # linear griddata runs through every count, so its level set frays; the
    # kriged map (the default) follows the field and lands near the true circle
    rng = np.random.default_rng(7)
    xs = np.arange(-3.0, 3.01, 0.2)
    lines = np.arange(-3.0, 3.01, 0.5)
    xy = np.array([(x, y) for y in lines for x in xs])
    expected = 400.0 * np.exp(-np.sum(xy**2, axis=1) / (2 * 1.2**2))
    counts = rng.poisson(expected).astype(float)
    radius = 1.2 * math.sqrt(2 * math.log(400.0 / 100.0))  # where the expectation is 100
    t = np.linspace(0.0, 2 * math.pi, 200)
    truth = radius * np.c_[np.cos(t), np.sin(t)]
    box = ((-3.0, -3.0), (3.0, 3.0))
    kriged = contour_from_readings(xy, counts, 100.0, box)
    linear = contour_from_readings(xy, counts, 100.0, box, method="linear")
    assert kriged is not None and linear is not None
    assert hausdorff_m(kriged.ring_m, truth) < 0.1
    assert hausdorff_m(kriged.ring_m, truth) < 0.5 * hausdorff_m(linear.ring_m, truth)
    assert linear.inner_m is None  # griddata has no variance: no band


def test_the_kriged_maps_band_contains_the_truth_and_narrows_with_denser_lines():
    # the same Gaussian, six surveys of Poisson counts on lines 0.5 m and 0.25 m
    # apart: the band (2 sigma) holds the true circle on about 90 % of its length
    # (74-100 % on one survey), and the denser lines know the boundary better
    radius = 1.2 * math.sqrt(2 * math.log(400.0 / 100.0))
    for spacing in (0.5, 0.25):
        held, widths = [], []
        for seed in range(6):
            rng = np.random.default_rng(seed)
            xs = np.arange(-3.0, 3.01, 0.2)
            xy = np.array([(x, y) for y in np.arange(-3.0, 3.01, spacing) for x in xs])
            counts = rng.poisson(400.0 * np.exp(-np.sum(xy**2, axis=1) / (2 * 1.2**2)))
            box = ((-3.0, -3.0), (3.0, 3.0))
            found = contour_from_readings(xy, counts.astype(float), 100.0, box)
            assert found is not None and found.inner_m is not None and found.outer_m is not None
            r_in, r_out = np.hypot(*found.inner_m.T), np.hypot(*found.outer_m.T)
            assert np.all(r_in < np.hypot(*found.ring_m.T)) and np.all(r_out > r_in)
            held.append(np.mean((r_in <= radius) & (radius <= r_out)))
            widths.append(float(np.mean(found.half_width_m())))
        assert np.mean(held) > 0.85 and min(held) > 0.7
        if spacing == 0.5:
            sparse_width = np.mean(widths)
    assert np.mean(widths) < 0.9 * sparse_width


def test_a_long_survey_is_kriged_from_means_of_its_readings_and_still_lands_on_the_circle():
    # 1891 readings (0.1 m along lines 0.2 m apart) over the same Gaussian, kriged
    # from at most 400: runs of 5 consecutive readings, each under half a metre
    rng = np.random.default_rng(8)
    xs = np.arange(-3.0, 3.01, 0.1)
    lines = np.arange(-3.0, 3.01, 0.2)
    xy = np.array([(x, y) for y in lines for x in xs])
    counts = rng.poisson(400.0 * np.exp(-np.sum(xy**2, axis=1) / (2 * 1.2**2))).astype(float)
    radius = 1.2 * math.sqrt(2 * math.log(400.0 / 100.0))
    t = np.linspace(0.0, 2 * math.pi, 200)
    truth = radius * np.c_[np.cos(t), np.sin(t)]
    found = contour_from_readings(xy, counts, 100.0, ((-3.0, -3.0), (3.0, 3.0)), max_readings=400)
    assert found is not None and hausdorff_m(found.ring_m, truth) < 0.05
