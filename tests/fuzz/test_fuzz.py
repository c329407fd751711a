"""The suite's seeded share of the fuzzing: each target, a few hundred cases, in seconds.

Seeded (``derandomize=True``: the same cases every run, on any host) and
bounded (``max_examples``; no deadline, so a slow host fails nothing);
``benchmarks/fuzz.py`` runs 10,000 cases a target (docs/results/fuzz.md).
"""

from __future__ import annotations

from pathlib import Path

import flight_cases
import frame_cases
import mission_cases
import pytest
from hypothesis import HealthCheck, given, settings


def seeded(max_examples: int) -> settings:
    """The suite's settings: the same cases on every run and host, at most this many."""
    return settings(
        max_examples=max_examples,
        derandomize=True,
        database=None,
        deadline=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    )


@pytest.fixture(scope="module")
def work(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder for the cases' files (hypothesis runs many cases in one test call)."""
    return tmp_path_factory.mktemp("fuzz")


@seeded(200)
@given(text=mission_cases.mission_cases())
def test_a_mission_file_loads_or_is_refused_naming_file_and_key(text: bytes, work: Path) -> None:
    mission_cases.run(text, work / "mission.yaml")


@seeded(300)
@given(case=frame_cases.frame_cases())
def test_any_bytes_on_the_link_are_decoded_checked_or_dropped_never_raised(
    case: frame_cases.FrameCase,
) -> None:
    frame_cases.run(case)


@seeded(150)
@given(data=flight_cases.flight_cases())
def test_a_damaged_flight_record_replays_or_is_refused_naming_the_file(
    data: bytes, work: Path
) -> None:
    flight_cases.run(data, work / "flight.jsonl")
