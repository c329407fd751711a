"""Fuzz target: mission files, random and mutated, through the loader.

A case is the bytes of a mission file: a real one from ``missions/`` with
1-4 mutations (a key deleted, a value replaced by any YAML value of any
type, NaN, inf, huge numbers, a key added, a list grown or emptied), a
random YAML document, or either one's text cut short or with a few bytes
changed. `run` writes it and loads it as ``companion check`` does
(`load_mission`): the answer is a valid `MissionFile` or a `ConfigError`
whose text begins with the file's name (the CLI prints it as
``error: FILE: key: ...``), never any other exception.
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import yaml
from hypothesis import strategies as st

from companion.config import ConfigError, MissionFile, load_mission

MISSIONS = Path(__file__).resolve().parents[2] / "missions"
BASES = {p.name: yaml.safe_load(p.read_text()) for p in sorted(MISSIONS.glob("*.yaml"))}
scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(),
    st.integers(-(2**70), 2**70),
    st.floats(),
    st.sampled_from([0, -1, 1e308, -1e308, float("nan"), float("inf"), "", "start", "uSv/h"]),
    st.text(max_size=12),
)
values = st.recursive(
    scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=8), inner, max_size=4)
    ),
    max_leaves=12,
)


def _paths(doc: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """Every path into a nested document (dict keys, list indices)."""
    out = [prefix]
    if isinstance(doc, dict):
        for k, v in doc.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            out += _paths(v, (*prefix, i))
    return out


def _known_keys() -> list[str]:
    keys: set[str] = {"link", "signing", "key_file", "required"}
    for doc in BASES.values():
        keys |= {str(p[-1]) for p in _paths(doc) if p and isinstance(p[-1], str)}
    return sorted(keys)


KNOWN_KEYS = _known_keys()


@st.composite
def _mutated(draw: st.DrawFn) -> Any:
    doc = copy.deepcopy(BASES[draw(st.sampled_from(sorted(BASES)))])
    for _ in range(draw(st.integers(1, 4))):
        paths = _paths(doc)
        path = draw(st.sampled_from(paths))
        parent: Any = doc
        for step in path[:-1]:
            parent = parent[step]
        how = draw(st.sampled_from(["replace", "replace", "delete", "add", "grow"]))
        if not path:
            doc = draw(values) if how == "replace" else doc
            continue
        last = path[-1]
        if how == "replace":
            parent[last] = draw(values)
        elif how == "delete":
            del parent[last]
        elif how == "add" and isinstance(parent[last], dict):
            parent[last][draw(st.sampled_from(KNOWN_KEYS))] = draw(values)
        elif how == "grow" and isinstance(parent[last], list):
            parent[last] = parent[last] * draw(st.integers(0, 3))
    return doc


def _dump(doc: Any) -> bytes:
    return yaml.safe_dump(doc, sort_keys=False, allow_unicode=True).encode("utf-8")


@st.composite
def _broken(draw: st.DrawFn, text: bytes) -> bytes:
    if not text:
        return text
    how = draw(st.sampled_from(["cut", "flip", "insert"]))
    at = draw(st.integers(0, len(text) - 1))
    if how == "cut":
        return text[:at]
    if how == "flip":
        return text[:at] + bytes([text[at] ^ draw(st.integers(1, 255))]) + text[at + 1 :]
    return text[:at] + draw(st.binary(min_size=1, max_size=8)) + text[at:]


@st.composite
def mission_cases(draw: st.DrawFn) -> bytes:
    """The bytes of one mission file (see the module docstring)."""
    kind = draw(st.sampled_from(["mutated", "mutated", "random", "broken"]))
    if kind == "random":
        top = st.dictionaries(st.sampled_from(KNOWN_KEYS), values, max_size=6)
        return _dump(draw(st.one_of(top, values)))
    text = _dump(draw(_mutated()))
    return draw(_broken(text)) if kind == "broken" else text


def run(text: bytes, path: Path) -> MissionFile | ConfigError:
    """Load `text` as the mission file `path`; AssertionError if the error is not clear."""
    path.write_bytes(text)
    try:
        mission = load_mission(path)
    except ConfigError as exc:
        assert str(exc).startswith(f"{path}: "), exc
        assert "Traceback" not in str(exc)
        return exc
    mission.beta()  # what check and fly ask of it first
    return mission
