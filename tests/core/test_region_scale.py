"""The mission's scale from its simulated region (issue 33, item 6): without
``mission.scale_m`` a field-scale mission takes a third of its region's width, not the
readings' spacing over the paper's; a derived scale far from it is warned of."""

from __future__ import annotations

from pathlib import Path

import yaml

from companion.config import load_mission
from companion.flight import check, scale_warning, scaled_to_region

ROOT = Path(__file__).resolve().parents[2]


def _without_scale(tmp_path: Path, name: str, **mission: float) -> Path:
    raw = yaml.safe_load((ROOT / "missions" / name).read_text())
    raw["mission"].pop("scale_m", None)
    raw["mission"].update(mission)
    raster = raw.get("sim", {}).get("field", {}).get("raster")
    if raster is not None:
        raster["path"] = str(ROOT / "missions" / raster["path"])
    path = tmp_path / name
    path.write_text(yaml.safe_dump(raw))
    return path


def test_a_field_mission_without_scale_m_takes_a_third_of_its_regions_width(tmp_path):
    path = _without_scale(tmp_path, "field-hotspot.yaml")
    spaced = load_mission(path)
    assert spaced.mission.scale_m == 25.0  # 5 m between readings over the paper's 0.2 m
    scaled = scaled_to_region(path, spaced)
    # the file's own scale_m, 100, is "about a third of the region's width"
    assert 80.0 < scaled.mission.scale_m < 110.0  # type: ignore[operator]
    assert scaled.mission.tracker.contour.lookahead_m == scaled.mission.scale_m
    assert "a third of the simulated region's" in scaled.scale_why
    assert scale_warning(scaled) is None
    text = check(scaled)
    assert "a third of the simulated region's" in text and "warning: mission.scale_m" not in text


def test_a_given_scale_and_the_papers_scale_are_kept(tmp_path):
    given = load_mission(ROOT / "missions" / "field-hotspot.yaml")
    assert scaled_to_region(ROOT / "missions" / "field-hotspot.yaml", given) is given
    demo = load_mission(ROOT / "missions" / "demo.yaml")
    assert scaled_to_region(ROOT / "missions" / "demo.yaml", demo) is demo
    assert scale_warning(demo) is None


def test_a_derived_scale_far_from_the_regions_is_warned_of(tmp_path):
    # the paper's scene 2, 3 m across, flown at 5 m/s with a reading a second: s 25 m
    path = _without_scale(tmp_path, "demo.yaml", cruise_speed_m_s=5.0)
    raw = yaml.safe_load(path.read_text())
    raw.setdefault("sensor", {})["rate_hz"] = 1.0
    path.write_text(yaml.safe_dump(raw))
    mission = scaled_to_region(path, load_mission(path))  # a disk field: not derived from it
    assert mission.mission.scale_m == 25.0
    warning = scale_warning(mission)
    assert warning is not None and "far from a third of the simulated region's" in warning
    assert f"warning: {warning}" in check(mission)
