"""The fuzz targets' kit (``frame_cases``, ``mission_cases``, ``flight_cases``) is importable here.

Every test of this folder is seeded (hypothesis ``derandomize=True``, no
example database, so two copies of the suite share nothing) and bounded
(``max_examples``); ``benchmarks/fuzz.py`` runs the same targets 10,000
cases each.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
