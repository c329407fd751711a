"""The mission file has one home: who may import whom (issue 20, item 8).

The companion owns the schema (``companion.config``). The fake autopilot reads
a mission through it and imports nothing else of the companion; the flying
code (``companion/mission``, ``companion/tracking``) and the schema itself
import nothing of the simulator.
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
