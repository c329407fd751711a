"""How fast the fake autopilot runs: largest sustained speedup, and CPU use at 1x.

The fake runs as users run it, a ``fakeautopilot`` subprocess (PX4 flavour,
default streams, in-process radiation sensor). One pymavlink client streams
SET_POSITION_TARGET_LOCAL_NED at 20 Hz *of sim time* (20 N Hz of wall time at
speedup N) and reads the fake's SYSTEM_TIME. The achieved speedup is sim time
(``time_boot_ms``) over wall time; a speedup is sustained when it reaches 95 %
of the one asked for. CPU is the subprocess's user + system time over wall
time at 1x, from ``/proc`` (Linux).

    .venv/bin/python benchmarks/fake_speedup.py [--seconds 4] [--mission missions/paper-scene2.yaml]
"""

from __future__ import annotations

import argparse
import asyncio
import os
import socket
import sys
import time
from pathlib import Path

from pymavlink.dialects.v20 import ardupilotmega as mavlink

ROOT = Path(__file__).resolve().parents[1]
SPEEDUPS = (1, 2, 5, 10, 20, 50, 100, 120, 150, 200, 400)


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    ticks = int(fields[11]) + int(fields[12])  # utime + stime
    return ticks / os.sysconf("SC_CLK_TCK")


class Client(asyncio.DatagramProtocol):
    def __init__(self) -> None:
        self.parser = mavlink.MAVLink(None)
        self.parser.robust_parsing = True
        self.times: list[tuple[float, int]] = []  # (wall, time_boot_ms)

    def datagram_received(self, data: bytes, addr: object) -> None:
        for msg in self.parser.parse_buffer(data) or []:
            if msg.get_type() == "SYSTEM_TIME":
                self.times.append((time.monotonic(), msg.time_boot_ms))


async def run(mission: Path, speedup: float, seconds: float) -> tuple[float, float]:
    """Run the fake at ``speedup`` for ``seconds`` of wall time: (achieved speedup, CPU)."""
    port = free_port()
    exe = Path(sys.executable).parent / "fakeautopilot"
    proc = await asyncio.create_subprocess_exec(
        str(exe), str(mission), "--listen", f"udpin:127.0.0.1:{port}", "--flavour", "px4",
        "--speedup", str(speedup), "--no-status",
        stderr=asyncio.subprocess.DEVNULL,
    )  # fmt: skip
    loop = asyncio.get_running_loop()
    client = Client()
    transport, _ = await loop.create_datagram_endpoint(
        lambda: client, remote_addr=("127.0.0.1", port)
    )
    mav = mavlink.MAVLink(None, 255, 190)

    def send(msg: mavlink.MAVLink_message) -> None:
        transport.sendto(msg.pack(mav))
        mav.seq = (mav.seq + 1) % 256

    setpoint = mavlink.MAVLink_set_position_target_local_ned_message(
        0,
        1,
        1,
        mavlink.MAV_FRAME_LOCAL_NED,
        0b0000_1101_1111_1000,
        1.0,
        2.0,
        -2.5,
        0,
        0,
        0,
        0,
        0,
        0,
        0,
        0,
    )
    heartbeat = mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3)
    try:
        async with asyncio.timeout(60):
            while not client.times:  # started and answering
                send(heartbeat)
                await asyncio.sleep(0.1)
        period = 0.05 / speedup  # 20 Hz of sim time
        start_wall, start_cpu = time.monotonic(), cpu_seconds(proc.pid)
        client.times.clear()
        next_send = start_wall
        while time.monotonic() - start_wall < seconds:
            now = time.monotonic()
            while next_send <= now:  # catch up in bursts rather than fall behind
                send(setpoint)
                next_send += period
            if int((now - start_wall) * 2) != int((now - start_wall - period) * 2):
                send(heartbeat)
            await asyncio.sleep(max(0.0, min(next_send - time.monotonic(), 0.01)))
        wall = time.monotonic() - start_wall
        cpu = (cpu_seconds(proc.pid) - start_cpu) / wall
        (w0, b0), (w1, b1) = client.times[0], client.times[-1]
        achieved = (b1 - b0) / 1000.0 / (w1 - w0) if w1 > w0 else 0.0
    finally:
        transport.close()
        proc.terminate()
        await proc.wait()
    return achieved, cpu


async def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=4.0, help="wall seconds per speedup")
    parser.add_argument("--mission", type=Path, default=ROOT / "missions" / "paper-scene2.yaml")
    args = parser.parse_args()
    best = 0.0
    cpu_1x = 0.0
    for speedup in SPEEDUPS:
        achieved, cpu = await run(
            args.mission, speedup, args.seconds if speedup > 1 else 2 * args.seconds
        )
        ok = achieved >= 0.95 * speedup
        print(
            f"speedup {speedup:>4}x: achieved {achieved:7.1f}x, "
            f"CPU {cpu * 100:5.1f} % of one core {'ok' if ok else 'BEHIND'}"
        )
        if speedup == 1:
            cpu_1x = cpu
        if not ok:
            break
        best = speedup
    print(f"largest sustained speedup: {best:g}x (one client, setpoints at 20 Hz of sim time)")
    print(f"CPU at 1x: {cpu_1x * 100:.1f} % of one core")
    return 0


if __name__ == "__main__":
    sys.exit(asyncio.run(main()))
