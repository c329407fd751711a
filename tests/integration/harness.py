"""The companion flown against the fake autopilot, in memory, on a fake clock.

``fly_in_memory`` wires a :class:`MissionRunner` to a :class:`FakeAutopilot`
through ``memory_pair`` (no sockets) and drives both from one
:class:`FakeClock`: each step runs the fake's ticks up to the new time, then
advances the companion's clock by the same amount, so sim time and mission
time are the same number and a flight is deterministic (the fake's faults
are seeded). A paper-scene flight takes a few seconds of CPU.

Everything that crosses the link is decoded again here (``Wire``), so tests
assert on what was actually sent, e.g. every SET_POSITION_TARGET_GLOBAL_INT.
"""

from __future__ import annotations

import asyncio
import copy
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.config import MissionFile, load_mission, load_sim_mission
from companion.mavlink.clock import FakeClock
from companion.mavlink.connection import MavLink
from companion.mavlink.transport import memory_pair
from companion.mission.record import FlightRecord
from companion.mission.runner import MissionOutcome, MissionRunner
from companion.mission.signing import link_signing
from fakeautopilot.modes import Flavour, FlightMode, decode_custom_mode, encode_custom_mode
from fakeautopilot.server import FakeAutopilot

MISSIONS = Path(__file__).resolve().parents[2] / "missions"

SETPOINT_TYPES = ("SET_POSITION_TARGET_GLOBAL_INT", "SET_POSITION_TARGET_LOCAL_NED")


def merge(base: dict[str, Any], extra: dict[str, Any]) -> dict[str, Any]:
    """``base`` with ``extra`` merged in, recursively (dicts merge, the rest replaces)."""
    out = copy.deepcopy(base)
    for key, value in extra.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def write_mission(
    directory: Path, overrides: dict[str, Any] | None = None, base: str = "paper-scene2.yaml"
) -> Path:
    """A copy of ``missions/<base>`` with ``overrides`` merged in, written to ``directory``."""
    data = yaml.safe_load((MISSIONS / base).read_text())
    data = merge(data, overrides or {})
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / "mission.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


@dataclass
class Wire:
    """Messages seen on the link, each with the sim time it was sent [s]."""

    up: list[tuple[float, Any]] = field(default_factory=list)  # companion -> autopilot
    down_heartbeats: list[tuple[float, Any]] = field(default_factory=list)  # autopilot's own
    down_counts: Counter[tuple[str, int]] = field(default_factory=Counter)  # (type, compid)

    def setpoints(self) -> list[tuple[float, Any]]:
        return [(t, m) for t, m in self.up if m.get_type() in SETPOINT_TYPES]

    def commands(self, command: int) -> list[tuple[float, Any]]:
        return [
            (t, m)
            for t, m in self.up
            if m.get_type() in ("COMMAND_LONG", "COMMAND_INT") and m.command == command
        ]


@dataclass
class Flight:
    """What one in-memory flight left behind."""

    mission: MissionFile
    mission_path: Path
    outcome: MissionOutcome
    fake: FakeAutopilot
    wire: Wire
    record_path: Path
    sim_t: float
    lines: list[str]
    codec_stats: Any = None  # the companion's CodecStats

    @property
    def summary(self) -> dict[str, Any]:
        return self.outcome.summary()


class _Decoder:
    def __init__(self) -> None:
        self.parser = mavlink.MAVLink(None)
        self.parser.robust_parsing = True

    def decode(self, data: bytes) -> list[Any]:
        return [m for m in self.parser.parse_buffer(data) or [] if m.get_type() != "BAD_DATA"]


