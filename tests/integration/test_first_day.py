"""A crew's first day (issue 22): the mistakes around a mission, each met with a clear outcome.

A hotspot of one Gaussian (Poisson counts, 1,000 counts at its boundary,
10,000 at its peak), a circular geofence, the vehicle's home off to one
side. Scaled down from the issue's 40 m to about 8 m across so that each
flight, in memory against the fake PX4, takes seconds: the mistakes do not
depend on the scale.
"""

from __future__ import annotations

import asyncio
import json
import math
import re
from pathlib import Path
from typing import Any

import pytest
from harness import Flight, fly_in_memory, merge, write_mission

import companion.mission.runner as runner_module
from companion.cli import main
from companion.config import load_mission
from companion.flight import check, outcome_exit_code
from companion.mission.flight_outputs import write_flight_outputs
from companion.tracking import ContourTracker, Measurement, TrackerState
from fakeautopilot.modes import Flavour

SIGMA_M = 2.0
HOTSPOT: dict[str, Any] = {
    "origin": {"lat_deg": 37.4211, "lon_deg": 141.0328, "alt_m": 0.0},
    "mission": {
        "start_m": [SIGMA_M * math.sqrt(2 * math.log(10)), 0.0],  # on the 1,000 count line
        "threshold": 1000,
        "altitude_m": 3.0,
        "cruise_speed_m_s": 1.0,
        "geofence": {"kind": "circle", "center_m": [0.0, 0.0], "radius_m": 12.0},
        "tracker": {"method": "contour"},
    },
    "sim": {
        "field": {
            # peak N r^2 / (2 sigma^2) = 10,000 counts in the 0.25 m disk
            "particles": int(1e4 * 2 * SIGMA_M**2 / 0.25**2),
            "sensing_radius_m": 0.25,
            "components": [
                {"weight": 1.0, "mean_m": [0.0, 0.0], "cov_m2": [[4.0, 0.0], [0.0, 4.0]]}
            ],
            "noise": {"kind": "poisson"},
        },
        "vehicle": {"home_m": [-6.0, -6.0]},
    },
}
BACKGROUND = {"mission": {"start_m": [11.0, 0.0]}}  # inside the fence, far from the hotspot
OVER_PEAK = {"mission": {"threshold": 20000}}


def _fly(directory: Path, overrides: dict[str, Any] | None = None) -> Flight:
    path = write_mission(directory, merge(HOTSPOT, overrides or {}), base="demo.yaml")
    return asyncio.run(fly_in_memory(path, Flavour.PX4, out=directory))


@pytest.fixture(scope="module")
def hotspot(tmp_path_factory: pytest.TempPathFactory) -> Flight:
    return _fly(tmp_path_factory.mktemp("hotspot"))


def test_a_start_that_reads_background_ends_no_region_at_once_and_flies_home(
    tmp_path: Path,
) -> None:
    flight = _fly(tmp_path, BACKGROUND)
    outcome = flight.outcome
    assert outcome.label == "no_region" and outcome_exit_code(outcome) == 3
    assert outcome.status is not None and "background" in outcome.status.message
    assert len(outcome.path) < 30  # the probe round the start, not a hover at the fence
    assert outcome.counters["geofence_clamps"] == 0
    assert not flight.fake.vehicle.armed  # home and landed
    high = outcome.summary()["highest_reading"]
    assert high["value"] <= 1 and high["x_east_m"] == pytest.approx(11.0, abs=1.0)


def test_a_search_held_back_at_the_fence_ends_on_time_not_on_the_battery() -> None:
    # the vehicle is held where it is (a target the geofence moves inside): it flies no
    # path, so the search's length never runs out; its time does
    from companion.config import ContourConfig

    cfg = ContourConfig()
    tracker = ContourTracker(cfg, start_m=(0.0, 0.0), beta=1000.0, speed_m_s=1.0)
    tracker.start()
    t, status = 0.0, None
    for k in range(6000):
        t = 0.2 * k
        ring = 0.3 * min(k, 30) / 30  # the probe's circle, then stuck
        xy = (-0.3 + ring * math.cos(k), ring * math.sin(k)) if k < 30 else (0.1, 0.0)
        status = tracker.step(Measurement(t, xy, 100.0 + 50.0 * xy[0]))
        if status.state.terminal:
            break
    assert status is not None and status.state is TrackerState.NO_REGION
    assert "held back" in status.message
    assert t <= 3.0 * cfg.search_max_m / 1.0 + 30.0


