"""Fixtures for the companion-against-the-fake tests; the kit is ``harness.py``.

``made_demo``: ``make demo``'s flight, flown once and shared.

This folder goes on ``sys.path`` so test modules can ``import harness``
(pytest runs with ``--import-mode=importlib``, which does not add it).
"""

from __future__ import annotations

import contextlib
import io
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

sys.path.insert(0, str(Path(__file__).parent))

DEMO = Path(__file__).resolve().parents[2] / "missions" / "demo.yaml"  # make demo's mission


@dataclass(frozen=True)
class MadeDemo:
    """``make demo`` flown once: what it printed (its ``--out`` written as ``out/demo``), the
    summary the CLI printed it from, and where its files are."""

    argv: list[str]
    printed: str
    summary: dict[str, Any]
    out: Path


@pytest.fixture(scope="session")
def made_demo(tmp_path_factory: pytest.TempPathFactory) -> MadeDemo:
    """``companion demo missions/demo.yaml --speedup 5``, as ``make demo`` runs it, in-process.

    A whole MAVLink flight against the fake autopilot in lockstep (its figures
    are the sim's, not the host's); flown once per worker for the tests that
    need the whole demo (the README's example, the lockstep's 5x flight):
    mark them ``xdist_group("made_demo")`` so that ``make test`` flies it once.
    """
    import companion.flight
    from companion.cli import main

    out = tmp_path_factory.mktemp("made_demo") / "demo"
    argv = ["demo", str(DEMO.relative_to(DEMO.parents[1])), "--out", "out/demo", "--speedup", "5"]
    flown: dict[str, Any] = {}
    demo = companion.flight.demo

    def keeping_the_summary(*args: Any, **kwargs: Any) -> Any:
        outcome, summary = demo(*args, **kwargs)
        flown["summary"] = summary
        return outcome, summary

    printed = io.StringIO()
    with pytest.MonkeyPatch.context() as patch, contextlib.redirect_stdout(printed):
        patch.setattr(companion.flight, "demo", keeping_the_summary)
        code = main(["demo", str(DEMO), "--out", str(out), *argv[4:]])
    text = printed.getvalue()
    assert code == 0, text
    return MadeDemo(
        argv, text.replace(str(DEMO), argv[1]).replace(str(out), "out/demo"), flown["summary"], out
    )
