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
    from fakeautopilot.config import FieldConfig

    missing = [p for p in key_paths(FieldConfig, "sim.field.") if f"`{p}`" not in text]
    assert not missing, f"docs/missions.md lacks {missing}"


def test_the_simulator_keys_are_in_the_reference():
    from fakeautopilot.faults import FaultsConfig
    from fakeautopilot.vehicle_config import VehicleConfig

    text = Path("docs/missions.md").read_text()
    paths = [*key_paths(VehicleConfig, "sim.vehicle."), *key_paths(FaultsConfig, "sim.faults.")]
    missing = [p for p in paths if f"`{p}`" not in text]
    assert not missing, f"docs/missions.md lacks {missing}"
