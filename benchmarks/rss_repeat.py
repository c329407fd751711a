"""The demo flown N times in one process: does its memory grow? (issue 24, the soak's RSS)

    python benchmarks/rss_repeat.py [--flights 6] [--alternate] [--trim] [--no-plot]
        [--out out/rss_repeat]

Each flight is ``companion demo missions/demo.yaml --speedup 200`` as the soak
flies it (``companion.flight.demo`` in this process, the fake autopilot a
child). After each it prints the RSS and the peak RSS within it (VmRSS,
VmHWM, reset before the flight), and with ``--trim`` first runs
``gc.collect()`` and glibc's ``malloc_trim(0)``. ``--alternate`` flies PX4
and ArduPilot in turn; ``--no-plot`` skips ``mission.png``. Run it under
``PYTHONMALLOC=malloc`` to take pymalloc's arenas out.
"""

from __future__ import annotations

import argparse
import contextlib
import ctypes
import gc
import io
import sys
from pathlib import Path


def status_mb(key: str) -> int:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith(key + ":"):
            return int(line.split()[1]) // 1024
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--flights", type=int, default=6)
    parser.add_argument("--alternate", action="store_true", help="PX4 and ArduPilot in turn")
    parser.add_argument("--trim", action="store_true", help="gc and malloc_trim after each")
    parser.add_argument("--no-plot", action="store_true", help="do not draw mission.png")
    parser.add_argument("--out", type=Path, default=Path("out/rss_repeat"))
    args = parser.parse_args(argv)
    import companion.outputs
    from companion.config import load_mission
    from companion.flight import demo

    if args.no_plot:
        companion.outputs.plot_mission = lambda *_, **__: None
    path = Path("missions/demo.yaml")
    for i in range(args.flights):
        Path("/proc/self/clear_refs").write_text("5")  # VmHWM from the RSS now
        flavour = "ardupilot" if args.alternate and i % 2 else "px4"
        with contextlib.redirect_stdout(io.StringIO()):
            demo(path, load_mission(path), args.out / f"f{i}", flavour=flavour, speedup=200)
        peak = status_mb("VmHWM")
        if args.trim:
            gc.collect()
            ctypes.CDLL("libc.so.6").malloc_trim(0)
        print(f"flight {i + 1} ({flavour}): RSS after {status_mb('VmRSS')} MB, peak {peak} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
