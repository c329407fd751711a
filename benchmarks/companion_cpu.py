"""The companion's CPU use during a 1x flight, and its reading-to-setpoint latency.

    python benchmarks/companion_cpu.py [--mission missions/paper-scene2.yaml] [--speedup 1]

Starts the fake autopilot as a child process (so its work is not counted),
flies the mission in this process over UDP on loopback, and prints:

- CPU use of the companion: this process's CPU time over the flight's wall
  time (100 % is one core);
- the median time from a sensor reading's arrival to the next setpoint sent
  (the tracker's turn-around), and its 90th percentile.
"""

from __future__ import annotations

import argparse
import asyncio
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from companion.config import load_mission
from companion.flight import fake_autopilot
from companion.mavlink.clock import ScaledClock
from companion.mavlink.connection import MavLink
from companion.mission.record import FlightRecord
from companion.mission.runner import MissionRunner


async def flight(mission, port: int, speedup: float, record: Path):
    async with MavLink.from_url(f"udpout:127.0.0.1:{port}", clock=ScaledClock(speedup)) as link:
        with FlightRecord(record) as rec:
            runner = MissionRunner(mission, link, rec, say=lambda line: None)
            outcome = await runner.run()
            return outcome, runner.latencies_s


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mission", type=Path, default=Path("missions/paper-scene2.yaml"))
    parser.add_argument("--flavour", default="px4", choices=("px4", "ardupilot"))
    parser.add_argument("--speedup", type=float, default=1.0)
    args = parser.parse_args(argv)
    mission = load_mission(args.mission)
    with (
        tempfile.TemporaryDirectory() as tmp,
        fake_autopilot(
            args.mission, flavour=args.flavour, speedup=args.speedup, log=Path(tmp) / "fake.log"
        ) as port,
    ):
        wall0, cpu0 = time.monotonic(), time.process_time()
        outcome, latencies = asyncio.run(
            flight(mission, port, args.speedup, Path(tmp) / "flight.jsonl")
        )
        wall, cpu = time.monotonic() - wall0, time.process_time() - cpu0
    lat_ms = 1000.0 * np.asarray(latencies) / args.speedup  # wall milliseconds
    print(f"mission {args.mission} ({args.flavour}, {args.speedup:g}x): {outcome.phase.value}")
    print(f"flight wall time {wall:.1f} s, companion CPU {cpu:.2f} s")
    print(f"companion CPU use: {100.0 * cpu / wall:.1f} % of one core")
    if len(lat_ms):
        print(
            f"reading arrival -> next setpoint: median {np.median(lat_ms):.1f} ms, "
            f"90th percentile {np.percentile(lat_ms, 90):.1f} ms over {len(lat_ms)} readings"
        )
    return 0 if outcome.phase.value == "done" else 1


if __name__ == "__main__":
    sys.exit(main())
