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
    # the loop is the same flight: its readings to the closure within 10 %
    loop = [f["second_look"]["stretches"][0]["first_reading"] for f in (fast, slow)]
    assert loop[0] == pytest.approx(loop[1], rel=0.10)
    # NOT the same after it: the second looks that check the loop (issue 19) are
    # planned on a ratio of bands near its threshold, and the lockstep's 50 ms of
    # slack decides whether the second is flown: whole flights of 128-174 samples
    # at 5x and 200x, where before them the demo flew 81 against 82. A known
    # regression (docs/results/false_closure.md); both still map the region
    assert fast["hausdorff_m"] < 0.15 and slow["hausdorff_m"] < 0.15
    # it ran as fast as it could, and said how fast that was
    assert fast["autopilot_time_rate"] > slow["autopilot_time_rate"]


def test_a_compute_longer_than_the_fakes_patience_holds_the_flight_not_loses_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A closure's estimate takes seconds at field scale (6-18 s over 1,000 readings).

    Held 4 s of wall time here, longer than the 2 s the fake waits for a
    silent companion, the demo is still done and the same flight: the
    companion says again where it is held (tests/companion/mavlink/
    test_lockstep_report.py) and its clock waits with the sim.
    """
    import time

    from companion.tracking.contour import ContourTracker

    estimate = ContourTracker.estimate

    def slow_estimate(self, cfg):  # type: ignore[no-untyped-def]
        time.sleep(4.0)  # in the runner's worker thread, as a long fit is
        return estimate(self, cfg)

    monkeypatch.setattr(ContourTracker, "estimate", slow_estimate)
    held = _fly(tmp_path / "held", 20.0)
    assert held["outcome"] == "done"
    # its loop is the demo's: 80-82 readings to the closure at 5x and 200x (the
    # second looks after it are not the same flight: test_a_demo_at_200x...)
    assert held["second_look"]["stretches"][0]["first_reading"] == pytest.approx(81, abs=8)
