"""Plan the height before the flight (issue 33, item 4): ``companion check`` prints the
footprint's offset between the line seen and the ground's, the band it expects, whether the
counts hold the boundary, and the height that meets ``mission.ground_accuracy_m``."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
import yaml

from companion.config import ConfigError, load_mission
from companion.flight import check
from companion.flight.height_plan import (
    counts_hold,
    footprint_fwhm_m,
    height_figures,
    planned_height,
)
from companion.tracking.ground import DetectorKernel

ROOT = Path(__file__).resolve().parents[2]
HOTSPOT = ROOT / "missions" / "field-hotspot.yaml"


def _hotspot(**mission: Any) -> Any:
    raw = yaml.safe_load(HOTSPOT.read_text())
    raw["mission"].update(mission)
    return load_mission(HOTSPOT, raw)


def test_the_footprint_widens_with_height_about_twice_it():
    widths = [footprint_fwhm_m(DetectorKernel(1400.0, 20.0, 0.00943, h)) for h in (10, 30, 90)]
    assert widths == sorted(widths)
    for h, w in zip((10, 30, 90), widths, strict=True):
        assert 1.5 * h < w < 2.0 * h  # 2 h without air; the air's attenuation narrows it


def test_check_prints_the_offset_measured_on_the_field_and_the_band_it_expects():
    mission = _hotspot()
    here = height_figures(mission, 30.0)
    assert here is not None and here.from_field
    # the hotspot's line seen from 30 m against its ground's (issue 33: 0.15-0.2 R_eq)
    assert 15.0 < here.offset_hausdorff_m < 25.0 and here.offset_mean_m < here.offset_hausdorff_m
    # the counts' band: the follower flew a field band of +/- 6.5 m here (issue 33)
    assert here.band_m is not None and 3.0 < here.band_m < 8.0
    text = check(mission)
    seen = f"the line seen lies off the ground's 0.23 uSv/h line by {here.offset_hausdorff_m:.1f}"
    assert seen in text
    assert "(measured: the file's sim.field" in text and "band expected: +/- " in text
    assert "an estimate from the counts alone" in text and "no sim.field" not in text


def test_lower_is_closer_and_the_planned_height_meets_the_accuracy_above_the_clearance():
    mission = _hotspot(ground_accuracy_m=20.0, min_altitude_m=15.0)
    errors = [height_figures(mission, h).seen_error_m for h in (15.0, 30.0, 60.0)]  # type: ignore[union-attr]
    assert errors == sorted(errors)
    plan = planned_height(mission)
    assert plan is not None and plan.height_m is not None
    assert plan.height_m >= 15.0
    assert height_figures(mission, plan.height_m).seen_error_m <= 20.0  # type: ignore[union-attr]
    assert height_figures(mission, plan.height_m + 5.0).seen_error_m > 20.0  # type: ignore[union-attr]
    text = check(mission)
    assert f"is met by the line seen from at most {plan.height_m:g} m" in text
    assert "warning: mission.altitude_m 30 is over the" in text


def test_an_accuracy_no_height_over_the_clearance_meets_is_warned():
    text = check(_hotspot(ground_accuracy_m=5.0, min_altitude_m=15.0))
    assert "warning: mission.ground_accuracy_m 5: no height at or above min_altitude_m 15" in text


def test_a_small_probe_cannot_hold_the_boundary_and_check_says_how_fast_it_may_fly(
    tmp_path: Path,
):
    raw = yaml.safe_load(HOTSPOT.read_text())
    raw["sensor"]["calibration"] = {"cps_per_uSv_h": 50.0, "background_cps": 1.0}
    del raw["sim"]
    path = tmp_path / "radiacode.yaml"
    path.write_text(yaml.safe_dump(raw))
    mission = load_mission(path)
    here = height_figures(mission, 30.0)
    assert here is not None and not here.from_field
    ok, need_s, fastest_m_s = counts_hold(here, 5.0)
    assert not ok and need_s > 20.0 and fastest_m_s < 2.0
    text = check(mission)
    assert "the file has no sim.field to measure the offset on" in text
    assert "a figure from the kernel alone" in text
    assert "warning: the counts at 30 m cannot hold the boundary" in text
    assert "RadiaCode-class probe reads 30-77 cps per uSv/h" in text
    # the NaI of the bundled missions holds it
    assert counts_hold(height_figures(_hotspot(), 30.0), 5.0)[0]  # type: ignore[arg-type]


def test_the_new_keys_are_validated():
    with pytest.raises(ConfigError, match="altitude_m 30 is under min_altitude_m 40"):
        _hotspot(min_altitude_m=40.0)
    with pytest.raises(ConfigError, match="ground_accuracy_m"):
        _hotspot(ground_accuracy_m=0.0)
    demo = ROOT / "missions" / "demo.yaml"
    raw = yaml.safe_load(demo.read_text())
    raw["mission"]["ground_accuracy_m"] = 1.0
    with pytest.raises(ConfigError, match="needs a dose-rate threshold"):
        load_mission(demo, raw)


def test_a_mission_at_the_papers_scale_prints_no_footprint():
    assert "footprint" not in check(load_mission(ROOT / "missions" / "demo.yaml"))
