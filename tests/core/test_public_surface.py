"""Every name a module exports exists (like httpx's test_all_imports_are_exported)."""

import importlib

import pytest

MODULES = [
    "companion.config",
    "companion.estimation",
    "companion.evaluation",
    "companion.flight",
    "companion.outputs",
    "companion.simulation",
    "companion.sweep",
    "companion.tracking",
    "companion.config.sim",
    "companion.config.faults",
    "fakeautopilot.field",
]


@pytest.mark.parametrize("name", MODULES)
def test_all_names_are_exported(name):
    module = importlib.import_module(name)
    assert module.__all__, f"{name} has an empty __all__"
    for attr in module.__all__:
        assert hasattr(module, attr), f"{name}.__all__ names missing {attr}"
    # the order is ruff's RUF022 (isort-style: constants, classes, functions)
