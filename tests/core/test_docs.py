"""docs/missions.md documents every key the companion reads."""

from pathlib import Path

from pydantic import BaseModel

from companion.config import MissionFile


def key_paths(model: type[BaseModel], prefix: str = ""):
    for name, info in model.model_fields.items():
        path = prefix + name
        ann = info.annotation
        if isinstance(ann, type) and issubclass(ann, BaseModel) and path != "sim":
            yield from key_paths(ann, path + ".")
        elif path != "sim":
            yield path


def test_every_mission_key_is_in_the_reference():
    text = Path("docs/missions.md").read_text()
    missing = [p for p in key_paths(MissionFile) if f"`{p}`" not in text]
    assert not missing, f"docs/missions.md lacks {missing}"


def test_the_field_keys_are_in_the_reference():
    text = Path("docs/missions.md").read_text()
    from companion.config import FieldConfig

    missing = [p for p in key_paths(FieldConfig, "sim.field.") if f"`{p}`" not in text]
    assert not missing, f"docs/missions.md lacks {missing}"


def test_the_simulator_keys_are_in_the_reference():
    from companion.config import FaultsConfig, VehicleConfig

    text = Path("docs/missions.md").read_text()
    paths = [*key_paths(VehicleConfig, "sim.vehicle."), *key_paths(FaultsConfig, "sim.faults.")]
    missing = [p for p in paths if f"`{p}`" not in text]
    assert not missing, f"docs/missions.md lacks {missing}"


def test_the_readmes_first_survey_is_a_valid_mission_that_check_prices_as_written(tmp_path):
    """README's walkthrough: the blank-file mission, then with its rehearsal's sim section."""
    import re
    import textwrap

    import yaml

    from companion.config import load_mission
    from companion.flight import check

    text = Path("README.md").read_text()
    section = text[text.index("## A first survey") : text.index("## Simulation and benchmarks")]
    blocks = [textwrap.dedent(b) for b in re.findall(r"```yaml\n(.*?)```", section, re.S)]
    site, rehearsal = blocks
    path = tmp_path / "yard.yaml"
    path.write_text(site)
    first = check(load_mission(path))
    assert "mission yard-hotspot: contour, threshold 1000 counts" in first
    assert "unknown until flown" in first and "warning" not in first
    path.write_text(site + rehearsal)
    mission = load_mission(path)
    assert mission.sim.vehicle.home_m == (-6.0, -6.0)
    priced = check(mission)
    found = re.search(r"estimated flight: (\d+) s", priced)
    assert found is not None and "prices the loop too: 90 s, or 76 s" in section
    assert abs(int(found.group(1)) - 90) <= 2, priced
    assert "flies none: 76 s" in priced, priced
    assert yaml.safe_load(site)["name"] == "yard-hotspot"
