"""The asyncio shell of the fake autopilot: links, routing, the sim clock, the tlog.

``FakeAutopilot`` wires the pure pieces together and owns everything with a
lifetime: sockets, the tick task, the tlog file. Per received message:

    bytes -> Link.feed -> FaultPlan.uplink -> Router.route -> forward the raw bytes
                                             -> FakeVehicle.handle -> encode
                                             -> FaultPlan.downlink -> send

and per tick of sim time: scheduled deliveries, the in-process sensor (as if
on an internal link, so routing and PX4's re-emission apply), then
``FakeVehicle.tick``.

Use it as an async context manager::

    listen = ["udpin:127.0.0.1:14550"]
    async with FakeAutopilot(mission, flavour=Flavour.PX4, listen=listen) as fake:
        await fake.wait_closed()        # or run a client against it

Without sockets or wall time, for tests that own the clock: ``ticking=False``
starts no tick loop, ``attach(send)`` adds a link whose bytes go to a
callback (feed its peer's bytes with ``receive``), and ``run_until(t)``
steps the sim to sim time ``t``::

    fake = FakeAutopilot(mission, flavour=Flavour.PX4, listen=[], ticking=False)
    async with fake:
        link = fake.attach(peer.deliver)   # bytes out, to the peer
        fake.receive(link, data)           # bytes in, from the peer
        fake.run_until(10.0)               # 500 ticks of 20 ms

The task tree: one runner task holds a TaskGroup with the tick loop and (if
asked for) the status line; transports are protocol callbacks, with no tasks.
"""

from __future__ import annotations

import asyncio
import contextlib
import enum
import heapq
import itertools
import logging
import struct
import time
from collections import Counter
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import IO, Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.config import SimMissionFile
from fakeautopilot.clock import SimClock
from fakeautopilot.faults import FaultPlan, FaultRecord
from fakeautopilot.journal import Journal
from fakeautopilot.links import Endpoint, Link, LinkHub, parse_endpoint
from fakeautopilot.lockstep import Lockstep
from fakeautopilot.modes import Flavour
from fakeautopilot.router import Router
from fakeautopilot.sensor import FieldModel, RadiationSensor
from fakeautopilot.signing import AutopilotSigning
from fakeautopilot.vehicle import FakeVehicle, LinkKind, Outgoing

__all__ = ["FakeAutopilot", "ServerState", "TlogWriter"]

logger = logging.getLogger(__name__)

INTERNAL_SENSOR_LINK = "internal:sensor"
DEFAULT_TICK_S = 0.02
FIRST_CLIENT_WAIT_S = 10.0  # lockstep: the sim waits this long at its start for a client [s, wall]
FIRST_REPORT_GRACE_S = 1.0  # ... or this long after a link first spoke without reporting [s, wall]


class ServerState(enum.Enum):
    """Lifetime of a ``FakeAutopilot``: it cannot be reopened after close."""

    UNOPENED = "unopened"
    RUNNING = "running"
    CLOSED = "closed"


class TlogWriter:
    """A MAVProxy-style telemetry log: each frame preceded by its time [us] big-endian."""

    def __init__(self, path: str | Path, epoch_unix_s: float) -> None:
        self.path = Path(path)
        self.epoch_unix_s = epoch_unix_s
        self._file: IO[bytes] | None = self.path.open("wb")
        self.frames = 0

    def write(self, t: float, frame: bytes) -> None:
        if self._file is None:
            return
        self._file.write(struct.pack(">Q", round((self.epoch_unix_s + t) * 1e6)))
        self._file.write(frame)
        self.frames += 1

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None


