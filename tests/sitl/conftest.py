"""The real-stack tests: skipped unless a SITL is named (docs/sitl.md); ``make sitl-test``."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
sys.path.insert(0, str(Path(__file__).parents[1] / "integration"))
sys.path.insert(0, str(Path(__file__).parents[1] / "fakeautopilot"))  # fakekit

from sitlkit import ardupilot_binary, px4_binary


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        for marker, found, name in (
            ("ardupilot", ardupilot_binary(), "ISOLINE_ARDUPILOT_SITL"),
            ("px4", px4_binary(), "ISOLINE_PX4_SITL"),
        ):
            if item.get_closest_marker(marker) and found is None:
                item.add_marker(pytest.mark.skip(reason=f"{name} is not set (docs/sitl.md)"))
