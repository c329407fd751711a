"""Mission files: every bundled one loads; bad ones name the file and the field."""

from pathlib import Path

import pytest

from companion.cli import main
from companion.config import ConfigError, load_mission

MISSIONS = sorted(Path("missions").glob("*.yaml"))


def test_there_are_bundled_missions():
    assert {"paper-scene1.yaml", "paper-scene2.yaml", "paper-scene3.yaml"} <= {
        p.name for p in MISSIONS
    }


@pytest.mark.parametrize("path", MISSIONS, ids=lambda p: p.name)
def test_every_mission_file_loads(path):
    mission = load_mission(path)
    assert mission.sim.field.components or mission.sim.field.raster is not None


def write(tmp_path, text):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    return path


def test_an_unknown_key_names_the_file_and_the_field(tmp_path):
    path = write(tmp_path, "mission:\n  start_m: [1, 2]\n  tracker: {method: adaptive, kp: 1}\n")
    with pytest.raises(ConfigError) as info:
        load_mission(path)
    assert str(info.value) == f"{path}: mission.tracker.kp: unknown key"


def test_an_invalid_value_names_the_file_and_the_field(tmp_path):
    path = write(tmp_path, "mission:\n  start_m: [1, 2]\n  tracker: {kp_m: -1}\n")
    with pytest.raises(ConfigError, match=r"bad.yaml: mission.tracker.kp_m: .*greater than 0"):
        load_mission(path)


def test_a_covariance_that_is_not_positive_definite_is_refused(tmp_path):
    text = (
        "mission: {start_m: [0, 0]}\nsim:\n  field:\n    components:\n"
        "      - {mean_m: [0, 0], cov_m2: [[1, 2], [2, 1]]}\n"
    )
    with pytest.raises(ConfigError, match=r"sim.field.components.0.cov_m2: must be positive"):
        load_mission(write(tmp_path, text))


@pytest.mark.parametrize(
    ("text", "field"),
    [
        ("mission:\n  start_m: [.nan, 2]\n", "mission.start_m.0"),
        ("mission:\n  start_m: [1, 2]\n  threshold: .inf\n", "mission.threshold"),
        ("mission:\n  start_m: [1, 2]\nsim: {vehicle: {max_speed_horizontal_m_s: .inf}}\n",
         "sim.vehicle.max_speed_horizontal_m_s"),
    ],
)  # fmt: skip
def test_a_number_that_is_not_finite_is_refused(tmp_path, text, field):
    """YAML's .nan and .inf parse as floats; no field of a mission means either."""
    with pytest.raises(ConfigError, match=rf"bad.yaml: {field}.*finite number"):
        load_mission(write(tmp_path, text))


@pytest.mark.parametrize("name", ["start_m", "reference_point_m"])
def test_a_start_or_reference_outside_the_geofence_is_refused(tmp_path, name):
    """The runner clamps every target to the fence: a start outside it is never reached."""
    points = {"start_m": [1, 2], name: [30, 2]}  # the one named is outside, any other inside
    text = "mission:\n" + "".join(f"  {key}: {xy}\n" for key, xy in points.items())
    text += "  geofence: {kind: polygon, vertices_m: [[-5, -5], [5, -5], [5, 5], [-5, 5]]}\n"
    with pytest.raises(ConfigError, match=rf"bad.yaml: mission: {name} \(30.0, 2.0\) is outside"):
        load_mission(write(tmp_path, text))


def test_a_threshold_at_the_log_models_floor_is_refused_where_it_is_used(tmp_path):
    """ln max(z, 1): at beta <= 1 count every empty reading sits on the boundary."""
    text = "mission:\n  start_m: [1, 2]\n  threshold: 1\n  tracker: {method: %s}\n"
    with pytest.raises(ConfigError, match=r"mission: threshold 1 is at or under 1 count"):
        load_mission(write(tmp_path, text % "contour"))
    assert load_mission(write(tmp_path, text % "adaptive")).mission.threshold == 1.0


def test_a_missing_required_key_and_bad_yaml_are_named(tmp_path):
    with pytest.raises(ConfigError, match=r"bad.yaml: mission: Field required"):
        load_mission(write(tmp_path, "origin: {lat_deg: 1, lon_deg: 2}\n"))
    with pytest.raises(ConfigError, match=r"bad.yaml: not valid YAML"):
        load_mission(write(tmp_path, "mission: [unclosed\n"))


def test_cli_exits_2_with_the_message_on_a_bad_file(tmp_path, capsys):
    path = write(tmp_path, "mission: {start_m: [1, 2], threshold: -3}\n")
    assert main(["simulate", str(path), "--out", str(tmp_path / "out")]) == 2
    assert "bad.yaml: mission: threshold must be > 0" in capsys.readouterr().err
