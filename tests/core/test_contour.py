"""The contour follower, flown offline: it keeps to the boundary, closes, and its band holds."""

import math

import numpy as np
import pytest

from companion.config import (
    ContourConfig,
    EstimatorConfig,
    MissionFile,
    SensorConfig,
    load_mission,
)
from companion.estimation import ring_crossings
from companion.evaluation import hausdorff_m, path_length_m, resample_polyline
from companion.simulation import SensorTiming, band_coverage, random_starts, simulate
from companion.tracking import ContourTracker, Measurement, TrackerState, make_tracker
from companion.tracking.contour import PLANNED_AT_EDGE, LocalBoundary, fit_local_plane
from companion.tracking.contour_estimate import (
    MAX_MODEL_READINGS,
    LogFieldModel,
    level_set_near_path,
    stretch_gap_m,
)
from companion.tracking.records import PositionTarget, TrackerStatus
from fakeautopilot.field import RadiationField

CENTRE = np.array([1.0, -1.0])
SIGMA_M = 1.5
RADIUS_M = 2.0


class CircularField:
    """z = 1000 exp(-r^2 / 2 s^2) around (1, -1), read with relative Gaussian noise."""

    def __init__(self, noise_fraction=0.0):
        self.noise_fraction = noise_fraction

    def expected(self, xy):
        r2 = float(np.sum((np.asarray(xy) - CENTRE) ** 2))
        return 1000.0 * math.exp(-r2 / (2 * SIGMA_M**2))

    def reading(self, xy, rng):
        noise = rng.normal(0.0, self.noise_fraction) if self.noise_fraction else 0.0
        return self.expected(xy) * (1.0 + noise)


def radius_at(beta):
    """The true boundary's radius [m] at threshold ``beta`` (beta = z(x0) is a noisy reading)."""
    return math.sqrt(-2 * SIGMA_M**2 * math.log(beta / 1000.0))


def circle(radius_m, n=800):
    t = np.linspace(0, 2 * np.pi, n)
    return np.c_[CENTRE[0] + radius_m * np.cos(t), CENTRE[1] + radius_m * np.sin(t)]


def mission(**contour):
    return MissionFile.model_validate(
        {
            "mission": {
                "start_m": [CENTRE[0] + RADIUS_M, CENTRE[1]],
                "tracker": {"method": "contour", "contour": contour},
            }
        }
    )


def test_the_contour_follower_is_the_default_and_a_continuous_tracker():
    assert MissionFile.model_validate({"mission": {"start_m": [0, 0]}}).mission.tracker.method == (
        "contour"
    )
    tracker = ContourTracker(ContourConfig(), start_m=(3.0, -1.0))
    assert tracker.mode == "continuous"
    first = tracker.start()
    assert first.target.xy_m == (3.0, -1.0) and first.target.measure is False


def test_loop_closure_fires_after_one_lap_and_recovers_the_circle():
    # one second look whatever the band (ratio 0), to see it flown and ended too
    looked = mission(second_look_min_band_ratio=0.0, second_look_count=1)
    tracker = make_tracker(looked)
    result = simulate(
        looked, field_model=CircularField(0.03), rng=np.random.default_rng(3), tracker=tracker
    )
    assert result.status.state is TrackerState.CLOSED
    assert result.status.swept_fraction == 1.0
    perimeter = 2 * math.pi * RADIUS_M
    look = result.extra["second_look"]
    (stretch,) = look["stretches"]
    # the look: a transit to its entry, then its stretch and a little more, not a lap
    span_m = 0.8 + 1.0 + 0.6  # second_look_lead_m + second_look_length_m + the tail
    assert span_m < stretch["flown_path_m"] - stretch["transit_m"] < 1.5 * span_m
    # one lap and a probe, plus the look
    assert perimeter < result.path_length_m - look["flown_path_m"] < 1.4 * perimeter
    # the flight's readings from the look's first on (mission.png draws them apart)
    # are its transit and its stretch: from the closing reading to the end
    assert isinstance(tracker, ContourTracker) and tracker.loop_end is not None
    assert stretch["first_reading"] == tracker.loop_end + 1
    tail = [(x, y) for x, y, _ in result.path[stretch["first_reading"] - 1 :]]
    assert path_length_m(tail) == pytest.approx(look["flown_path_m"], rel=1e-6)
    assert hausdorff_m(result.estimate_m, circle(radius_at(result.beta))) < 0.05


def test_no_second_look_where_no_stretch_is_worse_than_the_rest():
    # a circle's band is even all round: the default skips the second look, and says why
    result = simulate(mission(), field_model=CircularField(0.03), rng=np.random.default_rng(3))
    look = result.extra["second_look"]
    assert "median" in look["skipped"] and "flown_path_m" not in look
    assert result.path_length_m < 1.4 * 2 * math.pi * RADIUS_M


def test_a_loop_that_passes_its_checks_is_looked_at_once_then_only_where_its_band_says_so():
    # every stretch is worth a checking look (ratio 0), none a look to mend a cut
    # (ratio 100): the loop is checked second_look_check_count times, of the
    # second_look_count looks it may fly
    for checks in (1, 2):
        looked = mission(
            second_look_check_ratio=0.0,
            second_look_min_band_ratio=100.0,
            second_look_count=3,
            second_look_check_count=checks,
        )
        result = simulate(looked, field_model=CircularField(0.03), rng=np.random.default_rng(3))
        assert result.status.state is TrackerState.CLOSED
        stretches = result.extra["second_look"]["stretches"]
        assert len(stretches) == checks
        # each look says how far it moved the estimate outside the band it was planned on
        assert all(s["moved_m"] >= 0.0 and s["band_ratio"] < 100.0 for s in stretches)


def test_without_a_second_look_the_estimate_is_the_fit_made_at_closure():
    tracker = make_tracker(mission())
    assert isinstance(tracker, ContourTracker)
    rng = np.random.default_rng(3)
    simulate(mission(), field_model=CircularField(0.03), rng=rng, tracker=tracker)
    assert "skipped" in tracker.second_look
    assert tracker.banded_estimate(EstimatorConfig()) is tracker.first_pass  # not refitted


