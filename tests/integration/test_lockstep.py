"""A demo at a speed-up the host cannot sustain is the same flight as at 5x (issue 23).

``companion demo`` runs the fake autopilot in lockstep with the companion, on
the autopilot's clock: asked for 200x, the pair runs as fast as the host
lets the companion keep up, and flies what it flies at 5x.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from companion.config import load_mission
from companion.flight import demo

DEMO = Path(__file__).resolve().parents[2] / "missions" / "demo.yaml"


def _fly(out: Path, speedup: float) -> dict:
    outcome, summary = demo(DEMO, load_mission(DEMO), out, flavour="px4", speedup=speedup)
    assert outcome.label == "done", outcome.events
    return summary


def test_a_demo_at_200x_flies_the_demo_at_5x(tmp_path: Path) -> None:
    slow, fast = _fly(tmp_path / "5x", 5.0), _fly(tmp_path / "200x", 200.0)
    assert fast["outcome"] == slow["outcome"] == "done"
    assert fast["samples"] == pytest.approx(slow["samples"], rel=0.10)
    assert fast["path_length_m"] == pytest.approx(slow["path_length_m"], rel=0.10)
    assert fast["flight_time_s"] == pytest.approx(slow["flight_time_s"], rel=0.10)
    assert fast["hausdorff_m"] < 0.15 and slow["hausdorff_m"] < 0.15
    # it ran as fast as it could, and said how fast that was
    assert fast["autopilot_time_rate"] > slow["autopilot_time_rate"]
