"""``companion simulate`` writes what a crew opens."""

import csv
import json
import re
from pathlib import Path

import numpy as np
import pytest

from companion.cli import main


def test_simulate_writes_every_output(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["simulate", "missions/paper-scene3.yaml", "--out", str(out), "--seed", "4"]) == 0
    printed = capsys.readouterr().out
    assert "Hausdorff" in printed
    summary = json.loads((out / "summary.json").read_text())
    for key in ("path_length_m", "samples"):
        assert summary[key] > 0
    # the ground truth's scores in a block of their own, never in the polygon's properties
    evaluation = summary["evaluation"]
    for key in ("hausdorff_m", "mean_distance_m", "perimeter_ratio", "true_area_m2"):
        assert evaluation[key] > 0 and key not in summary
    # the region as a crew asks of it first, printed and in the summary
    assert "region: area" in printed
    assert summary["boundary_area_m2"] == pytest.approx(evaluation["true_area_m2"], rel=0.15)
    assert summary["method"] == "adaptive_ekf"
    assert summary["beta"] > 0
    with (out / "boundary_local.csv").open() as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["x_east_m", "y_north_m"]
    ring = np.array(rows[1:], dtype=float)
    assert np.allclose(ring[0], ring[-1])
    geo = json.loads((out / "boundary.geojson").read_text())
    coords = np.array(geo["features"][0]["geometry"]["coordinates"][0])
    # a few metres around the origin in Japan: lon ~136.593, lat ~36.444
    assert np.all(np.abs(coords[:, 0] - 136.593) < 1e-3)
    assert np.all(np.abs(coords[:, 1] - 36.444) < 1e-3)
    assert (out / "mission.png").stat().st_size > 10_000
    assert (
        (out / "path_local.csv")
        .read_text()
        .startswith("t_s,utc,x_east_m,y_north_m,lat_deg,lon_deg,height_m,reading")
    )
    assert "<coordinates>" in (out / "boundary.kml").read_text()


def test_method_override_is_applied(tmp_path):
    out = tmp_path / "det"
    main(["simulate", "missions/paper-scene2.yaml", "--out", str(out), "--method", "deterministic"])
    assert json.loads((out / "summary.json").read_text())["method"] == "deterministic"


def test_second_looks_find_the_lobes_the_loop_cut_off_and_say_so(tmp_path, capsys):
    # the lobes mission's own start: at cruise the loop cuts across the middle and
    # misses two lobes (1.5 m); the band is widest there, and two second looks,
    # flown slower, go round them. The estimate is the level set of every reading
    out = tmp_path / "lobes"
    main(["simulate", "missions/scene-lobes.yaml", "--out", str(out)])
    printed = capsys.readouterr().out
    assert "second looks: 2" in printed
    assert "note: after 2 second looks" in printed
    summary = json.loads((out / "summary.json").read_text())
    look = summary["second_look"]
    assert look["hausdorff_first_pass_m"] > 1.0
    assert summary["evaluation"]["hausdorff_m"] < 0.15
    for stretch in look["stretches"]:
        assert stretch["stretch_band_after_m"] < 0.5 * stretch["stretch_band_before_m"]
    assert summary["estimate_from"] == "level set"
    geo = json.loads((out / "boundary.geojson").read_text())
    assert geo["features"][0]["properties"]["estimate_from"] == "level set"
    assert "second look" in geo["features"][0]["properties"]["estimate_note"]


def test_check_counts_what_the_second_looks_may_add(capsys):
    # the lobes mission (contour, second looks on): the loop alone, then at worst
    # two looks, each half the loop of transit and 1.5 loops at half speed
    assert main(["check", "missions/scene-lobes.yaml"]) == 0
    text = capsys.readouterr().out
    loop = re.search(r"boundary ([\d.]+) m long", text)
    total = re.search(r"estimated flight: (\d+) s", text)
    looks = re.search(r"second looks: up to 2, .* at their longest (\d+) s, fits in", text)
    assert loop and total and looks
    perimeter_m = float(loop.group(1))
    added_s = float(looks.group(1)) - float(total.group(1))
    assert abs(added_s - 2 * (0.5 * perimeter_m + 1.5 * perimeter_m / 0.5)) < 2.0


def test_a_loop_the_budget_cut_short_leaves_the_stretch_it_followed_as_a_line(tmp_path, capsys):
    mission = tmp_path / "short.yaml"
    text = Path("missions/demo.yaml").read_text()
    mission.write_text(text.replace("  threshold: start", "  threshold: start\n  time_budget_s: 8"))
    out = tmp_path / "short"
    assert main(["simulate", str(mission), "--out", str(out)]) == 3  # no estimate: aborted
    printed = capsys.readouterr().out
    assert "no closed boundary: boundary_partial.geojson holds the" in printed
    assert not (out / "boundary.geojson").exists()  # that file is always a closed region
    assert "<LineString><coordinates>" in (out / "boundary_partial.kml").read_text()
    geo = json.loads((out / "boundary_partial.geojson").read_text())
    (feature,) = geo["features"]
    assert feature["geometry"]["type"] == "LineString"
    assert feature["properties"]["closed"] is False
    assert feature["properties"]["status"] == "budget_exhausted"
    with (out / "boundary_partial_local.csv").open() as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["x_east_m", "y_north_m", "band_half_width_m"]
    line = np.array(rows[1:], dtype=float)
    assert len(line) == len(feature["geometry"]["coordinates"]) > 20
    assert np.all(line[:, 2] > 0)
    summary = json.loads((out / "summary.json").read_text())
    length_m = np.hypot(*np.diff(line[:, :2], axis=0).T).sum()
    assert summary["partial_boundary_length_m"] == pytest.approx(length_m, rel=1e-3)
    assert 3.0 < length_m < summary["path_length_m"]
