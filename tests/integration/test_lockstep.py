"""A demo at a speed-up the host cannot sustain is the same flight as at 5x, to the reading.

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


pytestmark = pytest.mark.xdist_group("made_demo")  # the 5x flight is make demo's


@pytest.fixture(scope="module")
def at_5x(made_demo) -> dict:  # type: ignore[no-untyped-def]
    """``make demo``'s flight (its session fixture: flown once for this and the README's test)."""
    assert made_demo.summary["outcome"] == "done"
    return made_demo.summary


def _same_flight(a: dict, b: dict) -> None:
    """The same flight, to the reading: the companion's CPU and the host's load cost no sim time."""
    for key in ("outcome", "samples", "readings_accepted", "flight_time_s"):
        assert a[key] == b[key], key
    for key in ("path_length_m", "tracked_path_length_m", "hausdorff_m", "boundary_area_m2"):
        assert a[key] == pytest.approx(b[key], rel=1e-9, abs=1e-12), key
    assert a["second_look"]["stretches"] == b["second_look"]["stretches"]


def test_a_demo_at_200x_flies_the_demo_at_5x(tmp_path: Path, at_5x: dict) -> None:
    fast = _fly(tmp_path / "200x", 200.0)
    # the whole flight, second looks and all: each of the autopilot's times is taken
    # in whole and answered before the next, and the fake takes the answers in at a
    # time the companion's reports fix (companion/mavlink/lockstep.py)
    _same_flight(fast, at_5x)
    assert fast["hausdorff_m"] < 0.15
    # it ran as fast as the host let it, and said how fast that was (on a loaded host
    # no faster than the 5x flight: two suites at once measured 4.14x against 4.17x)
    assert 0.0 < fast["autopilot_time_rate"] <= 200.0 * 1.05


def test_a_compute_longer_than_the_fakes_patience_holds_the_flight_not_loses_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, at_5x: dict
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
    _same_flight(held, at_5x)
