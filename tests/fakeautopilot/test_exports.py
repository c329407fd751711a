"""An honest public surface (httpx's test_all_imports_are_exported).

What the fake may import of the companion is tests/core/test_layers.py's.
"""

from __future__ import annotations

import importlib
from pathlib import Path

import fakeautopilot

PACKAGE = Path(fakeautopilot.__file__).parent


def test_all_names_are_exported_and_exist() -> None:
    for name in fakeautopilot.__all__:
        assert getattr(fakeautopilot, name) is not None
    assert sorted(fakeautopilot.__all__) == fakeautopilot.__all__


def test_every_module_has_an_all_that_resolves() -> None:
    for path in sorted(PACKAGE.glob("*.py")):
        if path.name == "__init__.py":
            continue
        module = importlib.import_module(f"fakeautopilot.{path.stem}")
        assert hasattr(module, "__all__"), path.name
        for name in module.__all__:
            assert hasattr(module, name), f"{path.name}: {name}"
