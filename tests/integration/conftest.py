"""Fixtures for the companion-against-the-fake tests; the kit is ``harness.py``.

This folder goes on ``sys.path`` so test modules can ``import harness``
(pytest runs with ``--import-mode=importlib``, which does not add it).
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
