"""The deliverables say what they are (issue 33, item 5): the threshold as the crew gave it,
which line the polygon is, and how its band was made, in summary.json, the GeoJSON, the KML
and the closing lines."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from companion.config import Origin
from companion.line_description import (
    LineFacts,
    band_description,
    closing_lines,
    line_description,
)
from companion.outputs import write_outputs

AERIAL = LineFacts(None, 30.0, "0.23 uSv/h", aerial=True)
KML = "{http://www.opengis.net/kml/2.2}"


def test_the_ground_models_line_says_it_is_the_grounds_and_the_followers_says_it_is_seen():
    ground = line_description(LineFacts("ground model", 30.0, "0.23 uSv/h", aerial=True))
    assert ground == "ground, at 1 m, from readings at 30 m, footprint modelled"
    for how in ("fit", "level set", "map"):
        seen = line_description(LineFacts(how, 40.0, "0.23 uSv/h", aerial=True))
        assert seen.startswith("as seen from 40 m") and "not modelled" in seen
        assert "0.23 uSv/h line lies apart" in seen
    plain = line_description(LineFacts("fit", 5.0, None, aerial=False))
    assert plain == "the isoline of the readings, as read"


def test_the_band_says_what_made_it_and_the_position_share():
    assert "ground model's posterior" in band_description("ground model", 2.0, None)
    assert "kriged map" in band_description("map", 2.0, None)
    widened = band_description("level set", 2.0, 1.0)
    assert widened.startswith("+/- 2 sigma of the field model's") and "1.00 m" in widened
    assert band_description(None, 2.0, 1.0) == "no band: this tracker gives none"


def _write(tmp_path: Path, estimate_from: str, band: bool = False) -> tuple[dict, dict, ET.Element]:
    t = np.linspace(0.0, 2.0 * np.pi, 60)
    ring = np.c_[300.0 * np.cos(t), 200.0 * np.sin(t)]
    summary = {"beta": 94.63, "estimate_from": estimate_from, "position_accuracy_m": 1.0,
               "boundary_area_m2": 1.0, "samples": 3}  # fmt: skip
    write_outputs(
        tmp_path,
        origin=Origin(lat_deg=37.52, lon_deg=140.92, alt_m=200.0),
        summary=summary,
        path=[(0.0, 0.0, 90.0), (1.0, 0.0, 95.0), (2.0, 0.0, 99.0)],
        estimate_m=ring,
        band_m=(0.9 * ring, 1.1 * ring) if band else None,
        units="cps",
        line_facts=AERIAL,
    )
    written = json.loads((tmp_path / "summary.json").read_text())
    props = json.loads((tmp_path / "boundary.geojson").read_text())["features"][0]["properties"]
    kml = ET.parse(tmp_path / "boundary.kml").getroot()
    return written, props, kml


def test_summary_geojson_and_kml_carry_the_crews_threshold_and_the_line(tmp_path: Path):
    written, props, kml = _write(tmp_path, "ground model")
    given = "0.23 uSv/h at 1 m (94.63 cps at 30 m)"
    assert written["threshold_given"] == props["threshold_given"] == given
    assert written["threshold"] == {"value": 94.63, "units": "cps"}  # as it was
    assert props["threshold_value"] == 94.63 and props["threshold_units"] == "cps"
    line = "ground, at 1 m, from readings at 30 m, footprint modelled"
    assert written["boundary_line"] == props["boundary_line"] == line
    assert "posterior" in props["band_description"] and "1.00 m" in props["band_description"]
    placemark = kml.find(f"{KML}Document/{KML}Placemark")
    assert placemark is not None
    description = placemark.findtext(f"{KML}description")
    assert description == f"{line}; threshold {given}"
    data = {d.get("name"): d.findtext(f"{KML}value") for d in placemark.iter(f"{KML}Data")}
    assert data["threshold_given"] == given and data["boundary_line"] == line


def test_the_closing_lines_say_the_same(tmp_path: Path):
    written, _, _ = _write(tmp_path, "level set")
    lines = closing_lines(written)
    assert lines[0].startswith("boundary: as seen from 30 m")
    assert lines[1] == "threshold: 0.23 uSv/h at 1 m (94.63 cps at 30 m)"
    assert lines[2].startswith("band made: +/- 2 sigma of the field model's")


def test_the_bands_rings_say_which_line_they_are_the_band_of(tmp_path: Path):
    _write(tmp_path, "level set", band=True)
    features = json.loads((tmp_path / "boundary.geojson").read_text())["features"]
    estimate, inner, outer = (f["properties"] for f in features)
    for ring in (inner, outer):
        assert ring["boundary_line"] == estimate["boundary_line"]
        assert ring["band_description"] == estimate["band_description"]
        assert ring["boundary_line"].startswith("as seen from 30 m")
