"""``companion simulate`` writes what a crew opens."""

import csv
import json

import numpy as np

from companion.cli import main


def test_simulate_writes_every_output(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["simulate", "missions/paper-scene3.yaml", "--out", str(out), "--seed", "4"]) == 0
    printed = capsys.readouterr().out
    assert "Hausdorff" in printed
    summary = json.loads((out / "summary.json").read_text())
    for key in ("hausdorff_m", "mean_distance_m", "path_length_m", "samples", "perimeter_ratio"):
        assert summary[key] > 0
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
    assert (out / "path_local.csv").read_text().startswith("x_east_m,y_north_m,reading")
    assert "<coordinates>" in (out / "boundary.kml").read_text()


def test_method_override_is_applied(tmp_path):
    out = tmp_path / "det"
    main(["simulate", "missions/paper-scene2.yaml", "--out", str(out), "--method", "deterministic"])
    assert json.loads((out / "summary.json").read_text())["method"] == "deterministic"


def test_an_estimate_from_the_field_models_level_set_says_so(tmp_path, capsys):
    # the lobes mission's own start: the vehicle cuts across the middle, and the
    # fit through its points crosses itself, so the estimate is the level set
    out = tmp_path / "lobes"
    main(["simulate", "missions/scene-lobes.yaml", "--out", str(out)])
    assert "note: the closed fit crossed itself" in capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    assert summary["estimate_from"] == "level set"
    geo = json.loads((out / "boundary.geojson").read_text())
    assert geo["features"][0]["properties"]["estimate_from"] == "level set"
    assert "crossed itself" in geo["features"][0]["properties"]["estimate_note"]
