"""The public surface is honest: everything in __all__ exists, and says where it lives."""

from __future__ import annotations

import importlib
import pkgutil

import companion.errors
import companion.mavlink


def test_all_imports_are_exported() -> None:
    for name in companion.mavlink.__all__:
        obj = getattr(companion.mavlink, name)
        assert obj.__module__.startswith("companion.mavlink."), name
    assert sorted(companion.mavlink.__all__) == companion.mavlink.__all__


def test_every_module_declares_what_exists() -> None:
    for info in pkgutil.iter_modules(companion.mavlink.__path__):
        module = importlib.import_module(f"companion.mavlink.{info.name}")
        assert module.__doc__, info.name
        for name in module.__all__:
            assert hasattr(module, name), f"{info.name}.{name}"


def test_error_tree_is_drawn_for_every_error() -> None:
    doc = companion.errors.__doc__ or ""
    for name in companion.errors.__all__:
        cls = getattr(companion.errors, name)
        assert issubclass(cls, companion.errors.IsolineError)
        assert name in doc, f"{name} missing from the tree in the docstring"
