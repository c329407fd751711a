"""Every name a module exports exists (like httpx's test_all_imports_are_exported)."""

import importlib

import pytest

MODULES = [
    "companion.config",
    "companion.estimation",
    "companion.evaluation",
    "companion.outputs",
    "companion.simulation",
    "companion.tracking",
    "fakeautopilot.config",
    "fakeautopilot.field",
]


@pytest.mark.parametrize("name", MODULES)
def test_all_names_are_exported(name):
    module = importlib.import_module(name)
    assert module.__all__, f"{name} has an empty __all__"
    for attr in module.__all__:
        assert hasattr(module, attr), f"{name}.__all__ names missing {attr}"
    assert sorted(module.__all__) == list(module.__all__), f"{name}.__all__ is not sorted"
