"""Fuzz target: ``companion replay`` on truncated and corrupted flight records.

The base is a real record (``data/flight.jsonl``: paper scene 2 flown in
memory against the fake PX4, 101 readings). A case cuts it at any byte (a
crash mid-write), drops, repeats or swaps lines, changes bytes, puts any
JSON value (NaN, inf, strings, lists, objects, nothing) in a record's
fields, or mutates the mission it records. `run` replays it as ``companion
replay`` does up to its files (`replay_record`): the answer is a summary or
a `ConfigError` naming the file, never any other exception.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from hypothesis import strategies as st
from mission_cases import values

from companion.config import ConfigError
from companion.flight import replay_record

BASE = Path(__file__).parent / "data" / "flight.jsonl"
LINES = BASE.read_bytes().splitlines(keepends=True)
FIELDS = ("t", "xy_m", "value", "kind", "mission", "utc", "home_m", "position_accuracy_m")
json_values = st.one_of(
    values, st.sampled_from([math.nan, math.inf, -math.inf, [math.nan, 0.0], [1e308, 1e308]])
)


@st.composite
def _edited_line(draw: st.DrawFn, line: bytes) -> bytes:
    try:
        record: Any = json.loads(line)
    except ValueError:
        return line
    if not isinstance(record, dict):
        return line
    how = draw(st.sampled_from(["set", "set", "delete", "mission"]))
    if how == "mission" and isinstance(record.get("mission"), dict):
        section = draw(st.sampled_from(sorted(record["mission"])))
        record["mission"][section] = draw(json_values)
    elif how == "delete" and record:
        record.pop(draw(st.sampled_from(sorted(record))))
    else:
        key = draw(st.sampled_from([*FIELDS, *sorted(record)]))
        record[key] = draw(json_values)
    return (json.dumps(record) + "\n").encode()


@st.composite
def flight_cases(draw: st.DrawFn) -> bytes:
    """The bytes of one damaged flight record (see the module docstring)."""
    lines = list(LINES)
    for _ in range(draw(st.integers(1, 3))):
        how = draw(st.sampled_from(["edit", "edit", "cut", "drop", "repeat", "swap", "bytes"]))
        k = draw(st.integers(0, len(lines) - 1)) if lines else 0
        if not lines:
            break
        if how == "edit":
            lines[k] = draw(_edited_line(lines[k]))
        elif how == "cut":
            text = b"".join(lines)
            lines = [text[: draw(st.integers(0, len(text)))]]
        elif how == "drop":
            del lines[k : k + draw(st.integers(1, 20))]
        elif how == "repeat":
            lines[k:k] = [lines[k]] * draw(st.integers(1, 5))
        elif how == "swap":
            j = draw(st.integers(0, len(lines) - 1))
            lines[k], lines[j] = lines[j], lines[k]
        else:
            at = draw(st.integers(0, max(0, len(lines[k]) - 1)))
            junk = draw(st.binary(min_size=1, max_size=6))
            lines[k] = lines[k][:at] + junk + lines[k][at + len(junk) :]
    return b"".join(lines)


def run(data: bytes, path: Path) -> dict[str, Any] | ConfigError:
    """Replay `data` as the record `path`; AssertionError if the error is not clear."""
    path.write_bytes(data)
    try:
        return replay_record(path).summary
    except ConfigError as exc:
        assert str(exc).startswith(f"{path}: "), exc
        return exc
