"""Fixtures for the fake autopilot's tests; the shared kit is ``fakekit.py``.

This folder goes on ``sys.path`` so test modules can ``import fakekit``
(pytest runs with ``--import-mode=importlib``, which does not add it).
"""

from __future__ import annotations

import asyncio
import sys
from collections.abc import AsyncIterator
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from fakekit import MavClient, StubField


@pytest.fixture
def stub_field() -> StubField:
    return StubField()


@pytest.fixture
async def client() -> AsyncIterator[MavClient]:
    c = MavClient()
    yield c
    c.close()
    await asyncio.sleep(0)  # let the transport finish closing on this loop