def test_no_second_look_beyond_the_budget():
    # room for the lap (about 13.5 m here) but not for a metre or more of second look
    tight = mission(second_look_min_band_ratio=0.0, max_path_m=14.5)
    result = simulate(tight, field_model=CircularField(0.03), rng=np.random.default_rng(3))
    assert result.status.state is TrackerState.CLOSED
    assert result.extra["second_look"]["skipped"] == "not within the tracker's path and time budget"


def test_a_second_look_cut_short_by_the_budget_still_ends_closed():
    # a look planned within the budget, then a budget cut below it mid-look: the
    # loop closed, so the flight ends closed, and the summary says where the look ended
    looked = mission(second_look_min_band_ratio=0.0, second_look_count=1)
    tracker = make_tracker(looked)
    assert isinstance(tracker, ContourTracker)
    original = tracker._transit

    def transit_then_tighten(m: Measurement) -> None:
        original(m)
        tracker.cfg = tracker.cfg.model_copy(update={"max_path_m": tracker.path_m + 0.5})

    tracker._transit = transit_then_tighten  # type: ignore[method-assign]
    result = simulate(
        looked, field_model=CircularField(0.03), rng=np.random.default_rng(3), tracker=tracker
    )
    assert result.status.state is TrackerState.CLOSED
    assert tracker.second_look["ended"] == "at the tracker's path and time budget"
    assert result.estimate_m is not None


def test_a_second_look_flies_back_into_the_neck_the_loop_cut_across():
    # the neck scene, a start where the loop cuts across the neck at cruise and
    # misses the far lobe (2.5 m off). The estimate's band is widest at the cut; the
    # second look flies there, follows the boundary at half speed, and goes round
    # the lobe. Without it the estimate misses the lobe (what this start gave before)
    scene = load_mission("missions/scene-neck.yaml")
    the_field = RadiationField.from_config(scene.sim.field)
    start = random_starts(the_field, 10, np.random.default_rng(2021), level_range=(0.3, 0.45))[8]
    neck = scene.model_copy(update={"mission": scene.mission.model_copy(update={"start_m": start})})
    tracker = make_tracker(neck)
    assert isinstance(tracker, ContourTracker)
    rng = np.random.default_rng(2017 * 100 + 8)  # the flight of benchmarks/compare.py
    result = simulate(neck, field_model=the_field, rng=rng, tracker=tracker)
    assert result.status.state is TrackerState.CLOSED
    look = result.extra["second_look"]
    assert look["hausdorff_first_pass_m"] > 2.0
    stretch = look["stretches"][0]  # the cut; a second, at 1.2x, checks the mended loop
    assert stretch["stretch_band_before_m"] > 3.0 * look["first_pass_band_median_m"]
    assert result.metrics["hausdorff_m"] < 0.15
    assert result.extra["estimate_from"] == "level set"
    assert ring_crossings(result.estimate_m) == 0
    # flown at half the cruise speed: readings 0.1 m apart at 5 Hz, not 0.2 m
    looked = np.array([r.xy_m for r in tracker.readings[tracker.loop_end + 1 :]])
    steps = np.hypot(*np.diff(looked, axis=0).T)
    assert np.median(steps) < 0.6 * neck.mission.cruise_speed_m_s / neck.sensor.rate_hz


@pytest.mark.parametrize(("offset_m", "finds_the_lobe"), [(0.06, True), (0.0, False)])
def test_a_second_look_behind_a_link_delay_rides_outside_the_neck_and_finds_the_lobe(
    offset_m, finds_the_lobe
):
    # the neck scene's start 0, flown as through MAVLink: each answer of the tracker
    # takes effect 0.1 s after its reading (through the fake PX4 at 5x, this start's
    # look came back without the far lobe in 3 flights of 4). The loop cuts across
    # the neck; the look flies back to it, but the neck is 0.2 m wide, and on the
    # delay the vehicle weaves past its middle line, where the gradient turns round:
    # it follows the neck's other edge back. Riding 6 cm outside it keeps to one edge
    scene = load_mission("missions/scene-neck.yaml")
    the_field = RadiationField.from_config(scene.sim.field)
    start = random_starts(the_field, 10, np.random.default_rng(2021), level_range=(0.3, 0.45))[0]
    contour = scene.mission.tracker.contour.model_copy(update={"second_look_offset_m": offset_m})
    tracker = scene.mission.tracker.model_copy(update={"contour": contour})
    update = {"start_m": start, "tracker": tracker}
    neck = scene.model_copy(update={"mission": scene.mission.model_copy(update=update)})
    result = simulate(
        neck,
        field_model=the_field,
        rng=np.random.default_rng(2017 * 100 + 0),  # the flight of benchmarks/compare.py
        timing=SensorTiming(command_delay_s=0.1),
    )
    look = result.extra["second_look"]
    assert look["looks"] >= 1 and look["hausdorff_first_pass_m"] > 2.0
    if finds_the_lobe:
        assert result.metrics["hausdorff_m"] < 0.15
    else:
        assert result.metrics["hausdorff_m"] > 2.0


@pytest.mark.parametrize("seed", [5, 8])
def test_the_band_contains_the_truth_on_a_noisy_circle(seed):
    result = simulate(mission(), field_model=CircularField(0.07), rng=np.random.default_rng(seed))
    assert result.inner_m is not None and result.outer_m is not None
    truth = circle(radius_at(result.beta))
    assert band_coverage(truth, result.inner_m, result.outer_m) >= 0.9
    # and it is a band, not the whole plane: under 0.2 m wide on average
    width = np.hypot(*(result.outer_m - result.inner_m).T)
    assert 0.0 < float(np.mean(width)) < 0.2


