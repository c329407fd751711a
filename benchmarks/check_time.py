"""How long ``companion check`` takes on each mission, and how near its estimate is to the flight.

    python benchmarks/check_time.py [--missions missions/*.yaml] [--no-fly]

For each mission file: the wall time of ``companion check`` (in this
process, after a first import: what a crew waits for), its "estimated
flight" (transit, loop, return and landing, from the end of the climb), and
the same mission flown whole through MAVLink against the fake PX4, in memory
on a simulated clock (``tests/integration/harness.py``: the real runner, the
real fake autopilot), whose ``flight_time_s`` is measured from the same
moment. Issue 22 asks for under 5 s and within 15 %.
"""

from __future__ import annotations

import argparse
import asyncio
import glob
import re
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from companion.config import load_mission  # noqa: E402
from companion.flight import check  # noqa: E402

CHECK_LIMIT_S = 5.0
WITHIN = 0.15


def estimated_s(text: str) -> float | None:
    """The ``estimated flight: N s`` of a check's text."""
    found = re.search(r"estimated flight: (\d+) s", text)
    return None if found is None else float(found.group(1))


def flown_s(path: Path) -> tuple[float, str]:
    from tests.integration.harness import fly_in_memory

    with tempfile.TemporaryDirectory() as tmp:
        flight = asyncio.run(fly_in_memory(path, out=Path(tmp)))
    return flight.outcome.flight_time_s, flight.outcome.label


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--missions", nargs="+", default=sorted(glob.glob("missions/*.yaml")))
    parser.add_argument("--no-fly", action="store_true", help="time check only")
    args = parser.parse_args(argv)
    print("| mission | check (s) | estimated flight (s) | flown (s) | outcome | estimate / flown |")
    print("|---|---|---|---|---|---|")
    worst_s, worst_off = 0.0, 0.0
    for name in args.missions:
        path = Path(name)
        started = time.perf_counter()
        text = check(load_mission(path))
        took = time.perf_counter() - started
        estimate = estimated_s(text)
        worst_s = max(worst_s, took)
        cells = [path.name, f"{took:.2f}", "-" if estimate is None else f"{estimate:.0f}"]
        if args.no_fly:
            cells += ["-", "-", "-"]
        else:
            flown, outcome = flown_s(path)
            ratio = (estimate or float("nan")) / flown
            worst_off = max(worst_off, abs(ratio - 1.0))
            cells += [f"{flown:.0f}", outcome, f"{ratio:.2f}"]
        print("| " + " | ".join(cells) + " |", flush=True)
    print(f"\nslowest check {worst_s:.2f} s (limit {CHECK_LIMIT_S:g} s)", end="")
    print("" if args.no_fly else f"; furthest estimate {100 * worst_off:.0f} % off the flight")
    return 0


if __name__ == "__main__":
    sys.exit(main())
