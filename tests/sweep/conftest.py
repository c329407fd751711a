"""Fixtures for the sweep tests; the kit is ``sweepkit.py``.

This folder goes on ``sys.path`` so the tests (and the Dask workers they
start, which inherit it) can ``import sweepkit``.
"""

from __future__ import annotations

import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

sys.path.insert(0, str(Path(__file__).parent))


@pytest.fixture(scope="module")
def client() -> Iterator[Any]:
    """A 2-worker embedded cluster, shared by a module's tests (its start costs seconds)."""
    from companion.sweep import ClusterSpec, open_client

    with open_client(ClusterSpec(workers=2)) as c:
        yield c