@pytest.mark.parametrize("seed", [5, 8])
def test_the_summary_gives_the_regions_area_with_the_band_spanning_the_truths(seed):
    result = simulate(mission(), field_model=CircularField(0.07), rng=np.random.default_rng(seed))
    summary = result.summary()
    true_area = math.pi * radius_at(result.beta) ** 2
    assert summary["boundary_area_m2"] == pytest.approx(true_area, rel=0.05)
    assert summary["boundary_area_inner_m2"] < true_area < summary["boundary_area_outer_m2"]
    assert summary["boundary_perimeter_m"] == pytest.approx(
        2 * math.pi * radius_at(result.beta), rel=0.05
    )


def test_the_follower_keeps_to_the_boundary_round_a_notch_no_interior_point_sees_whole():
    notch = load_mission("missions/scene-notch.yaml")
    the_field = RadiationField.from_config(notch.sim.field)
    tracker = make_tracker(notch)
    assert isinstance(tracker, ContourTracker)
    result = simulate(notch, field_model=the_field, rng=np.random.default_rng(1), tracker=tracker)
    assert result.status.state is TrackerState.CLOSED
    truth = resample_polyline(result.truth_m, 0.02)
    assert tracker.loop_end is not None  # the loop's path (a second look's transit crosses)
    path = np.array([(x, y) for x, y, _ in result.path])[: tracker.loop_end + 1]
    # never lost: every reading of the loop within 0.7 m of the true boundary ...
    gaps = np.min(np.hypot(*(path[:, None, :] - truth[None, :, :]).transpose(2, 0, 1)), axis=1)
    assert gaps.max() < 0.7
    # ... and the inner arc of the horseshoe (the notch's far wall) was flown along
    inner = truth[np.hypot(*truth.T) < 1.3]
    assert len(inner) > 50
    near = np.min(np.hypot(*(inner[:, None, :] - path[None, :, :]).transpose(2, 0, 1)), axis=1)
    assert np.mean(near < 0.4) > 0.9
    # a cut across the opening would miss the inner arc by over a metre
    assert result.metrics["hausdorff_m"] < 1.0


def test_a_given_threshold_is_found_along_the_gradient():
    m = MissionFile.model_validate(
        {
            "mission": {
                "start_m": [CENTRE[0] + 3.2, CENTRE[1]],  # outside the region
                "threshold": CircularField().expected(CENTRE + np.array([RADIUS_M, 0.0])),
                "tracker": {"method": "contour"},
            }
        }
    )
    result = simulate(m, field_model=CircularField(), rng=np.random.default_rng(2))
    assert result.status.state is TrackerState.CLOSED
    assert hausdorff_m(result.estimate_m, circle(RADIUS_M)) < 0.08


def test_nothing_above_the_threshold_ends_with_no_region():
    flat = type("Flat", (), {"reading": lambda self, xy, rng: 10.0})()
    m = MissionFile.model_validate(
        {"mission": {"start_m": [0, 0], "threshold": 50.0, "tracker": {"method": "contour"}}}
    )
    result = simulate(m, field_model=flat, score=False)
    assert result.status.state is TrackerState.NO_REGION
    assert result.estimate_m is None


@pytest.mark.parametrize("start_reading", [1.0, 0.5])
def test_a_beta_at_the_count_floor_ends_before_the_vehicle_moves(start_reading):
    """beta = z(x0) of 1 count or less: ln beta is the log model's floor, and every empty
    reading beyond the region would read as on the boundary. Flown, that went 300 m in a
    straight line off the site before the budget stopped it."""
    tracker = ContourTracker(ContourConfig(), start_m=(2.0, 0.0))
    tracker.start()
    status = tracker.step(Measurement(0.0, (2.0, 0.0), start_reading))
    assert status.state is TrackerState.NO_REGION and status.target is None
    assert "at or under 1 count" in status.message


def test_a_field_with_nothing_to_turn_by_ends_lost_not_off_the_site():
    """A sensor stuck at beta: d = 0 wherever the vehicle goes, and the law flies straight
    on. The loop ends, status lost, after lost_after_m, not after the 300 m path budget."""
    stuck = type("Stuck", (), {"reading": lambda self, xy, rng: 50.0})()
    m = MissionFile.model_validate(
        {"mission": {"start_m": [0, 0], "threshold": 50.0, "tracker": {"method": "contour"}}}
    )
    result = simulate(m, field_model=stuck, score=False)
    assert result.status.state is TrackerState.LOST, result.status.message
    assert "of the last 20 m of the loop crossed beta=50 (all above it)" in result.status.message
    assert 20.0 < result.path_length_m < 25.0
    assert max(math.hypot(x, y) for x, y, _ in result.path) < 25.0
    assert result.estimate_m is None


def test_a_follower_that_cannot_close_ends_on_its_budget():
    result = simulate(mission(max_path_m=5.0), field_model=CircularField(), score=False)
    assert result.status.state is TrackerState.BUDGET_EXHAUSTED
    assert "no loop closure" in result.status.message
    assert result.estimate_m is None
    assert 5.0 < result.path_length_m < 6.5


def test_a_loop_cut_short_keeps_the_stretch_it_followed_with_a_band_over_the_truth():
    """The budget ends the loop a third of the way round: no estimate, but the placed
    points of the stretch flown, on the true circle, and a band that holds it."""
    result = simulate(
        mission(max_path_m=6.0), field_model=CircularField(0.03), rng=np.random.default_rng(3)
    )
    assert result.status.state is TrackerState.BUDGET_EXHAUSTED and result.estimate_m is None
    partial = result.partial
    assert partial is not None and partial.half_width_m is not None
    assert 3.0 < partial.length_m < 6.0
    off_m = np.abs(np.hypot(*(partial.line_m - CENTRE).T) - radius_at(result.beta))
    assert off_m.max() < 0.15
    assert np.mean(off_m <= partial.half_width_m) > 0.8
    assert np.all(partial.half_width_m > 0)


def test_a_closed_loop_or_one_not_yet_begun_has_no_partial_boundary():
    closed = make_tracker(mission())
    rng = np.random.default_rng(3)
    simulate(mission(), field_model=CircularField(0.03), rng=rng, tracker=closed)
    assert closed.state is TrackerState.CLOSED and closed.partial_boundary() is None
    probing = make_tracker(mission())
    probing.start()
    probing.step(Measurement(0.0, (3.0, -1.0), 400.0))
    assert probing.partial_boundary() is None  # still on the probe circle