class FakeAutopilot:
    """A fake PX4 or ArduPilot serving MAVLink 2 on ``listen`` endpoints.

    Parameters
    ----------
    mission
        The loaded mission file (``origin``, ``sensor``, ``sim``).
    flavour
        PX4 or ArduPilot.
    listen
        Endpoint URLs (``udpin:``, ``udpout:``, ``tcpin:``, ``tcp:``).
    speedup
        Sim seconds per wall second.
    tlog
        Path of a ``.tlog`` to write every frame sent and received to.
    field
        The radiation field; by default ``RadiationField.from_config(mission.sim.field)``.
    with_sensor
        Run the radiation sensor in-process (compid 158), as if wired to the autopilot.
    tick_s
        Sim time per tick [s].
    status
        A text stream to keep a one-line status on (``\\r``-rewritten), or ``None``.
    ticking
        Run the tick loop on wall time (``speedup``). ``False``: the caller
        steps the sim with `run_until`, and ``listen`` may be empty (links
        come from `attach`).
    signing_key
        The 32-byte MAVLink 2 signing key the autopilot holds at boot (PX4:
        the SD card's key file, signing then needs ``MAV_SIGN_CFG`` >= 1;
        ArduPilot: signing is on). None: none, until a SETUP_SIGNING
        (ArduPilot). See `fakeautopilot.signing`.
    lockstep
        Never step more than ``Lockstep.lead_s`` past what a lockstep client
        (a companion that says how far it has got, `fakeautopilot.lockstep`)
        has taken in: a flight at any ``speedup`` is then the same flight.
    journal
        Path of a JSON-lines journal of every reading the sensor sent, every
        change of the vehicle's state and every fault injected
        (`fakeautopilot.journal`): what a soak checks the companion against.
    """

    def __init__(
        self,
        mission: SimMissionFile,
        *,
        flavour: Flavour,
        listen: Sequence[str | Endpoint],
        speedup: float = 1.0,
        tlog: str | Path | None = None,
        field: FieldModel | None = None,
        with_sensor: bool = True,
        tick_s: float = DEFAULT_TICK_S,
        status: Any = None,
        system_id: int = 1,
        ticking: bool = True,
        lockstep: bool = False,
        signing_key: bytes | None = None,
        journal: str | Path | None = None,
    ) -> None:
        self.mission = mission
        self.flavour = flavour
        self.endpoints = [e if isinstance(e, Endpoint) else parse_endpoint(e) for e in listen]
        if not self.endpoints and ticking:
            raise ValueError("need at least one endpoint to listen on")
        self.ticking = ticking
        self._tick = 0  # ticks stepped since start
        self.faults = FaultPlan(mission.sim.faults)
        self.vehicle = FakeVehicle(
            flavour, mission.sim.vehicle, mission.origin, faults=self.faults, system_id=system_id
        )
        self.router = Router(system_id)
        self.clock = SimClock(speedup)
        self.tick_s = tick_s
        self.sensor: RadiationSensor | None = None
        if with_sensor:
            if field is None:
                from fakeautopilot.field import build_field

                field = build_field(mission)
            self.sensor = RadiationSensor(
                mission.sensor, field, self.faults, seed=mission.sim.field.seed
            )
        self.signing = AutopilotSigning(flavour, self.vehicle.params, key=signing_key)
        self._sensor_encoder = self.signing.encoder(system_id, mission.sensor.component_id)
        self._tlog_path = tlog
        self.tlog: TlogWriter | None = None
        self._journal_path = journal
        self.journal: Journal | None = None
        self._status = status
        self.state = ServerState.UNOPENED
        self.links: dict[str, Link] = {}
        self.hub = LinkHub(self._on_message, self._on_open, self._on_close, self.signing)
        self._heap: list[tuple[float, int, str, Link, Any]] = []
        self._order = itertools.count()
        self._runner: asyncio.Task[None] | None = None
        self.fault_counts: Counter[str] = Counter()
        self.fault_log: list[FaultRecord] = []
        self._last_mode: tuple[str, bool] | None = None
        self.ticks = 0
        self.handler_errors = 0
        self.lockstep = Lockstep() if lockstep else None
        self._boots_t: list[float] = [self.vehicle.boot_t]  # sim time of each boot [s]
        self._reported = asyncio.Event()  # a lockstep client said how far it has got
        self._answers: dict[str, list[mavlink.MAVLink_message]] = {}  # a client's, not yet in
        self._heard_any = False  # whether any link has said anything yet

    # -- lifetime ----------------------------------------------------------------

    async def __aenter__(self) -> FakeAutopilot:
        if self.state is not ServerState.UNOPENED:
            raise RuntimeError(f"FakeAutopilot is {self.state.value}; make a new one")
        if self._tlog_path is not None:
            self.tlog = TlogWriter(self._tlog_path, self.vehicle.epoch_unix_s)
        if self._journal_path is not None:
            self.journal = Journal(self._journal_path)
        try:
            for endpoint in self.endpoints:
                try:
                    await self.hub.open(endpoint)
                except OSError as exc:  # say which endpoint: bind errors do not
                    raise OSError(exc.errno, f"{endpoint}: {exc.strerror or exc}") from exc
        except BaseException:
            self._close()
            raise
        self.state = ServerState.RUNNING
        self.clock.wall_start_s = time.monotonic()
        self._step(0.0)
        if self.ticking:
            self._runner = asyncio.create_task(self._run(), name="fakeautopilot")
        return self

    def refused_line(self) -> str:
        """What the autopilot would not take: signing's drops, and other addresses' datagrams."""
        dropped = ", ".join(
            f"{reason} {self.signing.dropped.get(reason, 0)}"
            for reason in ("unsigned", "bad_signature", "replayed")
        )
        others = sum(link.other_addresses for link in self.hub.links)
        return f"signing dropped {dropped}; {others} datagrams from other addresses dropped"

    async def __aexit__(self, *exc: object) -> None:
        await self.close()

    async def close(self) -> None:
        if self._runner is not None:
            self._runner.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._runner
            self._runner = None
        self._close()

    def _close(self) -> None:
        self.hub.close()
        if self.tlog is not None:
            self.tlog.close()
        if self.journal is not None:
            self.journal.close(self.clock.t)
        if self._status is not None and self.state is ServerState.RUNNING:
            self._status.write("\n")
        self.state = ServerState.CLOSED

    async def wait_closed(self) -> None:
        """Run until cancelled (the CLI's main loop)."""
        if self._runner is not None:
            await self._runner

    def attach(
        self,
        send: Callable[[bytes], None],
        *,
        name: str = "attached",
        kind: LinkKind = LinkKind.GCS,
    ) -> Link:
        """A new link whose outgoing bytes go to ``send`` (an in-memory peer, a test's tap).

        The link is routed, streamed to and faulted like a socket link; give
        what its peer sends to `receive`.
        """
        if self.state is not ServerState.RUNNING:
            raise RuntimeError(f"FakeAutopilot is {self.state.value}; attach while running")
        link = Link(name, kind, _send=send, signing=self.signing)
        self.hub.links.append(link)
        self._on_open(link)
        return link

    def receive(self, link: Link, data: bytes) -> None:
        """Bytes from the peer of an attached ``link``: decoded and handled at sim time now."""
        if link.closed:
            return
        for msg in link.feed(data):
            self._on_message(link, msg)

    def run_until(self, t: float) -> None:
        """Step the sim, tick by tick, up to sim time ``t`` [s] (only with ``ticking=False``)."""
        if self.ticking:
            raise RuntimeError("the tick loop owns the sim clock; make it with ticking=False")
        while (self._tick + 1) * self.tick_s <= t + 1e-9:
            self._tick += 1
            step_t = self._tick * self.tick_s
            self.clock.advance(step_t)
            self._step(step_t)

    def address(self, url: str | Endpoint) -> tuple[str, int]:
        """Local (host, port) an endpoint is bound to: ``udpin:127.0.0.1:0`` picks a free port."""
        name = str(url if isinstance(url, Endpoint) else parse_endpoint(url))
        return self.hub.bound[name]

    # -- the loop ------------------------------------------------------------------

    async def _run(self) -> None:
        async with asyncio.TaskGroup() as tasks:
            tasks.create_task(self._tick_loop(), name="tick")
            if self._status is not None:
                tasks.create_task(self._status_loop(), name="status")

    async def _tick_loop(self) -> None:
        if self.lockstep is not None:
            await self._wait_for_first_client(self.lockstep)
        for k in itertools.count(1):
            t = k * self.tick_s
            if self.lockstep is not None:
                await self._wait_for_clients(self.lockstep, t)
                self._flush_answers()
            delay = self.clock.deadline_s(t) - time.monotonic()
            await asyncio.sleep(delay if delay > 0 else 0)
            self.clock.advance(t)
            self._step(t)

    async def _wait_for_first_client(self, lock: Lockstep) -> None:
        """Hold the sim at its start until a lockstep client first reports.

        So the flight starts at the same sim time on any host: at 200x, the
        second a companion takes to start would otherwise be 200 s of sim
        time gone. Meanwhile the autopilot says it is there, a heartbeat a
        second of sim time, as one that has just booted. A client that
        speaks but does not report within ``FIRST_REPORT_GRACE_S`` (MAVSDK,
        ``companion fly``) is not a lockstep client: the sim starts then,
        and in any case after ``FIRST_CLIENT_WAIT_S`` of wall time.
        """
        started = time.monotonic()
        beat_s = min(1.0, 1.0 / self.clock.speedup)
        spoke: float | None = None  # when a link first said something [s, wall]
        while not lock.clients:
            now = time.monotonic()
            if spoke is None and self._heard_any:
                spoke = now
            if now - started > FIRST_CLIENT_WAIT_S or (
                spoke is not None and now - spoke > FIRST_REPORT_GRACE_S
            ):
                logger.info("lockstep: no client has reported yet; the sim starts without one")
                break
            self._emit([Outgoing(self.vehicle.heartbeat(0.0), None)], 0.0)
            self._reported.clear()
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(self._reported.wait(), beat_s)
        self.clock.wall_start_s = time.monotonic()  # the schedule starts from here

    async def _wait_for_clients(self, lock: Lockstep, t: float) -> None:
        """Hold step ``t`` until every live lockstep client is within its lead of it."""
        started = time.monotonic()
        while not lock.may_step(t, wall_s=(now := time.monotonic())):
            left = lock.waiting_for(t, wall_s=now)
            self._reported.clear()
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(self._reported.wait(), left)
        waited = time.monotonic() - started
        if waited > 0:
            lock.waited_wall_s += waited
            self.clock.wall_start_s += waited  # the schedule waits too: no rush to catch up

    async def _status_loop(self) -> None:
        while True:
            self._status.write("\r" + self.status_line() + "\x1b[K")
            self._status.flush()
            await asyncio.sleep(0.5)

    def status_line(self) -> str:
        s = self.vehicle.status(self.clock.t)
        x, y = s.mission_xy_m
        height = -s.position_ned_m[2]
        arm = "ARMED" if s.armed else "disarmed"
        if s.rebooting:
            arm = "REBOOTING"
        return (
            f"t={s.t_s:8.1f}s {self.flavour.value} {s.mode:<12} {arm:<9} "
            f"x={x:+7.2f} y={y:+7.2f} h={height:5.2f} m bat={s.battery_fraction * 100:5.1f}% "
            f"gps={'ok' if s.gps_ok else 'LOST'} links={len(self.links)}"
        )

    def _step(self, t: float) -> None:
        self.ticks += 1
        self.signing.refresh()  # MAV_SIGN_CFG may have been set
        while self._heap and self._heap[0][0] <= t:
            _, _, direction, link, payload = heapq.heappop(self._heap)
            if direction == "up":
                self._deliver(link, payload)
            elif not link.closed:
                link.send(payload)
        if self.sensor is not None and not self.vehicle.rebooting:
            xy = self.vehicle.true_xy_m(t)  # the sensor reads where the vehicle really is
            height = self.vehicle.kinematics.height_m  # true height above home [m]
            for msg in self.sensor.tick(t, xy, self.vehicle.time_boot_ms(t), height):
                copies = self._from_internal_sensor(msg, t)
                if self.journal is not None and msg.get_type() == "NAMED_VALUE_FLOAT":
                    self.journal.reading(t, msg.time_boot_ms, msg.value, copies=copies)
        self._emit(self.vehicle.tick(t), t)
        if self.vehicle.boot_t != self._boots_t[-1]:
            self._boots_t.append(self.vehicle.boot_t)  # rebooted: its time_boot_ms restarts
        if self.lockstep is not None and self.lockstep.clients:
            self._tell_clients_the_time(t)
        self._log_faults()
        self._log_state(t)

    def _tell_clients_the_time(self, t: float) -> None:
        """The sim's time at the sim's resolution, for the lockstep clients to answer to.

        Past the link's faults, as the clients' reports are (`_on_message`): the
        lockstep is the sim's own business. Were a lost SYSTEM_TIME to count, a
        client that missed one would wait to hear the next while the sim waited
        for its report: both stalled until the client's keep-alive gave up (a
        minute), while the client's clock ran on and fired its timeouts.
        """
        assert self.lockstep is not None
        time_msg = mavlink.MAVLink_system_time_message(
            round((self.vehicle.epoch_unix_s + t) * 1e6), self.vehicle.time_boot_ms(t)
        )
        for client in self.lockstep.clients:
            link = self.links.get(str(client))
            if link is None or link.closed:
                continue
            data = link.encode(time_msg, self.vehicle.system_id, 1)
            if self.tlog is not None:
                self.tlog.write(t, data)
            link.send(data)

    def _reported_sim_ms(self, boot_ms: int) -> int:
        """A lockstep report's ``time_boot_ms`` as sim time [ms]: of the latest boot it fits.

        After a reboot the autopilot's time starts again; a report sent just before
        it, still on its way, belongs to the boot before.
        """
        now_ms = round(self.clock.t * 1000.0)
        for boot_t in reversed(self._boots_t):
            sim_ms = round(boot_t * 1000.0) + boot_ms
            if sim_ms <= now_ms + 1:
                return sim_ms
        return boot_ms

    # -- data path -------------------------------------------------------------------

    def _on_open(self, link: Link) -> None:
        self.links[link.link_id] = link
        self.vehicle.add_link(link.link_id, link.kind)
        logger.info("link %s open", link.link_id)

    def _on_close(self, link: Link) -> None:
        self.links.pop(link.link_id, None)
        self.vehicle.remove_link(link.link_id)
        self.router.forget(link.link_id)
        if self.lockstep is not None:
            self.lockstep.forget(link.link_id)
            self._answers.pop(link.link_id, None)
            self._reported.set()
        logger.info("link %s closed", link.link_id)

    def _on_message(self, link: Link, msg: mavlink.MAVLink_message) -> None:
        self._heard_any = True
        lock = self.lockstep
        if lock is not None and _is_lockstep_report(msg):
            reached_ms = self._reported_sim_ms(int(msg.time_boot_ms))
            lock.report(link.link_id, reached_ms, wall_s=time.monotonic())
            self._reported.set()
            self._take_answers(link, reached_ms)
            return  # the sim's own business, not the vehicle's
        if lock is not None and lock.live(link.link_id, wall_s=time.monotonic()):
            # what a lockstep client sends answers what it had heard: it is taken in
            # at a time its next report fixes, not when this host got it here
            self._answers.setdefault(link.link_id, []).append(msg)
            return
        self._uplink(link, msg, self.clock.t)

    def _take_answers(self, link: Link, reached_ms: int) -> None:
        """A lockstep client's messages, sent before it said it had reached ``reached_ms``.

        ``reached_ms`` is on the sim's time (`_reported_sim_ms`).

        The sim has not stepped past that time plus the lead (`Lockstep`), so
        they go in at that time, on any host, whatever the sim's pace.
        """
        answers = self._answers.pop(link.link_id, None)
        if not answers:
            return
        assert self.lockstep is not None
        at = max(reached_ms / 1000.0 + self.lockstep.lead_s, self.clock.t)
        for msg in answers:
            self._uplink(link, msg, at)

    def _flush_answers(self) -> None:
        """Messages of clients no longer waited for (silent, or gone) go in now."""
        assert self.lockstep is not None
        wall_s = time.monotonic()
        for link_id in [k for k in self._answers if not self.lockstep.live(k, wall_s=wall_s)]:
            link = self.links.get(link_id)
            for msg in self._answers.pop(link_id):
                if link is not None:
                    self._uplink(link, msg, self.clock.t)

    def _uplink(self, link: Link, msg: mavlink.MAVLink_message, at: float) -> None:
        """``msg`` from ``link`` into the autopilot at sim time ``at``, through its faults."""
        now = self.clock.t
        for delay in self.faults.uplink(at):
            if at + delay <= now:
                self._deliver(link, msg)
            else:
                heapq.heappush(self._heap, (at + delay, next(self._order), "up", link, msg))

    def _deliver(self, link: Link, msg: mavlink.MAVLink_message) -> None:
        if self.vehicle.rebooting:
            return  # the autopilot is down: nothing is processed or forwarded
        now = self.clock.t
        raw = bytes(msg.get_msgbuf())
        if self.tlog is not None:
            self.tlog.write(now, raw)
        route = self.router.route(link.link_id, msg)
        for other in route.forward:
            target = self.links.get(str(other))
            if target is not None:
                self._send(target, raw, now)
        if route.to_autopilot and msg.get_type() == "SETUP_SIGNING":
            armed, system_id = self.vehicle.armed, self.router.system_id
            said = self.signing.setup(msg, armed=armed, system_id=system_id)
            if said is not None:
                text = mavlink.MAVLink_statustext_message(mavlink.MAV_SEVERITY_INFO, said.encode())
                self._emit([Outgoing(text, link.link_id)], now)
        elif route.to_autopilot:
            self._handle(msg, now, link.link_id)

    def _handle(self, msg: mavlink.MAVLink_message, now: float, link_id: str) -> None:
        try:
            replies = self.vehicle.handle(msg, now, link_id)
        except Exception:
            # a malformed message must not take the autopilot down; count it, tests assert zero
            self.handler_errors += 1
            logger.exception("vehicle failed on %s from link %s", msg.get_type(), link_id)
            return
        self._emit(replies, now)

    def _from_internal_sensor(self, msg: mavlink.MAVLink_message, now: float) -> int:
        """Route one of the sensor's messages; how many copies left on external links."""
        raw = msg.pack(self._sensor_encoder)
        self._sensor_encoder.seq = (self._sensor_encoder.seq + 1) % 256
        if self.tlog is not None:
            self.tlog.write(now, raw)
        route = self.router.route(INTERNAL_SENSOR_LINK, msg)
        copies = 0
        for other in route.forward:
            target = self.links.get(str(other))
            if target is not None:
                copies += self._send(target, raw, now)
        if route.to_autopilot:
            self._handle(msg, now, INTERNAL_SENSOR_LINK)
        return copies

    def _emit(self, outgoing: list[Outgoing], now: float) -> None:
        system_id = self.vehicle.system_id
        for out in outgoing:
            if out.link is None:
                targets = list(self.links.values())
            else:
                one = self.links.get(str(out.link))
                targets = [] if one is None else [one]
            logged = False
            for link in targets:
                data = link.encode(out.message, system_id, out.component_id)
                if self.tlog is not None and not logged:
                    self.tlog.write(now, data)
                    logged = True
                self._send(link, data, now)

    def _send(self, link: Link, data: bytes, now: float) -> int:
        """Send ``data`` through the downlink's faults; the copies that went (or will go)."""
        delays = self.faults.downlink(now)
        for delay in delays:
            if delay <= 0:
                link.send(data)
            else:
                heapq.heappush(self._heap, (now + delay, next(self._order), "down", link, data))
        return len(delays)

    def _log_faults(self) -> None:
        for record in self.faults.drain():
            if self.journal is not None:
                self.journal.fault(record)
            self.fault_counts[record.kind] += 1
            if len(self.fault_log) < 100_000:
                self.fault_log.append(record)
            logger.info("fault at t=%.3f s: %s %s", record.t_s, record.kind, record.detail)

    def _log_state(self, t: float) -> None:
        if self.journal is not None:
            self.journal.state(t, self.vehicle.status(t))
        key = (self.vehicle.mode.value, self.vehicle.armed)
        if key != self._last_mode:
            self._last_mode = key
            logger.info("t=%.2f s: %s, %s", t, key[0], "armed" if key[1] else "disarmed")


def _is_lockstep_report(msg: mavlink.MAVLink_message) -> bool:
    """A companion's SYSTEM_TIME saying how far it has got (no wall time: ``time_unix_usec`` 0)."""
    return (
        msg.get_type() == "SYSTEM_TIME" and msg.time_unix_usec == 0 and msg.get_srcComponent() != 1
    )
