"""Who may import whom: the mission file's one home (issue 20) and the layers (issue 35).

The companion owns the schema (``companion.config``). The fake autopilot reads
a mission through it and imports nothing else of the companion; the flying
code (``companion/mission``, ``companion/tracking``) and the schema itself
import nothing of the simulator.

The companion's parts stand in layers, and a part imports only from its own
layer or those below it (:data:`LAYERS`, lowest first): the crew's files
(``outputs``) never reach back into the runner that fills them, nor the
runner into the commands that start it. Of the companion only the offline
simulation and the sweep's random starts reach the simulator; the CLI catches
the simulator's error through the schema's own type.
"""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _imports(path: Path) -> set[str]:
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
    return names


def _files(folder: str) -> list[Path]:
    return sorted((ROOT / folder).rglob("*.py"))


@pytest.mark.parametrize("folder", ["companion/mission", "companion/tracking", "companion/config"])
def test_the_flying_code_and_the_schema_import_nothing_of_the_simulator(folder):
    offenders = {
        str(path.relative_to(ROOT)): sorted(
            n for n in _imports(path) if n.startswith("fakeautopilot")
        )
        for path in _files(folder)
    }
    assert {k: v for k, v in offenders.items() if v} == {}


def test_the_fake_imports_only_the_schema_of_the_companion():
    offenders = {
        str(path.relative_to(ROOT)): sorted(
            n
            for n in _imports(path)
            if n.startswith("companion") and not n.startswith("companion.config")
        )
        for path in _files("fakeautopilot")
    }
    assert {k: v for k, v in offenders.items() if v} == {}


def test_the_schema_imports_nothing_else_of_the_companion():
    offenders = {
        str(path.relative_to(ROOT)): sorted(
            n
            for n in _imports(path)
            if n.startswith("companion") and not n.startswith("companion.config")
        )
        for path in _files("companion/config")
    }
    assert {k: v for k, v in offenders.items() if v} == {}


# lowest first; a part is companion/NAME(.py) or a package
LAYERS: list[set[str]] = [
    {"errors", "config"},  # the mission file's schema, the exception tree
    # the pure core; the MAVLink link; the detector's sources
    {"evaluation", "estimation", "tracking", "mavlink", "sensors"},
    # the crew's files, what their line is in words, and the live page
    {"outputs", "line_description", "qgc_plan", "live"},
    {"mission", "simulation"},  # the mission runner; the offline flight
    {"flight", "sweep"},  # the commands
    {"cli"},
]
LAYER_OF = {part: i for i, layer in enumerate(LAYERS) for part in layer}
REACH_THE_SIMULATOR = {"companion/simulation.py", "companion/sweep/tasks.py"}


def _part(module: str) -> str:
    return module.split(".")[1]


def test_every_part_of_the_companion_has_a_layer():
    parts = {p.stem for p in (ROOT / "companion").iterdir() if p.suffix == ".py" or p.is_dir()}
    parts -= {"__init__", "__pycache__"}
    assert parts == set(LAYER_OF)


def test_no_import_climbs_from_a_lower_layer_to_a_higher_one():
    climbs = {}
    for path in _files("companion"):
        rel = path.relative_to(ROOT / "companion")
        if rel.parts == ("__init__.py",):
            continue
        here = LAYER_OF[rel.parts[0].removesuffix(".py")]
        up = sorted(
            n for n in _imports(path) if n.startswith("companion.") and LAYER_OF[_part(n)] > here
        )
        if up:
            climbs[str(path.relative_to(ROOT))] = up
    assert climbs == {}


def test_the_outputs_know_nothing_of_the_runner():
    assert not any(
        n.startswith("companion.mission") for n in _imports(ROOT / "companion/outputs.py")
    )


def test_only_the_offline_simulation_and_the_sweep_reach_the_simulator():
    reaching = {
        str(path.relative_to(ROOT))
        for path in _files("companion")
        if any(n.startswith("fakeautopilot") for n in _imports(path))
    }
    assert reaching == REACH_THE_SIMULATOR