def test_readings_arrive_at_the_sensor_rate_from_a_vehicle_within_its_limits():
    m = mission()
    result = simulate(m, field_model=CircularField(), rng=np.random.default_rng(0))
    t = np.array([p[0] for p in result.delta_theta])
    assert np.median(np.diff(t)) == pytest.approx(1.0 / m.sensor.rate_hz, rel=0.15)
    xy = np.array([(x, y) for x, y, _ in result.path])
    speeds = np.hypot(*np.diff(xy, axis=0).T) / np.diff(t)
    assert speeds.max() <= m.mission.cruise_speed_m_s * 1.01


def test_the_tracker_is_driven_directly_and_never_asks_for_a_stop():
    field = CircularField()
    tracker = ContourTracker(ContourConfig(), start_m=(3.0, -1.0))
    status = tracker.start()
    position = np.array([3.0, -1.0])
    for k in range(2000):  # a vehicle that flies 0.2 m per reading straight at the target
        step = np.asarray(status.target.xy_m) - position
        position = position + step * min(1.0, 0.2 / max(float(np.hypot(*step)), 1e-9))
        status = tracker.step(Measurement(0.2 * k, tuple(position), field.expected(position)))
        if status.target is None:
            break
        assert status.target.measure is False
    assert status.state is TrackerState.CLOSED


def test_the_loop_closes_on_a_vehicle_that_comes_back_wide_of_where_it_began():
    """The loop's first 2.4 m are flown 0.8 m outside the circle, the rest on it.

    Back round, the vehicle passes 0.8 m from its first readings, beyond
    ``closure_radius_m``: it must close on the readings a little further on,
    not circle until its budget.
    """
    field = CircularField()
    tracker = ContourTracker(ContourConfig(), start_m=(CENTRE[0] + RADIUS_M, CENTRE[1]))
    status = tracker.start()
    position = np.array(status.target.xy_m)
    loop_path_m, angle, t = 0.0, 0.0, 0.0
    while status.target is not None and t < 200.0:
        if tracker.phase == "probe":  # fly at the probe's targets
            step = np.asarray(status.target.xy_m) - position
            position = position + step * min(1.0, 0.2 / max(float(np.hypot(*step)), 1e-9))
            angle = math.atan2(*(position - CENTRE)[::-1])
        else:  # then round the circle counter-clockwise, 0.2 m per reading
            radius = RADIUS_M + (0.8 if loop_path_m < 2.4 else 0.0)
            angle += 0.2 / radius
            loop_path_m += 0.2
            position = CENTRE + radius * np.array([math.cos(angle), math.sin(angle)])
        t += 0.2
        status = tracker.step(Measurement(t, tuple(position), field.expected(position)))
    assert status.state is TrackerState.CLOSED
    assert tracker.loop_end is not None
    assert loop_path_m < 2 * math.pi * RADIUS_M + 3.0  # one lap and a little, not two


def test_simulate_flies_the_tracker_it_is_given():
    # benchmarks pass an instrumented tracker and read it afterwards
    m = mission()
    tracker = ContourTracker(m.mission.tracker.contour, start_m=m.mission.start_m)
    result = simulate(m, field_model=CircularField(), tracker=tracker, score=False)
    assert result.status.state is TrackerState.CLOSED
    assert len(tracker.readings) == len(result.path) and tracker.loop_end is not None


def test_the_tangent_follows_the_boundary_points_not_the_planes_direction():
    # points along a boundary at 30 deg, the plane's gradient claiming 0 deg (north)
    tracker = ContourTracker(ContourConfig(), start_m=(0.0, 0.0))
    along = math.radians(30.0)
    north = np.array([0.0, 1.0])  # g: the tangent it implies is east, 0 deg
    tangents = []
    for k in range(8):
        tracker.path_m = 0.2 * k
        xy = (0.2 * k * math.cos(along), 0.2 * k * math.sin(along))
        local = tracker._local_boundary(Measurement(0.2 * k, xy, 100.0), 0.0, north)
        tangents.append(tracker._tangent(local, north))
    assert tangents[0] == pytest.approx(0.0)  # too few points: the plane's
    assert tangents[-1] == pytest.approx(along, abs=0.02)
    off = ContourTracker(ContourConfig(tangent_window_m=0.0), start_m=(0.0, 0.0))
    assert off._local_boundary(Measurement(0.0, (0.0, 0.0), 100.0), 0.0, north) is None
    assert off._tangent(None, north) == 0.0


def _fit_along_a_bend(steering, radius_m=1.4, readings=20, spacing_m=0.2, counts_per_unit=1.0):
    """The local boundary after flying ``readings`` boundary points ``spacing_m`` apart on
    a counter-clockwise circle, the plane's gradient pointing at its centre."""
    tracker = ContourTracker(
        ContourConfig(steering=steering), start_m=(radius_m, 0.0), counts_per_unit=counts_per_unit
    )
    for k in range(readings):
        angle = spacing_m * k / radius_m
        tracker.path_m = spacing_m * k
        xy = (radius_m * math.cos(angle), radius_m * math.sin(angle))
        inward = -np.array([math.cos(angle), math.sin(angle)])
        local = tracker._local_boundary(Measurement(spacing_m * k, xy, 100.0), 0.0, inward)
    error = tracker._tangent(local, inward) - (angle + math.pi / 2)
    return local, math.degrees((error + math.pi) % (2 * math.pi) - math.pi)


def test_the_pursuit_law_keeps_a_steady_bend_that_the_intercept_law_straightens():
    # y ~ c x^2 with c ~ 1 / (2 R): the intercept law's ridge pulls c towards zero,
    # which turns its tangent outward; the pursuit law, which flies the curve ahead,
    # keeps it (a parabola through a circle's arc has a little more than 1 / (2 R))
    straight, straight_error = _fit_along_a_bend("intercept")
    bent, bent_error = _fit_along_a_bend("pursuit")
    true_c = 1.0 / (2 * 1.4)
    assert straight.coefficients[2] < 0.6 * true_c and straight_error < -8.0
    assert bent.coefficients[2] == pytest.approx(true_c, rel=0.3) and abs(bent_error) < 3.0