async def fly_in_memory(
    mission_path: Path,
    flavour: Flavour | str = Flavour.PX4,
    *,
    out: Path,
    step_s: float = 0.05,
    max_sim_s: float = 1500.0,
    watch_downlink: bool = False,
    during: Callable[[FakeAutopilot, float], None] | None = None,
    settle_rounds: int = 8,
    tick_s: float = 0.05,
    mangle: Callable[[bytes], list[bytes]] | None = None,
    fake_signing_key: bytes | None = None,
    journal: Path | None = None,
) -> Flight:
    """Fly ``mission_path`` against the fake autopilot in memory; see the module docstring.

    Parameters
    ----------
    mission_path
        A mission file (both the companion and the fake read it).
    flavour
        PX4 or ArduPilot.
    out
        Where ``flight.jsonl`` goes.
    step_s
        Sim time per step of the driver [s].
    max_sim_s
        The test fails if the mission is not over by this sim time.
    watch_downlink
        Also decode the autopilot's heartbeats (``wire.down_heartbeats``).
    during
        Called after every step with the fake and the sim time (a test's hand
        on the vehicle, e.g. a pilot's stick).
    settle_rounds
        Event-loop rounds the fake clock lets run after each wake-up.
    mangle
        What the radio does to the autopilot's bytes on their way to the
        companion: the chunks to deliver instead (split, garbage added).
    tick_s
        The fake autopilot's tick [s] (its default is 20 ms; 50 ms still serves every
        stream of a ground-station link, at a third less CPU).
    fake_signing_key
        The key the fake autopilot holds at boot (PX4 signs and checks with it when the
        mission's ``sim.vehicle.sign_cfg`` is 1 or 2). The companion signs as the mission's
        ``link.signing`` says.
    journal
        Where the fake autopilot writes its journal (``fakeautopilot.journal``).
    """
    mission = load_mission(mission_path)
    sim_mission = load_sim_mission(mission_path)
    clock = FakeClock(settle_rounds=settle_rounds)
    companion_end, vehicle_end = memory_pair("companion", "vehicle")
    fake = FakeAutopilot(
        sim_mission,
        flavour=Flavour(flavour),
        listen=[],
        ticking=False,
        tick_s=tick_s,
        signing_key=fake_signing_key,
        journal=journal,
    )
    wire = Wire()
    lines: list[str] = []
    out.mkdir(parents=True, exist_ok=True)
    record_path = out / "flight.jsonl"
    record_path.unlink(missing_ok=True)
    up, down = _Decoder(), _Decoder()

    def to_companion(data: bytes) -> None:
        if watch_downlink:
            for msg in down.decode(data):
                wire.down_counts[(msg.get_type(), msg.get_srcComponent())] += 1
                if msg.get_type() == "HEARTBEAT" and msg.get_srcComponent() == 1:
                    wire.down_heartbeats.append((clock.now(), msg))
        for chunk in [data] if mangle is None else mangle(data):
            vehicle_end.send(chunk)

    async with fake:
        link = fake.attach(to_companion, name="memory")

        async def pump() -> None:
            while True:
                data = await vehicle_end.recv()
                for msg in up.decode(data):
                    wire.up.append((clock.now(), msg))
                fake.receive(link, data)

        signed = link_signing(mission)
        signing, store = (None, None) if signed is None else signed
        async with MavLink(companion_end, clock=clock, signing=signing, signing_store=store) as mav:
            with FlightRecord(record_path) as record:
                runner = MissionRunner(
                    mission, mav, record, say=lines.append, offload_compute=False
                )
                async with asyncio.TaskGroup() as tasks:
                    pumping = tasks.create_task(pump())
                    flying = tasks.create_task(runner.run())
                    t = 0.0
                    while not flying.done():
                        if t > max_sim_s:
                            flying.cancel()
                            pumping.cancel()
                            raise AssertionError(f"mission not over after {max_sim_s} s of sim")
                        t += step_s
                        fake.run_until(t)
                        if during is not None:
                            during(fake, t)
                        await clock.advance(step_s)
                    pumping.cancel()
                outcome = flying.result()
    stats = mav.codec.stats
    return Flight(
        mission, mission_path, outcome, fake, wire, record_path, clock.now(), lines, stats
    )


