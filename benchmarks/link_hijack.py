"""The forged-datagram link hijack (issue 32), flown over real UDP sockets on loopback.

    python benchmarks/link_hijack.py [--runs 10] [--speedup 20] [--rate 140] [--out out/hijack]

The README's wiring for a real vehicle: the autopilot (the fake PX4, a child
process, in lockstep) sends ``udpout`` to the companion's ``udpin`` port,
signed (``--signing-key``, ``MAV_SIGN_CFG`` 2) or not. From the end of the
take-off a second socket, the attacker, sends ``rate`` forged datagrams a
second (of wall time) to the companion's port, from 1/1 and 1/158 in turn:
a HEARTBEAT of a disarmed vehicle in POSCTL, a GLOBAL_POSITION_INT 5 km away,
a BATTERY_STATUS at 3 % and a RAD_CPS reading 10x the threshold's counts;
unsigned, and (on a signed link) signed with a wrong key. It counts every
datagram its socket receives: the companion's frames, if it answers it.

For each signing (signed, unsigned), one flight unattacked and ``runs``
attacked, from the same mission and seed: in lockstep each must be the
unattacked flight to the reading (the same samples, the same Hausdorff), end
``done``, and the attacker must receive nothing. Printed: a row a flight
(outcome, samples, Hausdorff, forged datagrams sent, the companion's
datagrams the attacker received, datagrams dropped from other addresses,
signing's drops), and whether every attacked flight was the unattacked one.
Exit 0 when all were, 1 otherwise. The suite flies one of each
(``tests/integration/test_link_hijack.py``).
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import itertools
import json
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from pymavlink.dialects.v20 import ardupilotmega as mavlink

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from companion.config import load_mission  # noqa: E402
from companion.mavlink.clock import AutopilotClock  # noqa: E402
from companion.mavlink.signing import signing_timestamp  # noqa: E402
from companion.mission.record import FlightRecord  # noqa: E402
from companion.mission.runner import MissionOutcome, MissionRunner  # noqa: E402
from companion.mission.signing import open_link  # noqa: E402

DEMO = ROOT / "missions" / "demo.yaml"
PASSPHRASE = "isoline hijack benchmark\n"
WRONG_KEY = bytes(range(100, 132))
PX4_POSCTL = 3 << 16  # PX4's custom_mode: main mode 3, POSCTL
FAR_DEG_E7 = 450_000  # 0.045 deg: about 5 km of latitude
ALL_KINDS = ("HEARTBEAT", "GLOBAL_POSITION_INT", "BATTERY_STATUS", "NAMED_VALUE_FLOAT")


@dataclass
class Forger:
    """The forged frames, in turn: each of four messages from 1/1 and from 1/158.

    ``signed``: signed with a key that is not the link's (a day ahead, as a
    pymavlink-based receiver would then take every good frame after it for old).
    """

    signed: bool
    threshold_counts: float
    origin_e7: tuple[int, int]
    kinds: tuple[str, ...] = ALL_KINDS
    components: tuple[int, ...] = (1, 158)
    boot_ms: int = 0
    _encoders: dict[tuple[int, int], mavlink.MAVLink] = field(default_factory=dict)
    _turn: Any = None

    def __post_init__(self) -> None:
        self._turn = itertools.cycle(itertools.product(self.kinds, self.components))

    def next_frame(self) -> bytes:
        kind, component = next(self._turn)
        encoder = self._encoder(component)
        frame = bytes(self._message(kind).pack(encoder))
        encoder.seq = (encoder.seq + 1) % 256
        return frame

    def _encoder(self, component: int) -> mavlink.MAVLink:
        encoder = self._encoders.get((1, component))
        if encoder is None:
            encoder = mavlink.MAVLink(None, 1, component)
            if self.signed:
                encoder.signing.secret_key = WRONG_KEY
                encoder.signing.sign_outgoing = True
                encoder.signing.timestamp = signing_timestamp(time.time() + 86400)
            self._encoders[(1, component)] = encoder
        return encoder

    def _message(self, kind: str) -> mavlink.MAVLink_message:
        self.boot_ms += 7
        if kind == "HEARTBEAT":  # disarmed (no safety-armed flag), POSCTL, custom mode on
            return mavlink.MAVLink_heartbeat_message(
                mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4, 0x01, PX4_POSCTL, 4, 3
            )
        if kind == "GLOBAL_POSITION_INT":
            lat, lon = self.origin_e7
            return mavlink.MAVLink_global_position_int_message(
                self.boot_ms, lat + FAR_DEG_E7, lon, 30_000, 30_000, 0, 0, 0, 0
            )
        if kind == "BATTERY_STATUS":
            return mavlink.MAVLink_battery_status_message(
                0, 0, 3, 2000, [65535] * 10, -1, -1, -1, 3
            )
        return mavlink.MAVLink_named_value_float_message(
            self.boot_ms, b"RAD_CPS", 10.0 * self.threshold_counts
        )


class Attacker(asyncio.DatagramProtocol):
    """A second socket on loopback: sends the forger's frames to a port, counts what comes back."""

    def __init__(self, forger: Forger) -> None:
        self.forger = forger
        self.sent = 0
        self.received_datagrams = 0
        self.received_types: dict[str, int] = {}
        self._parser = mavlink.MAVLink(None)
        self._parser.robust_parsing = True
        self.transport: asyncio.DatagramTransport | None = None

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = transport  # type: ignore[assignment]

    def datagram_received(self, data: bytes, addr: Any) -> None:
        self.received_datagrams += 1
        for msg in self._parser.parse_buffer(data) or []:
            kind = msg.get_type()
            self.received_types[kind] = self.received_types.get(kind, 0) + 1

    async def run(self, port: int, rate_hz: float, until: asyncio.Event) -> None:
        """Send ``rate_hz`` frames a second of wall time to ``127.0.0.1:port`` until ``until``."""
        assert self.transport is not None
        period = 1.0 / rate_hz
        next_t = time.monotonic()
        while not until.is_set():
            self.transport.sendto(self.forger.next_frame(), ("127.0.0.1", port))
            self.sent += 1
            next_t += period
            await asyncio.sleep(max(0.0, next_t - time.monotonic()))