def test_the_tangent_window_is_a_length_and_bends_as_much_read_at_five_times_the_rate():
    # the last 1 m of a bend read every 5 cm, or every 1 cm by a cps sensor at 5x the
    # rate (each point a fifth of the counts): the same window, the same pull of the
    # ridge. Cut at 40 points, the fast window was 0.4 m of full-weight points
    slow, _ = _fit_along_a_bend("intercept", readings=80, spacing_m=0.05)
    fast, _ = _fit_along_a_bend("intercept", readings=400, spacing_m=0.01, counts_per_unit=0.2)
    assert fast.coefficients[2] == pytest.approx(slow.coefficients[2], rel=0.1)


def test_the_pursuit_heading_aims_at_the_boundary_one_lookahead_beyond_the_predicted_position():
    cfg = ContourConfig(steering="pursuit", pursuit_lookahead_m=0.6, pursuit_predict_s=0.5)
    tracker = ContourTracker(cfg, start_m=(0.0, 0.0))
    # flying east at 1 m/s, 0.3 m south (outside) of a boundary along the x axis
    tracker.readings = [Measurement(0.0, (-0.2, -0.3), 100.0), Measurement(0.2, (0.0, -0.3), 100.0)]
    straight = LocalBoundary(np.zeros(2), 0.0, (0.0, 0.0, 0.0))
    heading = tracker._pursuit_heading(tracker.readings[-1], straight)
    assert heading == pytest.approx(math.atan2(0.3, 0.6))
    # a bend ahead: the aim leads it by c L^2 over L (the prediction moves along x only)
    bend = LocalBoundary(np.zeros(2), 0.0, (0.0, 0.0, 0.5))
    x = 0.5 + 0.6
    assert tracker._pursuit_heading(tracker.readings[-1], bend) == pytest.approx(
        math.atan2(0.5 * x * x + 0.3, 0.6)
    )


def test_the_pursuit_law_flies_a_shorter_loop_round_a_rounded_boundary():
    scene = load_mission("missions/paper-scene2.yaml").with_overrides(method="contour")
    the_field = RadiationField.from_config(scene.sim.field)
    paths: dict[str, list[float]] = {"intercept": [], "pursuit": []}
    for start in random_starts(the_field, 4, np.random.default_rng(3)):
        for steering, flown in paths.items():
            tracker = scene.mission.tracker
            # the loops compared alone: no look to check them (one flies the same either way)
            update = {"steering": steering, "second_look_check_ratio": 2.5}
            contour = tracker.contour.model_copy(update=update)
            tracker = tracker.model_copy(update={"contour": contour})
            update = {"start_m": start, "tracker": tracker}
            mission = scene.model_copy(update={"mission": scene.mission.model_copy(update=update)})
            result = simulate(mission, field_model=the_field)
            assert result.status.state is TrackerState.CLOSED
            assert result.metrics["hausdorff_m"] < 0.15
            perimeter = float(np.sum(np.hypot(*np.diff(result.truth_m, axis=0).T)))
            flown.append(result.path_length_m / perimeter)
    # offline the intercept law flies 1.33-1.44x here, the pursuit law 1.24-1.31x
    assert all(p < i for p, i in zip(paths["pursuit"], paths["intercept"], strict=True))
    assert np.mean(paths["pursuit"]) < min(0.95 * np.mean(paths["intercept"]), 1.3)


def test_the_local_plane_keeps_the_unseen_gradient_from_its_prior():
    # readings along x only: the y component is unobservable and stays at the prior
    d = np.c_[np.linspace(-0.5, 0.5, 6), np.zeros(6)]
    a, g = fit_local_plane(d, 1.0 + 2.0 * d[:, 0], np.ones(6), np.array([0.0, 3.0]), 0.01)
    assert a == pytest.approx(1.0)
    assert g[0] == pytest.approx(2.0, rel=0.05)
    assert g[1] == pytest.approx(3.0)


def test_the_log_field_model_places_seeds_on_a_gaussian_level_set():
    rng = np.random.default_rng(0)
    angle = np.linspace(0, 2 * np.pi, 80)
    radius = 2.0 + 0.2 * np.sin(5 * angle)  # a weaving path about the r = 2 circle
    xy = CENTRE + np.c_[radius * np.cos(angle), radius * np.sin(angle)]
    z = np.array([CircularField().expected(p) for p in xy]) * (1 + rng.normal(0, 0.02, 80))
    model = LogFieldModel(xy, z, length_m=0.5)
    level = math.log(CircularField().expected(CENTRE + np.array([RADIUS_M, 0.0])))
    points, std, kept = model.level_points(xy, level, max_shift_m=0.6)
    assert len(kept) > 70
    assert np.abs(np.hypot(*(points - CENTRE).T) - RADIUS_M).max() < 0.05
    assert np.all(std > 0)


def test_a_reading_in_cps_is_as_noisy_as_the_counts_of_its_period():
    # at 4 Hz a 95 cps reading is 24 counts: the field model's noise is theirs
    cps_4hz = SensorConfig(units="cps", rate_hz=4.0)
    assert cps_4hz.counts_per_unit == pytest.approx(0.25)
    assert SensorConfig(units="counts", rate_hz=4.0).counts_per_unit == 1.0
    xy = CENTRE + RADIUS_M * np.c_[np.cos(np.linspace(0, 6, 40)), np.sin(np.linspace(0, 6, 40))]
    z = np.array([CircularField().expected(p) for p in xy])
    as_counts = LogFieldModel(xy, z, length_m=0.5)
    as_cps = LogFieldModel(xy, z, length_m=0.5, counts_per_unit=cps_4hz.counts_per_unit)
    np.testing.assert_allclose(as_cps.noise_var, 4.0 * as_counts.noise_var)


