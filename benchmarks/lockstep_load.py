"""Does a lockstep demo fly the same mission on a loaded host? (issues 23 and 24)

    python benchmarks/lockstep_load.py [--busy 0 1 2 4] [--speedup 200] [--mission FILE]

``companion demo`` runs the fake autopilot in lockstep with the companion
(``fakeautopilot --lockstep``): the sim never steps more than 50 ms past
what the companion has handled. For each count of busy processes (each a
Python loop spinning on one core, as another suite or a compiler would),
the same seeded demo is flown at ``--speedup``, and its figures printed:
the achieved speed-up falls with the load; the flight should not change.
"""

from __future__ import annotations

import argparse
import contextlib
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from companion.config import load_mission  # noqa: E402
from companion.flight import demo  # noqa: E402


@contextlib.contextmanager
def busy(n: int) -> Iterator[None]:
    """``n`` processes spinning on the CPU, stopped on exit."""
    spinners = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(n)]
    try:
        yield
    finally:
        for p in spinners:
            p.kill()
            p.wait()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--busy", type=int, nargs="+", default=[0, 1, 2, 4])
    parser.add_argument("--speedup", type=float, default=200.0)
    parser.add_argument("--mission", type=Path, default=ROOT / "missions" / "demo.yaml")
    args = parser.parse_args(argv)
    mission = load_mission(args.mission)
    print(
        "| busy processes | achieved speed-up | wall (s) | outcome | samples | path (m) "
        "| flight (s) | Hausdorff (m) |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for n in args.busy:
        with (
            busy(n),
            tempfile.TemporaryDirectory() as tmp,
            open(Path(tmp) / "flight.log", "w") as log,
            contextlib.redirect_stdout(log),  # the flight's own progress lines
        ):
            started = time.monotonic()
            outcome, s = demo(args.mission, mission, Path(tmp), flavour="px4", speedup=args.speedup)
            wall = time.monotonic() - started
        cells = [
            str(n),
            f"{s.get('autopilot_time_rate') or 0:.1f}",
            f"{wall:.0f}",
            outcome.label,
            str(s.get("samples")),
            f"{s.get('path_length_m', 0):.2f}",
            f"{s.get('flight_time_s', 0):.1f}",
            f"{s.get('hausdorff_m') or float('nan'):.3f}",
        ]
        print("| " + " | ".join(cells) + " |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