def test_a_threshold_over_the_peak_is_warned_and_ends_no_region_with_the_highest_reading(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = write_mission(tmp_path / "m", merge(HOTSPOT, OVER_PEAK), base="demo.yaml")
    text = check(load_mission(path))
    assert "warning: mission.threshold 20000 is over the field's peak" in text
    flight = _fly(tmp_path / "f", OVER_PEAK)
    assert flight.outcome.label == "no_region" and outcome_exit_code(flight.outcome) == 3
    summary, _ = write_flight_outputs(tmp_path / "out", flight.mission, flight.outcome)
    from companion.cli import quality_lines

    (line,) = [x for x in quality_lines(summary) if x.startswith("highest reading")]
    value = float(re.search(r"highest reading: ([\d.]+) counts", line).group(1))  # type: ignore[union-attr]
    assert 5000 < value < 20000 and "beta 20000" in line


def test_check_prices_transit_from_home_and_warns_of_a_speed_over_the_vehicles_limit(
    tmp_path: Path,
) -> None:
    fast = {"mission": {"cruise_speed_m_s": 3.0}}
    path = write_mission(tmp_path, merge(HOTSPOT, fast), base="demo.yaml")
    text = check(load_mission(path))
    assert "from the simulated vehicle's home (-6.0, -6.0)" in text
    transit = float(re.search(r"transit to the start: about (\d+) s", text).group(1))  # type: ignore[union-attr]
    start = HOTSPOT["mission"]["start_m"]
    assert transit == pytest.approx(math.dist(start, (-6.0, -6.0)) / 1.5, abs=1.0)  # at 1.5 m/s
    assert "warning: mission.cruise_speed_m_s 3 is over the simulated vehicle's limit" in text
    assert "# resolved mission" not in text  # the YAML only with --resolved
    assert "# resolved mission" in check(load_mission(path), resolved=True)


def test_the_loop_fraction_never_goes_back_and_pauses_say_what_they_wait_for(
    hotspot: Flight,
) -> None:
    fractions = [
        int(found.group(1))
        for line in hotspot.lines
        if (found := re.search(r"\] loop +(\d+) %", line)) is not None
    ]
    assert len(fractions) > 5 and fractions == sorted(fractions), fractions
    doing = [line.split("] ", 1)[1].split(",")[0] for line in hotspot.lines if line[:1] == "["]
    assert "flying to the start" in doing and any(d.startswith("going home") for d in doing)
    assert not any(d.startswith("loop") for d in doing[: doing.index("flying to the start")])


def test_the_outputs_say_what_where_when_by_what_and_keep_the_truth_apart(
    hotspot: Flight, tmp_path: Path
) -> None:
    from fakeautopilot.field import RadiationField

    assert hotspot.outcome.label == "done", hotspot.outcome.events
    the_field = RadiationField.from_config(hotspot.mission.sim.field)
    truth = the_field.truth_boundary(1000.0, near_m=hotspot.mission.mission.start_m)
    write_flight_outputs(tmp_path, hotspot.mission, hotspot.outcome, truth_m=truth)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["mission_name"] == "mission"  # the file's name: write_mission's
    assert summary["site"] == {"lat_deg": 37.4211, "lon_deg": 141.0328, "alt_m": 0.0}
    assert summary["threshold"] == {"value": 1000.0, "units": "counts"}
    assert summary["isoline_version"] not in ("", None)
    assert re.match(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\+00:00", summary["utc_start"])
    assert summary["utc_end"] >= summary["utc_start"]
    assert "hausdorff_m" in summary["evaluation"] and "hausdorff_m" not in summary
    assert summary["home_m"] == pytest.approx([-6.0, -6.0], abs=0.5)
    geo = json.loads((tmp_path / "boundary.geojson").read_text())
    estimate, *band = geo["features"]
    props = estimate["properties"]
    for key in ("mission_name", "utc_start", "utc_end", "isoline_version", "threshold_units"):
        assert props[key] == summary[key] if key in summary else props[key]
    assert props["threshold_value"] == 1000.0
    assert not {"hausdorff_m", "true_area_m2", "mean_distance_m", "evaluation"} & set(props)
    assert [f["properties"]["role"] for f in band] == ["band_inner", "band_outer"]
    assert all("2-sigma band" in f["properties"]["description"] for f in band)
    header, first = (tmp_path / "path_local.csv").read_text().splitlines()[:2]
    assert header == "t_s,utc,x_east_m,y_north_m,lat_deg,lon_deg,height_m,reading"
    row = dict(zip(header.split(","), first.split(","), strict=True))
    assert float(row["lat_deg"]) == pytest.approx(37.4211, abs=1e-3)
    assert float(row["lon_deg"]) == pytest.approx(141.0328, abs=1e-3)
    assert row["utc"].endswith("+00:00") and float(row["t_s"]) > 0
    assert float(row["height_m"]) == pytest.approx(3.0, abs=0.5)


def test_the_map_draws_the_geofence_and_home(
    hotspot: Flight, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import companion.outputs as outputs

    drawn: dict[str, Any] = {}
    monkeypatch.setattr(outputs, "plot_mission", lambda png, **kw: drawn.update(kw))
    write_flight_outputs(tmp_path, hotspot.mission, hotspot.outcome)
    assert drawn["fence_m"] is not None and len(drawn["fence_m"]) > 100
    radius = [math.hypot(x, y) for x, y in drawn["fence_m"]]
    assert min(radius) == pytest.approx(12.0) and max(radius) == pytest.approx(12.0)
    assert drawn["home_m"] == pytest.approx((-6.0, -6.0), abs=0.5)


def test_a_link_on_which_no_autopilot_speaks_exits_2_and_writes_only_that(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import socket

    monkeypatch.setattr(runner_module, "_CONNECT_TIMEOUT_S", 1.0)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as free:
        free.bind(("127.0.0.1", 0))
        port = free.getsockname()[1]
    path = write_mission(tmp_path, HOTSPOT, base="demo.yaml")
    out = tmp_path / "out"
    argv = ["fly", str(path), "--connect", f"udpin:127.0.0.1:{port}", "--out", str(out)]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: --connect: no autopilot heartbeat")
    assert sorted(p.name for p in out.iterdir()) == ["summary.json"]
    assert json.loads((out / "summary.json").read_text())["outcome"] == "no_link"


def test_the_flight_says_the_speed_it_will_fly(hotspot: Flight, tmp_path: Path) -> None:
    assert "speed: cruise 1 m/s (the autopilot's MPC_XY_VEL_MAX: 1.5)" in hotspot.lines
    fast = _fly(tmp_path, {"mission": {"cruise_speed_m_s": 3.0}})
    assert (
        "speed: cruise 3 m/s is over the autopilot's MPC_XY_VEL_MAX of 1.5 m/s: "
        "the vehicle flies at 1.5 m/s"
    ) in fast.lines


def test_an_aerial_detector_without_a_noise_kind_counts_photons(tmp_path: Path) -> None:
    """Issue 33's first day: ``sim.detector: {model: aerial}`` without ``noise`` once passed
    ``check`` and then killed ``demo`` with a traceback (its resolved mission said
    ``particles``, which the fake refuses). Poisson is the aerial detector's own."""
    import yaml

    from companion.config import load_sim_mission

    missions = Path(__file__).resolve().parents[2] / "missions"
    data = yaml.safe_load((missions / "field-hotspot.yaml").read_text())
    del data["sim"]["field"]["noise"]
    data["sim"]["field"]["raster"]["path"] = str(missions / data["sim"]["field"]["raster"]["path"])
    path = tmp_path / "mission.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    assert load_mission(path).sim.field.noise.kind == "poisson"
    assert load_sim_mission(path).sim.field.noise.kind == "poisson"


def test_a_fake_autopilot_that_will_not_start_is_an_error_not_a_traceback(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import subprocess
    import sys

    from companion.errors import FakeAutopilotFailed
    from companion.flight.fake_process import wait_until_serving

    log = tmp_path / "fake.log"
    with log.open("wb") as fh:
        child = subprocess.Popen(
            [sys.executable, "-c", "import sys; print('fakeautopilot: no'); sys.exit(2)"],
            stdout=fh,
            stderr=subprocess.STDOUT,
        )
        child.wait()
    with pytest.raises(FakeAutopilotFailed, match=r"exited with 2: fakeautopilot: no"):
        wait_until_serving(child, log)