def test_a_field_model_of_a_long_loop_is_fitted_to_run_means_and_keeps_its_level_set():
    # 4,000 readings round the r = 2 circle (a 9 Hz sensor on a field-scale loop): the
    # model's cost is N^2 in memory, so it holds at most MAX_MODEL_READINGS points
    rng = np.random.default_rng(2)
    angle = np.linspace(0, 2 * np.pi, 4000, endpoint=False)
    radius = RADIUS_M + 0.2 * np.sin(7 * angle)
    xy = CENTRE + np.c_[radius * np.cos(angle), radius * np.sin(angle)]
    z = rng.poisson([CircularField().expected(p) for p in xy]).astype(float)
    model = LogFieldModel(xy, z, length_m=0.9)
    assert len(model.u) <= MAX_MODEL_READINGS
    level = math.log(CircularField().expected(CENTRE + np.array([RADIUS_M, 0.0])))
    ring = model.level_set(level, xy, margin_m=0.6)
    assert ring is not None
    assert np.abs(np.hypot(*(ring - CENTRE).T) - RADIUS_M).max() < 0.05


def test_a_looks_readings_are_priced_before_it_is_flown():
    # readings round half the r = 2 circle; a look's readings on the unread half narrow
    # the variance there many times, and on the read half little: re-reading what was
    # read buys less than reading where nothing was
    rng = np.random.default_rng(1)
    read = np.linspace(0.0, np.pi, 60)
    xy = CENTRE + RADIUS_M * np.c_[np.cos(read), np.sin(read)]
    z = np.array([CircularField().expected(p) for p in xy]) * (1 + rng.normal(0, 0.02, 60))
    model = LogFieldModel(xy, z, length_m=0.5)
    unread = np.linspace(1.3 * np.pi, 1.7 * np.pi, 20)
    far = CENTRE + RADIUS_M * np.c_[np.cos(unread), np.sin(unread)]
    now, after = model.variance_with(far, far, np.full(len(far), model.noise_var.mean()))
    assert np.all(after < now)
    assert np.median(np.sqrt(after / now)) < 0.3
    near = xy[20:40]
    now, after = model.variance_with(near, near, model.noise_var[20:40])
    assert np.median(np.sqrt(after / now)) > 0.6
    # and it is the process read at both, computed whole: what the look would leave
    both = np.vstack([xy, far])
    noise = np.r_[model.noise_var, np.full(len(far), model.noise_var.mean())]

    def process_var(at, places, noise):  # s_f^2 - k^T (K + N)^-1 k
        k_q = model._kernel(at, places)
        k = model._kernel(places, places) + np.diag(noise)
        return model.signal_var - np.sum(k_q * np.linalg.solve(k, k_q.T).T, axis=1)

    design = model._design(both) / np.sqrt(noise)[:, None]
    trend_cov = np.linalg.pinv(design.T @ design) * model._chi2
    a = model._design(far)
    whole = process_var(far, both, noise) + np.einsum("ij,jk,ik->i", a, trend_cov, a)
    _, after = model.variance_with(far, far, np.full(len(far), model.noise_var.mean()))
    np.testing.assert_allclose(after, whole, rtol=1e-6)


def test_the_log_field_model_places_a_weave_about_a_mixtures_level_set_onto_it():
    # the paper's scene 2, two Gaussians: ln z is not quadratic, and a quadratic trend
    # fitted along the weave underestimates the gradient across it; the process must
    # correct that, or every reading is moved too far (by up to 0.08 m here)
    from companion.config import FieldConfig

    field = RadiationField.from_config(FieldConfig(noise={"kind": "poisson"}))
    beta = 0.4 * float(field.expected(np.array([1.5, 2.0])))
    truth = field.truth_boundary(beta, interior_m=(1.5, 2.0))
    ring = resample_polyline(truth, 0.2)[:-1]
    along = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(ring, axis=0).T))])
    tangent = np.gradient(ring, axis=0)
    tangent /= np.hypot(*tangent.T)[:, None]
    outward = np.c_[tangent[:, 1], -tangent[:, 0]]
    path = ring + (0.25 * np.sin(2 * np.pi * along / 1.5))[:, None] * outward
    z = field.expected(path) * (1 + np.random.default_rng(0).normal(0, 0.03, len(path)))
    model = LogFieldModel(path, z, length_m=0.9)
    points, _, kept = model.level_points(path, math.log(beta), max_shift_m=0.6)
    dense = resample_polyline(truth, 0.01)
    error = np.min(np.hypot(*(points[:, None] - dense[None]).transpose(2, 0, 1)), axis=1)
    assert len(kept) == len(path)
    assert error.max() < 0.05


def test_the_log_field_models_level_set_is_the_closed_curve_round_the_path():
    rng = np.random.default_rng(1)
    angle = np.linspace(0, 2 * np.pi, 80, endpoint=False)
    radius = 2.0 + 0.2 * np.sin(5 * angle)
    xy = CENTRE + np.c_[radius * np.cos(angle), radius * np.sin(angle)]
    z = np.array([CircularField().expected(p) for p in xy]) * (1 + rng.normal(0, 0.02, 80))
    model = LogFieldModel(xy, z, length_m=0.5)
    level = math.log(CircularField().expected(CENTRE + np.array([RADIUS_M, 0.0])))
    ring = model.level_set(level, xy, margin_m=0.6)
    assert ring is not None and np.allclose(ring[0], ring[-1])
    assert ring_crossings(ring) == 0
    assert np.abs(np.hypot(*(ring - CENTRE).T) - RADIUS_M).max() < 0.05


def test_a_big_regions_level_set_closes_round_it():
    # a 40 m wide region (its grid is 400 cells across the box, not 3 cm ones)
    angle = np.linspace(0, 2 * np.pi, 200, endpoint=False)
    xy = 20.0 * np.c_[np.cos(angle), np.sin(angle)]
    z = 1000.0 * np.exp(-np.sum(xy**2, axis=1) / (2 * 15.0**2))
    model = LogFieldModel(xy, z, length_m=5.0)
    ring = model.level_set(float(np.log(z[0])), xy, margin_m=0.6)
    assert ring is not None
    assert np.abs(np.hypot(*ring.T) - 20.0).max() < 0.1