@dataclass
class Flown:
    """One flight's figures, for the table and the tests."""

    outcome: MissionOutcome
    attacker: Attacker | None
    counters: dict[str, Any]

    @property
    def samples(self) -> list[tuple[float, float, float]]:
        return self.outcome.path

    def row(self, label: str, hausdorff_m: float | None) -> dict[str, Any]:
        link = self.counters.get("link", {})
        return {
            "flight": label,
            "outcome": self.outcome.phase.value,
            "samples": len(self.samples),
            "hausdorff_m": None if hausdorff_m is None else round(hausdorff_m, 4),
            "forged_sent": 0 if self.attacker is None else self.attacker.sent,
            "attacker_received": 0 if self.attacker is None else self.attacker.received_datagrams,
            "other_addresses": link.get("other_addresses", 0),
            "frames_dropped": link.get("frames_dropped", {}),
            "peer": link.get("peer"),
        }


def write_flight_mission(directory: Path, *, signed: bool) -> Path:
    """The demo mission, signed (a key file beside it, PX4's MAV_SIGN_CFG 2) or not."""
    directory.mkdir(parents=True, exist_ok=True)
    data = yaml.safe_load(DEMO.read_text())
    if signed:
        (directory / "key.txt").write_text(PASSPHRASE)
        data.setdefault("link", {})["signing"] = {"key_file": "key.txt"}
        data.setdefault("sim", {}).setdefault("vehicle", {})["sign_cfg"] = 2
    path = directory / "mission.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


async def fly_wired(
    mission_path: Path,
    out: Path,
    *,
    speedup: float,
    attack_rate_hz: float | None,
) -> Flown:
    """Fly the mission over loopback UDP, the companion on ``udpin``, attacked or not."""
    out.mkdir(parents=True, exist_ok=True)
    mission = load_mission(mission_path)
    signed = mission.link.signing is not None
    clock = AutopilotClock(speedup, lockstep=True)
    loop = asyncio.get_running_loop()
    attacker: Attacker | None = None
    if attack_rate_hz is not None:
        origin = mission.origin
        forger = Forger(
            signed=signed,
            threshold_counts=1000.0,  # until the attack starts: then the flight's beta
            origin_e7=(round(origin.lat_deg * 1e7), round(origin.lon_deg * 1e7)),
        )
        _, attacker = await loop.create_datagram_endpoint(
            lambda: Attacker(forger), local_addr=("127.0.0.1", 0)
        )
    stop = asyncio.Event()
    async with open_link(mission, "udpin:127.0.0.1:0", clock=clock) as link:
        port = link.transport.local_address[1]  # type: ignore[attr-defined]
        cmd = [sys.executable, "-m", "fakeautopilot.cli", str(mission_path), "--listen"]
        cmd += [f"udpout:127.0.0.1:{port}", "--flavour", "px4", "--speedup", f"{speedup:g}"]
        cmd += ["--lockstep", "--no-status"]
        if signed:
            cmd += ["--signing-key", str(mission.link.signing.key_file)]  # type: ignore[union-attr]
        log = (out / "fakeautopilot.log").open("wb")
        fake = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT)
        try:
            async with asyncio.timeout(60):  # the fake's start, in wall time
                while link.pin is not None and link.pin.address is None:
                    await asyncio.sleep(0.02)
            with FlightRecord(out / "flight.jsonl") as record:
                runner = MissionRunner(mission, link, record, lockstep=True, say=lambda _: None)
                attack_task = None
                if attacker is not None:
                    attack_task = asyncio.create_task(
                        _attack_after_takeoff(runner, attacker, port, attack_rate_hz or 0.0, stop)
                    )
                outcome = await runner.run()
                stop.set()
                if attack_task is not None:
                    await attack_task
                await asyncio.sleep(0.2)  # what the companion sent last reaches the attacker
        finally:
            fake.terminate()
            with contextlib.suppress(subprocess.TimeoutExpired):
                fake.wait(timeout=10)
            if fake.poll() is None:
                fake.kill()
            log.close()
            if attacker is not None and attacker.transport is not None:
                attacker.transport.close()
    from companion.mission.counters import flight_counters

    return Flown(outcome, attacker, flight_counters(runner))