class Pilot:
    """A ground station on its own link (255/190): the pilot's hand on the fake vehicle."""

    def __init__(self, fake: FakeAutopilot) -> None:
        self.fake = fake
        self.link = fake.attach(lambda data: None, name="pilot")
        self.mav = mavlink.MAVLink(None, 255, 190)
        self.sent: list[tuple[float, str]] = []

    def command(self, command: int, *params: float) -> None:
        p = [*params, *([0.0] * (7 - len(params)))]
        msg = mavlink.MAVLink_command_long_message(1, 1, command, 0, *p)
        self.fake.receive(self.link, msg.pack(self.mav))
        self.sent.append((self.fake.clock.t, str(command)))

    def set_mode(self, mode: FlightMode) -> None:
        custom = encode_custom_mode(self.fake.flavour, mode)
        if self.fake.flavour is Flavour.PX4:
            main, sub = (custom >> 16) & 0xFF, (custom >> 24) & 0xFF
            self.command(mavlink.MAV_CMD_DO_SET_MODE, 1, main, sub)
        else:
            self.command(mavlink.MAV_CMD_DO_SET_MODE, 1, custom)


def heartbeat_modes(flight: Flight) -> list[tuple[float, FlightMode | None]]:
    """The autopilot's mode in each heartbeat the companion was sent, with its time [s]."""
    flavour = flight.fake.flavour
    return [(t, decode_custom_mode(flavour, m.custom_mode)) for t, m in flight.wire.down_heartbeats]


def setpoints_m(flight: Flight) -> list[tuple[float, float, float]]:
    """Every SET_POSITION_TARGET_GLOBAL_INT on the wire as (t [s], x [m], y [m]), mission frame."""
    from companion.mission.frame import MissionFrame

    frame = MissionFrame(flight.mission.origin)
    out = []
    for t, msg in flight.wire.setpoints():
        assert msg.get_type() == "SET_POSITION_TARGET_GLOBAL_INT"
        x, y = frame.to_local(msg.lat_int / 1e7, msg.lon_int / 1e7)
        out.append((t, x, y))
    return out


def flight_hausdorff_m(mission: MissionFile, outcome: MissionOutcome) -> float:
    """The flown estimate's Hausdorff distance to the true boundary at the flight's beta [m]."""
    from companion.evaluation import hausdorff_m
    from fakeautopilot.field import RadiationField

    assert outcome.beta is not None and outcome.estimate is not None
    the_field = RadiationField.from_config(mission.sim.field)
    truth = the_field.truth_boundary(outcome.beta, near_m=mission.mission.start_m)
    return hausdorff_m(outcome.estimate.ring_m, truth)


def offline_hausdorff_m(mission: MissionFile) -> float:
    """The offline simulation's Hausdorff distance for the same mission, method and seed [m]."""
    from companion.simulation import simulate

    return float(simulate(mission).metrics["hausdorff_m"])


# Missions about a failsafe fly lower, skip the search for O_ref (given: where
# flights of paper scene 2 find it) and a coarser loop with shorter dwells:
# the subject is the failsafe, not the accuracy. The loop then runs from about
# t = 15 s to t = 115 s of sim time.
FAST: dict[str, Any] = {
    "mission": {
        "altitude_m": 2.0,
        "reference_point_m": [2.2, 2.0],
        "tracker": {"max_arc_step_m": 0.5, "delta_theta_max_rad": 0.5},
        "sample_dwell_s": 0.2,
    }
}


def faults(**kinds: Any) -> dict[str, Any]:
    """Mission overrides for ``sim.faults`` (seeded)."""
    return {"sim": {"faults": {"seed": 3, **kinds}}}


def assert_done(flight: Flight) -> None:
    """The mission completed: loop closed, landed, disarmed, exit code 0."""
    from companion.flight import outcome_exit_code
    from companion.mission.phases import MissionPhase

    outcome = flight.outcome
    assert outcome.phase is MissionPhase.DONE, (outcome.failsafe, outcome.events)
    assert outcome_exit_code(outcome) == 0
    assert outcome.status is not None and outcome.status.state.value == "closed"
    assert not flight.fake.vehicle.armed


def assert_aborted(flight: Flight, kind: str) -> None:
    """The mission ended by the failsafe ``kind``, exit code 3."""
    from companion.flight import outcome_exit_code
    from companion.mission.phases import MissionPhase

    outcome = flight.outcome
    assert outcome.phase is MissionPhase.ABORTED, outcome.events
    assert outcome.failsafe is not None and outcome.failsafe.kind == kind, outcome.failsafe
    assert outcome_exit_code(outcome) == 3