def test_a_level_set_beyond_the_margin_is_traced_again_on_a_wider_grid():
    # readings inside the region only (a second look flown inside a lobe): the
    # line {z = beta} lies 0.9 m outside them, beyond the 0.6 m margin
    angle = np.linspace(0.0, 2 * math.pi, 60, endpoint=False)
    xy = np.vstack([np.c_[np.cos(angle), np.sin(angle)], [[0.0, 0.0]]])
    z = 1000.0 * np.exp(-np.sum(xy**2, axis=1) / (2 * 1.0**2))
    model = LogFieldModel(xy, z, length_m=0.9)
    beta = 1000.0 * math.exp(-(1.9**2) / 2)  # the circle of radius 1.9 m
    assert model.level_set(math.log(beta), xy, margin_m=0.6) is None
    ring = level_set_near_path(model, math.log(beta), margin_m=0.6)
    assert ring is not None
    assert np.abs(np.hypot(*ring.T) - 1.9).max() < 0.1


def test_the_level_set_is_none_where_no_line_closes_round_the_path():
    # readings all far above the level: no line {mu = level} within the grid
    xy = np.c_[np.linspace(0.0, 2.0, 30), np.zeros(30)]
    model = LogFieldModel(xy, np.full(30, 500.0), length_m=0.5)
    assert model.level_set(math.log(10.0), xy, margin_m=0.6) is None


def test_a_level_set_that_runs_off_the_grid_closes_along_its_edge_when_asked():
    # readings along x = 0 of a field that rises eastward: the line {z = beta}
    # (x = 0) runs off the grid both ways and never closes; closed along the grid's
    # edge it is the east half of the grid, its west side on the line
    along = np.linspace(-1.0, 1.0, 20)
    xy = np.vstack([np.c_[np.zeros(20), along], np.c_[np.full(20, -0.5), along]])
    z = 100.0 * np.exp(xy[:, 0])
    model = LogFieldModel(xy, z, length_m=0.5)
    level = math.log(100.0)
    assert level_set_near_path(model, level, margin_m=0.3) is None
    ring = model.level_set(level, xy, margin_m=0.6, closed_at_edge=True)
    assert ring is not None and ring_crossings(ring) == 0
    west = ring[:, 0] < ring[:, 0].min() + 0.05
    assert np.abs(ring[west, 0]).max() < 0.05  # along x = 0 between the readings
    assert ring[:, 0].max() > 0.5  # and east to the grid's edge


def test_of_two_regions_that_close_the_level_set_is_the_one_the_loop_started_on():
    # a loop that jumped to a neighbouring region's boundary and came back (paper
    # scene 1 through MAVLink, 3.2 m once): the model's level set closes round both,
    # and the larger is not the one the crew surveyed
    small, big = np.array([0.0, 0.0]), np.array([0.0, 3.0])

    def z(xy):
        return 1000.0 * (
            np.exp(-np.sum((xy - small) ** 2, axis=1) / (2 * 0.5**2))
            + np.exp(-np.sum((xy - big) ** 2, axis=1) / (2 * 0.75**2))
        )

    angle = np.linspace(0.0, 2 * math.pi, 40, endpoint=False)
    unit = np.c_[np.cos(angle), np.sin(angle)]
    # each boundary woven across: readings 0.2 m inside and outside it
    xy = np.vstack(
        [c + r * unit for c, a in ((small, 0.8), (big, 1.2)) for r in (a - 0.2, a + 0.2)]
    )
    model = LogFieldModel(xy, z(xy), length_m=0.5)
    level = math.log(float(z(np.array([[0.8, 0.0]]))[0]))
    larger = level_set_near_path(model, level, margin_m=0.5)
    started = level_set_near_path(model, level, margin_m=0.5, near_m=(0.8, 0.0))
    assert larger is not None and started is not None
    assert np.hypot(*(larger - big).T).mean() == pytest.approx(1.2, abs=0.15)
    assert np.hypot(*(started - small).T).mean() == pytest.approx(0.8, abs=0.1)


def test_a_loop_that_left_a_lobe_unflown_looks_there_though_its_level_set_runs_off_the_grid():
    # the lobes scene's start 6, flown through the fake PX4 at 5x: the loop cut
    # across the lower-left lobe, the fit crosses itself, and the field model stays
    # over beta to the grid's edge towards the lobe, so no level set closed and,
    # planned on the fit's band (2.4x the median), no look flew (2.5 m off). Closed
    # along the grid's edge, the level set runs where no reading was, and the look
    # flies to the lobe
    scene = load_mission("missions/scene-lobes.yaml")
    rows = np.loadtxt("tests/core/data/lobes_start6_mavlink.csv", delimiter=",")
    start = (-0.7242730026282442, 1.2920583037851134)
    mission = scene.model_copy(
        update={"mission": scene.mission.model_copy(update={"start_m": start})}
    )
    tracker = make_tracker(mission)
    assert isinstance(tracker, ContourTracker)
    tracker.start()
    for t, x, y, value in rows:
        tracker.step(Measurement(float(t), (float(x), float(y)), float(value)))
        if tracker.phase in ("transit", "done"):
            break
    assert tracker.phase == "transit", tracker.second_look.get("skipped")
    (look,) = tracker.second_looks
    assert look["planned_on"] == PLANNED_AT_EDGE
    assert look["stretch_band_before_m"] > 10 * tracker.second_look["first_pass_band_median_m"]
    # the lobe's lower left, where the loop never flew ...
    assert look["centre_m"][0] < -1.0 and look["centre_m"][1] < -0.3
    # ... and the crew's estimate at closure is still the fit, with its warning
    assert tracker.first_estimate is not None
    assert tracker.estimate_from == "fit" and "re-fly" in tracker.estimate_note


