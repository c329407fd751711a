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
    # the second looks after it are planned on a ratio of bands, and amplify the
    # lockstep's 50 ms of slack: whole flights of 132-174 samples against 163-165 at
    # 5x (issue 19's checking looks; before them, 81 against 82)
    assert fast["samples"] == pytest.approx(slow["samples"], rel=0.25)
    assert fast["path_length_m"] == pytest.approx(slow["path_length_m"], rel=0.25)
    assert fast["flight_time_s"] == pytest.approx(slow["flight_time_s"], rel=0.25)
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
    # the demo at 5x flies 162 samples, second looks and all; held, 136 and 171 in two
    # runs: each estimate is held again (a look's plan judges one), and where the
    # flight resumes after a hold is not exact to a reading
    assert held["samples"] == pytest.approx(162, rel=0.2)
