"""docs/architecture.md shows the phase table the runner actually uses."""

from pathlib import Path

from companion.mission.phases import transition_table


def test_the_phase_table_in_the_docs_is_the_code_s():
    assert transition_table() in Path("docs/architecture.md").read_text()
