"""The ground station hears the boundary when the loop closes, and the outcome (issue 34).

STATUSTEXT, which QGroundControl and Mission Planner show the crew: the
area and the perimeter of the closed boundary as soon as it is judged, and
the flight's outcome at its end, each within the 50 characters of a
STATUSTEXT.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from harness import MISSIONS, fly_in_memory

from companion.estimation import region_measures


def _texts(flight) -> list[tuple[float, str]]:  # type: ignore[no-untyped-def]
    return [(t, m.text) for t, m in flight.wire.up if m.get_type() == "STATUSTEXT"]


async def test_the_closed_boundarys_area_and_perimeter_and_the_outcome_reach_the_ground_station(
    tmp_path: Path,
) -> None:
    flight = await fly_in_memory(MISSIONS / "demo.yaml", out=tmp_path)
    assert flight.outcome.label == "done"
    texts = _texts(flight)
    closed = [(t, text) for t, text in texts if text.startswith("Isoline: closed: ")]
    assert len(closed) == 1, texts
    measures = region_measures(flight.outcome.estimate.ring_m)
    area, perimeter = (float(w) for w in closed[0][1].split()[3:7:3])
    assert area == pytest.approx(measures["boundary_area_m2"], abs=0.05)
    assert perimeter == pytest.approx(measures["boundary_perimeter_m"], abs=0.05)
    # the last word to the ground station is the outcome, after the landing
    assert texts[-1][1] == "Isoline: outcome: done"
    assert closed[0][0] < texts[-1][0]
    assert all(len(text) <= 50 for _, text in texts)