def test_a_fit_that_crosses_itself_gives_way_to_the_field_models_level_set():
    # the lobes scene, a start where the vehicle goes round all three lobes but
    # weaves wide in the bays: the fit through the placed points, in flight
    # order, crosses itself three times (0.36 m); the level set does not
    scene = load_mission("missions/scene-lobes.yaml")
    the_field = RadiationField.from_config(scene.sim.field)
    start = random_starts(the_field, 3, np.random.default_rng(2022), level_range=(0.3, 0.45))[2]
    # the estimate at closure: no look to check the loop (after one, the note says so)
    contour = scene.mission.tracker.contour.model_copy(update={"second_look_check_ratio": 2.5})
    tracker_cfg = scene.mission.tracker.model_copy(update={"contour": contour})
    update = {"start_m": start, "tracker": tracker_cfg}
    mission = scene.model_copy(update={"mission": scene.mission.model_copy(update=update)})
    tracker = make_tracker(mission)
    rng = np.random.default_rng(2017 * 100 + 2)  # the flight of benchmarks/compare.py
    result = simulate(mission, field_model=the_field, rng=rng, tracker=tracker)
    assert result.status.state is TrackerState.CLOSED
    fit = tracker.banded_estimate(mission.mission.estimator)
    assert fit is not None and ring_crossings(fit.ring_m) > 0
    assert hausdorff_m(fit.ring_m, result.truth_m) > 0.3
    assert result.extra["estimate_from"] == "level set"
    assert "crossed itself" in result.extra["estimate_note"]
    assert ring_crossings(result.estimate_m) == 0
    assert result.metrics["hausdorff_m"] < 0.15
    assert result.metrics["band_coverage"] > 0.95


def test_a_fit_that_does_not_cross_itself_is_the_estimate():
    result = simulate(mission(), field_model=CircularField(0.03), rng=np.random.default_rng(3))
    assert result.extra["estimate_from"] == "fit"
    assert "estimate_note" not in result.extra


def test_a_point_placed_by_a_later_stretch_of_path_is_told_from_its_own():
    # a hairpin: out along y = 0, back along y = 0.6; a seed on the way out whose
    # point landed by the way back is 3+ m of path from the stretch nearest it
    out = np.c_[np.linspace(0.0, 2.0, 41), np.zeros(41)]
    back = np.c_[np.linspace(2.0, 0.0, 41), np.full(41, 0.6)]
    path = np.vstack([out, back])
    flown = np.concatenate([np.linspace(0.0, 2.0, 41), 2.6 + np.linspace(0.0, 2.0, 41)])
    points = np.array([[0.5, 0.1], [0.5, 0.5]])  # both from the seed at 0.5 m
    gap = stretch_gap_m(points, np.array([0.5, 0.5]), path, flown)
    assert gap[0] == pytest.approx(0.0)
    assert gap[1] == pytest.approx(3.6)


def test_the_stretch_gap_wraps_round_a_closed_loop():
    # a closed 2 pi m circle: a point placed near the start by the loop's last seed
    # is in its own place, not a whole loop away
    angle = np.linspace(0.0, 2 * np.pi, 629)
    path = np.c_[np.cos(angle), np.sin(angle)]
    gap = stretch_gap_m(
        np.array([[1.05, 0.01]]), np.array([2 * np.pi - 0.01]), path, angle, 2 * np.pi
    )
    assert gap[0] < 0.05


class TurnNorth:
    """A continuous tracker that heads east, then after its fifth reading north."""

    mode = "continuous"
    beta = 1.0
    reference_m = None

    def __init__(self):
        self.state = TrackerState.TRACKING
        self.readings = []

    def _status(self, target):
        return TrackerStatus(self.state, target, self.beta, None, 0.0, 0.0, len(self.readings))

    def start(self):
        return self._status(PositionTarget((10.0, 0.0), False))

    def step(self, m):
        self.readings.append(m)
        if len(self.readings) >= 15:
            self.state = TrackerState.CLOSED
            return self._status(None)
        return self._status(
            PositionTarget((10.0, 0.0) if len(self.readings) < 5 else (0.0, 10.0), False)
        )

    def boundary_points(self):
        return np.empty((0, 2))

    def estimate(self, cfg):
        return None

    def partial_boundary(self):
        return None


def test_a_command_delay_holds_the_old_target_for_that_long():
    m = MissionFile.model_validate({"mission": {"start_m": [0.0, 0.0]}})
    still = SensorTiming(jitter_fraction=0.0, drop_probability=0.0)
    prompt, late = TurnNorth(), TurnNorth()
    simulate(m, field_model=CircularField(), tracker=prompt, timing=still, score=False)
    delayed = SensorTiming(jitter_fraction=0.0, drop_probability=0.0, command_delay_s=0.4)
    simulate(m, field_model=CircularField(), tracker=late, timing=delayed, score=False)
    x = lambda t: [r.xy_m[0] for r in t.readings]  # noqa: E731
    # the same flight until the turn's answer (after the fifth reading, at 1.0 s) ...
    assert x(prompt)[:5] == pytest.approx(x(late)[:5])
    # ... then the delayed vehicle flies east 0.4 s longer: about 0.4 m further east
    assert x(late)[-1] - x(prompt)[-1] == pytest.approx(0.4, abs=0.1)


def test_a_band_widened_by_the_position_accuracy_adds_in_quadrature_across_the_ring():
    from companion.tracking.base import BoundaryEstimate

    ring = circle(2.0, 200)
    banded = BoundaryEstimate(ring, circle(1.9, 200), circle(2.1, 200))  # +/- 0.1 m
    wider = banded.widened(0.2)
    assert np.allclose(wider.half_width_m(), math.hypot(0.1, 0.2))
    assert np.allclose(np.hypot(*(wider.inner_m - CENTRE).T), 2.0 - math.hypot(0.1, 0.2))
    assert np.allclose(np.hypot(*(wider.outer_m - CENTRE).T), 2.0 + math.hypot(0.1, 0.2))
    plain = BoundaryEstimate(ring)  # no band: the field's uncertainty unknown, none made up
    assert plain.widened(0.2) is plain and banded.widened(0.0) is banded
