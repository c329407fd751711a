"""One flight over a MAVLink link, as ``fly`` and ``demo`` both make it.

:func:`run_flight` opens the link on the autopilot's clock, records into
``flight.jsonl`` and runs :class:`MissionRunner`; the first Ctrl-C ends the
mission as a failsafe that returns. :func:`outcome_exit_code` is the
commands' exit code for what it produced.
"""

from __future__ import annotations

import asyncio
import contextlib
import signal
from collections.abc import AsyncIterator, Iterator
from dataclasses import dataclass
from pathlib import Path

from companion.config import MissionFile
from companion.errors import LinkLost, LinkNotOpened
from companion.live import LiveFeed, serve
from companion.mavlink.clock import AutopilotClock
from companion.mission.outcome import MissionOutcome
from companion.mission.record import FlightRecord
from companion.mission.resume import Resumed
from companion.mission.runner import MissionRunner
from companion.mission.signing import open_link
from companion.sensors.rehearsal import Rehearsal

__all__ = ["FlightLimits", "outcome_exit_code", "run_flight"]


@dataclass(frozen=True)
class FlightLimits:
    """A flight run unattended (a sweep's task): its wall-time limit [s]."""

    timeout_s: float


def _silent(line: str) -> None:
    """The progress lines of a flight nobody watches."""


def run_flight(
    mission: MissionFile,
    url: str,
    out: Path,
    speedup: float,
    *,
    lockstep: bool = False,
    unattended: FlightLimits | None = None,
    resume: Resumed | None = None,
    rehearsal: Rehearsal | None = None,
    live: tuple[str, int] | None = None,
) -> MissionOutcome:
    """Fly over the link at ``url``, recording into ``out/flight.jsonl``.

    On the autopilot's clock; in ``lockstep``, reporting its progress to the
    fake autopilot (`companion.mavlink.lockstep`). ``unattended`` (a sweep's
    task, off the main thread): nothing said, no signal handlers, and the
    flight given at most its ``timeout_s`` of wall time. ``resume``: continue
    the flight recorded there (`companion.flight.onboard.resume_from`), appending to its record.
    ``rehearsal``: the demo's stand-in for the mission's detector
    (`companion.sensors.rehearsal`), read in place of ``sensor.source``'s device.
    ``live``: serve the live map on (host, port) during the flight (`companion.live`).
    """
    out.mkdir(parents=True, exist_ok=True)
    record_path = out / "flight.jsonl"

    async def go() -> MissionOutcome:
        async with contextlib.AsyncExitStack() as stack:
            clock = AutopilotClock(speedup, lockstep=lockstep)
            try:
                link = await stack.enter_async_context(open_link(mission, url, clock=clock))
            except LinkLost as exc:  # from the transport's open: the vehicle is untouched
                raise LinkNotOpened(f"cannot open the link: {exc}") from exc
            if resume is None:  # a last flight's record stays until this one's
                record_path.unlink(missing_ok=True)
            with FlightRecord(record_path) as record:
                if live is not None:
                    await stack.enter_async_context(live_map(record, *live))
                runner = MissionRunner(
                    mission,
                    link,
                    record,
                    progress_every_s=2.0 * speedup,
                    lockstep=lockstep,
                    say=print if unattended is None else _silent,
                    resume=resume,
                    rehearsal=rehearsal,
                )
                if unattended is not None:
                    async with asyncio.timeout(unattended.timeout_s):
                        return await runner.run()
                with interrupts_abort(runner):
                    return await runner.run()

    return asyncio.run(go())


@contextlib.asynccontextmanager
async def live_map(record: FlightRecord, host: str, port: int) -> AsyncIterator[None]:
    """The live map on ``host:port`` while the flight lasts, fed by ``record``'s every line."""
    feed = LiveFeed()
    record.listeners.append(feed)
    try:
        server = await serve(feed, host, port)
    except OSError as exc:
        raise LinkNotOpened(f"--live {host}:{port}: {exc.strerror or exc}") from exc
    bound = server.sockets[0].getsockname()
    print(f"live map: http://{bound[0]}:{bound[1]}/ (read-only)")
    try:
        yield
    finally:
        server.close()
        record.listeners.remove(feed)


@contextlib.contextmanager
def interrupts_abort(runner: MissionRunner) -> Iterator[None]:
    """The first Ctrl-C (or SIGTERM) ends the mission as a failsafe that returns.

    The vehicle is flown home and the outputs are written from what was
    measured; a second Ctrl-C stops at once (``flight.jsonl`` is kept).
    """
    loop = asyncio.get_running_loop()

    def interrupted(name: str) -> None:
        for sig in (signal.SIGINT, signal.SIGTERM):
            loop.remove_signal_handler(sig)  # the next one is Python's own: stop at once
        runner.say(f"{name}: ending the mission and returning (again to stop at once)")
        runner.abort(f"{name} from the operator")

    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, interrupted, sig.name)
    try:
        yield
    finally:
        for sig in (signal.SIGINT, signal.SIGTERM):
            loop.remove_signal_handler(sig)


def outcome_exit_code(outcome: MissionOutcome) -> int:
    """0 done (a closed boundary that passed its checks), 3 anything else (``outcome.label``)."""
    return 0 if outcome.label == "done" else 3