async def _attack_after_takeoff(
    runner: MissionRunner, attacker: Attacker, port: int, rate_hz: float, stop: asyncio.Event
) -> None:
    from companion.mission.phases import MissionPhase

    takeoff_done = {MissionPhase.TRANSIT, MissionPhase.ACQUIRE, MissionPhase.TRACK}
    while not stop.is_set() and runner.phases.phase not in takeoff_done:
        if runner.phases.phase.terminal:
            return
        await asyncio.sleep(0.01)
    beta = runner.tracker.beta
    if beta is not None:
        attacker.forger.threshold_counts = float(beta)
    await attacker.run(port, rate_hz, stop)


def hausdorff_m(mission_path: Path, outcome: MissionOutcome) -> float | None:
    """The estimate's Hausdorff distance to the true boundary at the flight's beta [m]."""
    from companion.evaluation import hausdorff_m as hausdorff
    from fakeautopilot.field import RadiationField

    if outcome.beta is None or outcome.estimate is None:
        return None
    mission = load_mission(mission_path)
    assert mission.sim is not None
    truth = RadiationField.from_config(mission.sim.field).truth_boundary(
        outcome.beta, near_m=mission.mission.start_m
    )
    return float(hausdorff(outcome.estimate.ring_m, truth))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=10, help="attacked flights per signing")
    parser.add_argument("--speedup", type=float, default=20.0)
    parser.add_argument("--rate", type=float, default=140.0, help="forged datagrams a second")
    parser.add_argument("--out", type=Path, default=Path("out/hijack"))
    args = parser.parse_args(argv)
    rows: list[dict[str, Any]] = []
    every_same = True
    for signed in (True, False):
        label = "signed" if signed else "unsigned"
        path = write_flight_mission(args.out / label, signed=signed)
        clean = asyncio.run(
            fly_wired(path, args.out / label / "clean", speedup=args.speedup, attack_rate_hz=None)
        )
        rows.append(clean.row(f"{label} clean", hausdorff_m(path, clean.outcome)))
        print(json.dumps(rows[-1]), flush=True)
        for run in range(args.runs):
            flown = asyncio.run(
                fly_wired(
                    path,
                    args.out / label / f"attacked-{run}",
                    speedup=args.speedup,
                    attack_rate_hz=args.rate,
                )
            )
            row = flown.row(f"{label} attacked {run}", hausdorff_m(path, flown.outcome))
            same = flown.samples == clean.samples and row["attacker_received"] == 0
            row["same_as_clean"] = same
            every_same &= same and row["outcome"] == "done"
            rows.append(row)
            print(json.dumps(row), flush=True)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "hijack.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    attacked = [r for r in rows if "attacked" in r["flight"]]
    print(
        f"{sum(r['same_as_clean'] and r['outcome'] == 'done' for r in attacked)} of "
        f"{len(attacked)} attacked flights done and the unattacked flight to the reading; "
        f"the attacker received {sum(r['attacker_received'] for r in attacked)} datagrams; "
        f"{sum(r['forged_sent'] for r in attacked)} forged sent, "
        f"{sum(r['other_addresses'] for r in attacked)} dropped from other addresses"
    )
    return 0 if every_same else 1


if __name__ == "__main__":
    sys.exit(main())
