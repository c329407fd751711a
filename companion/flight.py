"""Flights from the command line: ``fly``, ``demo``, ``replay`` and ``check``.

``fly`` connects to an autopilot and runs :class:`MissionRunner`; ``demo``
starts the bundled fake autopilot for the same mission as a child process on
loopback and flies it; ``replay`` re-runs the tracker and the estimation from
a ``flight.jsonl``; ``check`` validates a mission and says what it will cost.
"""

from __future__ import annotations

import asyncio
import contextlib
import csv
import ctypes
import functools
import json
import math
import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import yaml
from numpy.typing import NDArray
from pydantic import ValidationError

from companion.config import (
    ConfigError,
    DoseThreshold,
    MissionConfig,
    MissionFile,
    format_validation_error,
)
from companion.errors import LinkLost, LinkNotOpened
from companion.mavlink.clock import AutopilotClock
from companion.mission.flight_outputs import (
    EstimateOutputs,
    estimate_details,
    estimate_outputs,
    mission_output_args,
    position_band_m,
    write_flight_outputs,
)
from companion.mission.geofence import Geofence
from companion.mission.outcome import MissionOutcome
from companion.mission.record import FlightRecord, measurement_of, read_records, utc_now
from companion.mission.resume import Resumed, read_flight, resume_flight
from companion.mission.runner import MissionRunner
from companion.mission.signing import open_link
from companion.tracking.base import make_tracker
from companion.tracking.contour_looks import SECOND_LOOK_TAIL_M
from companion.tracking.verify import judged_estimate, outcome_label

if TYPE_CHECKING:
    from companion.simulation import SensorTiming, SimulationResult

__all__ = [
    "FlightLimits",
    "Overheads",
    "check",
    "demo",
    "fly",
    "overheads",
    "read_truth",
    "replay",
    "resume_from",
    "simulate_to",
]

FloatArray = NDArray[np.float64]

# Step mode: a multicopter's position loop needs about this long to come to
# rest at a target (the runner measures only once it has) [s]; measured on the
# fake autopilot, whose position gain is PX4's and ArduPilot's order (1.5 /s).
_SETTLE_ALLOWANCE_S = 1.0
# Continuous mode: through MAVLink each of the tracker's answers takes effect
# about this long after its reading (docs/contour.md, "The link's delay") [s].
_LINK_DELAY_S = 0.1
# The contour follower's tracking time over perimeter / cruise through MAVLink,
# rounded up from its 5x runs (1.6-2.3x, second looks and all), to plan on ...
_CONTOUR_TIME_RATIO = 2.0
# ... and their median (run 9: docs/results/contour_mavlink.md), to estimate with
_CONTOUR_LOOP_RATIO = 1.8
# A mouth narrower than the follower's look-ahead is cut across, and the bay
# behind it re-flown in a second look: its way there and the bay at half
# cruise, measured at 1.2-1.3x the bay's length over cruise (the neck's and
# the lobes' looks, docs/results/first_day.md); priced at this x the bay's
# boundary over cruise.
_SECOND_LOOK_RATIO = 1.5
# A mouth: two points of the boundary at least this many times their distance
# apart along it (a bay at least about as deep as it is wide).
_MOUTH_DEPTH_RATIO = 3.0
_CHILD_START_TIMEOUT_S = 60.0  # the fake autopilot's start-up [s, wall]


def read_truth(path: Path) -> FloatArray:
    """A truth polyline CSV (``x_east_m,y_north_m``, as ``fakeautopilot truth`` writes)."""
    with path.open(encoding="utf-8") as fh:
        rows = [r for r in csv.reader(line for line in fh if not line.startswith("#"))]
    if not rows or [c.strip() for c in rows[0][:2]] != ["x_east_m", "y_north_m"]:
        raise ValueError("its first row must be the header x_east_m,y_north_m")
    ring = np.array([r[:2] for r in rows[1:]], dtype=float)
    if len(ring) < 3 or not np.isfinite(ring).all():
        raise ValueError(
            f"{len(ring)} rows of finite x_east_m,y_north_m; a boundary needs 3 or more"
        )
    return ring


def _run_flight(
    mission: MissionFile,
    url: str,
    out: Path,
    speedup: float,
    *,
    lockstep: bool = False,
    unattended: FlightLimits | None = None,
    resume: Resumed | None = None,
) -> MissionOutcome:
    """Fly over the link at ``url``, recording into ``out/flight.jsonl``.

    On the autopilot's clock; in ``lockstep``, reporting its progress to the
    fake autopilot (`companion.mavlink.lockstep`). ``unattended`` (a sweep's
    task, off the main thread): nothing said, no signal handlers, and the
    flight given at most its ``timeout_s`` of wall time. ``resume``: continue
    the flight recorded there (:func:`resume_from`), appending to its record.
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
                runner = MissionRunner(
                    mission,
                    link,
                    record,
                    progress_every_s=2.0 * speedup,
                    lockstep=lockstep,
                    say=print if unattended is None else _silent,
                    resume=resume,
                )
                if unattended is not None:
                    async with asyncio.timeout(unattended.timeout_s):
                        return await runner.run()
                with _interrupts_abort(runner):
                    return await runner.run()

    return asyncio.run(go())


@contextlib.contextmanager
def _interrupts_abort(runner: MissionRunner) -> Iterator[None]:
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


def resume_from(mission: MissionFile, out: Path) -> Resumed:
    """The flight recorded in ``out/flight.jsonl``, its tracker rebuilt, to continue.

    Raises `ResumeRefused` (nothing left to fly, or another mission) or
    `ConfigError` (not a flight record) before anything moves.
    """
    return resume_flight(mission, out / "flight.jsonl")


def fly(
    mission: MissionFile,
    url: str,
    out: Path,
    *,
    speedup: float = 1.0,
    truth_m: FloatArray | None = None,
    title: str = "Isoline flight",
    resume: Resumed | None = None,
) -> tuple[MissionOutcome, dict[str, Any]]:
    """Fly ``mission`` over the link at ``url`` and write the outputs into ``out``.

    A link on which no autopilot ever spoke is :class:`LinkNotOpened` (exit 2),
    with only ``summary.json`` written to say so: nothing flew, nothing was
    measured, and an empty map would look like a flight. ``resume``: continue
    the flight recorded in ``out`` (:func:`resume_from`).
    """
    outcome = _run_flight(mission, url, out, speedup, resume=resume)
    if outcome.failsafe is not None and outcome.failsafe.kind == "connect":
        if resume is not None:  # the record of the flights before stays, to resume again
            raise LinkNotOpened(f"{outcome.failsafe.message} on {url} (nothing flew)")
        (out / "flight.jsonl").unlink(missing_ok=True)
        link = outcome.counters.get("link", {})
        said = {"outcome": "no_link", "connect": url, "message": outcome.failsafe.message}
        said["link"] = link
        (out / "summary.json").write_text(json.dumps(said, indent=2) + "\n", encoding="utf-8")
        raise LinkNotOpened(f"{outcome.failsafe.message} on {url} (nothing flew){_why(link)}")
    summary, written = write_flight_outputs(out, mission, outcome, truth_m=truth_m, title=title)
    summary["files"] = [str(p) for p in [*written, out / "flight.jsonl"]]
    return outcome, summary


def _why(link: dict[str, Any]) -> str:
    """What the link's signing dropped while no autopilot was found, as a hint; or ''.

    >>> _why({"frames_dropped": {"unsigned": 40, "bad_signature": 0, "replayed": 0}})
    '; signing dropped 40 frames (unsigned 40): does the autopilot sign, with this key?'
    """
    dropped = {k: n for k, n in link.get("frames_dropped", {}).items() if n}
    if not dropped:
        return ""
    each = ", ".join(f"{k} {n}" for k, n in dropped.items())
    total = sum(dropped.values())
    return f"; signing dropped {total} frames ({each}): does the autopilot sign, with this key?"


_SERVING_PORT = re.compile(rb"serving on udpin:127\.0\.0\.1:0 -> \('127\.0\.0\.1', (\d+)\)")


@contextlib.contextmanager
def fake_autopilot(
    mission_path: Path,
    *,
    flavour: str,
    speedup: float,
    log: Path,
    signing_key: Path | None = None,
    journal: Path | None = None,
    linger_s: float = 0.0,
) -> Iterator[int]:
    """The bundled fake autopilot as a child process on loopback; yields its UDP port.

    The child binds a port the kernel picks (``udpin:127.0.0.1:0``) and says
    which in its log, so two flights on one host never race for one. It runs
    in a session of its own (a Ctrl-C at the terminal is the companion's to
    act on: it flies the vehicle home), is stopped with its whole process
    group when the flight ends, however it ends, and on Linux dies with the
    process that started it (``PR_SET_PDEATHSIG``), so a companion killed
    outright (a sweep's worker SIGKILLed) leaves no fake behind. With
    ``signing_key`` it signs with that key (and checks, as its mission says);
    with ``journal`` it writes its journal there (``fakeautopilot --journal``),
    and is left running ``linger_s`` of sim time after the flight (by its
    journal's clock; 30 s of wall time at most), for its own failsafes to act.
    """
    extra = [] if signing_key is None else ["--signing-key", str(signing_key)]
    extra += [] if journal is None else ["--journal", str(journal)]
    cmd = [
        sys.executable,
        "-m",
        "fakeautopilot.cli",
        str(mission_path),
        "--listen",
        "udpin:127.0.0.1:0",
        "--flavour",
        flavour,
        "--speedup",
        f"{speedup:g}",
        "--lockstep",
        "--no-status",
        *extra,
    ]
    with log.open("wb") as fh:
        child = subprocess.Popen(
            cmd,
            stdout=fh,
            stderr=subprocess.STDOUT,
            start_new_session=True,
            preexec_fn=_die_with_parent,  # one prctl between fork and exec
        )
        try:
            yield _wait_until_serving(child, log)
            if journal is not None and linger_s > 0:
                _linger(journal, linger_s)
        finally:
            _stop_group(child)


def journal_t(journal: Path) -> float:
    """The sim time of a fake autopilot's journal's last whole line [s]; 0 before there is one."""
    try:
        lines = journal.read_bytes().splitlines()
    except OSError:
        return 0.0
    for line in reversed(lines[-3:]):
        with contextlib.suppress(ValueError, KeyError):
            return float(json.loads(line)["t"])
    return 0.0


def _linger(journal: Path, sim_s: float, wall_s: float = 30.0) -> None:
    until, deadline = journal_t(journal) + sim_s, time.monotonic() + wall_s
    while journal_t(journal) < until and time.monotonic() < deadline:
        time.sleep(0.05)


def _die_with_parent() -> None:
    """In the child, before exec: SIGKILL it when its parent thread exits (Linux only).

    ``prctl`` is looked up in the parent (:data:`_PRCTL`): between fork and exec
    the child only calls it.
    """
    if _PRCTL is not None:
        _PRCTL(_PR_SET_PDEATHSIG, signal.SIGKILL)


_PR_SET_PDEATHSIG = 1  # <linux/prctl.h>
_PRCTL = ctypes.CDLL(None).prctl if sys.platform.startswith("linux") else None


def _stop_group(child: subprocess.Popen[bytes]) -> None:
    """SIGTERM the child's process group, SIGKILL it after 10 s, and reap the child."""
    for sig, wait_s in ((signal.SIGTERM, 10.0), (signal.SIGKILL, None)):
        with contextlib.suppress(ProcessLookupError):
            os.killpg(child.pid, sig)
        try:
            child.wait(timeout=wait_s)
            return
        except subprocess.TimeoutExpired:
            continue


def _wait_until_serving(
    child: subprocess.Popen[bytes], log: Path, timeout_s: float = _CHILD_START_TIMEOUT_S
) -> int:
    """Block until the child says it serves (its log line), in wall time; its UDP port.

    The flight's own connect timeout runs on the sim clock: at ``--speedup
    25`` its 30 s are 1.2 s of wall time, less than a loaded machine needs to
    start a Python process.
    """
    deadline = time.monotonic() + timeout_s
    while (found := _SERVING_PORT.search(log.read_bytes())) is None:
        if child.poll() is not None:
            raise RuntimeError(f"fakeautopilot exited with {child.returncode}; see {log}")
        if time.monotonic() > deadline:
            raise RuntimeError(f"fakeautopilot did not start within {timeout_s:g} s; see {log}")
        time.sleep(0.05)
    return int(found.group(1))


@dataclass(frozen=True)
class FlightLimits:
    """A flight run unattended (a sweep's task): its wall-time limit [s]."""

    timeout_s: float


def _silent(line: str) -> None:
    """The progress lines of a flight nobody watches."""


def demo(
    mission_path: Path,
    mission: MissionFile,
    out: Path,
    *,
    flavour: str,
    speedup: float,
    unattended: FlightLimits | None = None,
    resume: Resumed | None = None,
    journal: Path | None = None,
    linger_s: float = 0.0,
) -> tuple[MissionOutcome, dict[str, Any]]:
    """Start the fake autopilot for ``mission``, fly it, stop it, score the result.

    ``unattended``: as a sweep's task (:func:`_run_flight`). ``resume``: continue
    the flight recorded in ``out``, against a fresh fake autopilot (on the
    ground, its battery new: a battery swap), whose log is
    ``fakeautopilot-N.log`` (N: the part). ``journal``: the fake autopilot's
    journal goes there, and it lingers ``linger_s`` of sim time after the
    flight (:func:`fake_autopilot`).
    """
    from companion.simulation import map_grid, mission_field, truth_rings

    out.mkdir(parents=True, exist_ok=True)
    # the child reads the same mission, with the CLI's overrides applied; with a signing
    # key, it holds the same key and (PX4) requires signing, MAV_SIGN_CFG 2
    signing = mission.link.signing
    data = mission.model_dump(mode="json")
    if signing is not None:
        data["sim"]["vehicle"]["sign_cfg"] = 2
    resolved = out / "mission.resolved.yaml"
    resolved.write_text(yaml.safe_dump(data, sort_keys=False))
    the_field = mission_field(mission)
    with fake_autopilot(
        resolved,
        flavour=flavour,
        speedup=speedup,
        log=out / ("fakeautopilot.log" if resume is None else f"fakeautopilot-{resume.part}.log"),
        signing_key=None if signing is None else signing.key_file,
        journal=journal,
        linger_s=linger_s,
    ) as port:
        outcome = _run_flight(
            mission,
            f"udpout:127.0.0.1:{port}",
            out,
            speedup,
            lockstep=True,
            unattended=unattended,
            resume=resume,
        )
    truth = None
    if outcome.beta is not None:
        rings = truth_rings(
            the_field, outcome.beta, mission.mission.start_m, mission.mission.threshold
        )
        truth = None if rings is None else rings[0]
    grid, label = map_grid(the_field)
    summary, written = write_flight_outputs(
        out,
        mission,
        outcome,
        truth_m=truth,
        field_grid=grid,
        field_label=label,
        title=f"{mission_path.name}: {mission.mission.tracker.label}, {flavour} (MAVLink)",
    )
    summary["files"] = [str(p) for p in [*written, out / "flight.jsonl"]]
    return outcome, summary


def _estimate_label(summary: dict[str, Any], m: MissionConfig) -> str:
    """What the estimate is, for a plot's title: the fit, or the field model's level set;
    for the lawnmower, the level set of its map."""
    if m.tracker.method == "lawnmower":
        how = m.tracker.lawnmower.interpolation
        return f"level set of the {'kriged' if how == 'kriging' else how} map"
    looks = summary.get("second_look", {}).get("looks", 0)
    after = f" after {looks} second look{'s' if looks > 1 else ''}" if looks else ""
    if summary.get("estimate_from") == "level set":
        return f"field model's level set{after}"
    return f"{m.estimator.method} fit{after}"


def simulate_to(
    mission_path: Path, mission: MissionFile, out: Path, *, timing: SensorTiming | None = None
) -> tuple[SimulationResult, dict[str, Any], list[Path]]:
    """Fly ``mission`` offline (``companion simulate``), write its files into ``out``.

    ``timing``: the sensor's and the link's (``SensorTiming``), continuous
    trackers only. Returns the result, the summary written and the files.
    """
    from companion.outputs import write_outputs
    from companion.simulation import map_grid, mission_field, simulate

    m = mission.mission
    utc_start = utc_now()
    result = simulate(mission, timing=timing)
    summary = {"mission_name": mission.name, **result.summary()}
    summary["mission"] = str(mission_path)
    summary["utc_start"], summary["utc_end"] = utc_start, utc_now()
    times = [t for t, _ in result.delta_theta]  # each reading's, in continuous mode
    rows = [(t, "", m.altitude_m) for t in times] if len(times) == len(result.path) else None
    grid, label = map_grid(mission_field(mission))
    band = (
        None
        if result.inner_m is None or result.outer_m is None
        else (
            result.inner_m,
            result.outer_m,
        )
    )
    written = write_outputs(
        out,
        **mission_output_args(mission),
        summary=summary,
        path=result.path,
        estimate_m=result.estimate_m,
        truth_m=result.truth_m,
        field_grid=grid,
        field_label=label,
        reference_m=result.reference_m,
        band_m=band,
        partial=result.partial,
        title=f"{mission_path.name}: {m.tracker.label} + {_estimate_label(summary, m)}",
        home_m=mission.sim.vehicle.home_m,
        path_rows=rows,
    )
    return result, summary, written


def replay(flight: Path, out: Path) -> dict[str, Any]:
    """Re-run the tracker and the estimation from a flight record; write the outputs."""
    from companion.outputs import write_outputs

    r = replay_record(flight)
    write_outputs(
        out,
        **mission_output_args(r.mission),
        summary=r.summary,
        path=r.path,
        estimate_m=r.shown.ring_m,
        reference_m=r.reference_m,
        band_m=r.shown.band_m,
        partial=r.shown.partial,
        title=r.shown.title,
        home_m=r.home_m,
        path_rows=r.rows,
    )
    return r.summary


@dataclass(frozen=True)
class Replayed:
    """What `replay_record` made of a flight record, for `replay` to write."""

    mission: MissionFile
    summary: dict[str, Any]
    path: list[tuple[float, float, float]]
    rows: list[tuple[float, str, float]]
    reference_m: tuple[float, float] | None
    shown: EstimateOutputs  # the ring, band, partial line and title the files show
    home_m: tuple[float, float] | None


_EARTH_M = 2.0e7  # [m]: half the Earth's circumference, the farthest a local x or y can be


def replay_record(flight: Path) -> Replayed:
    """Re-run the tracker and the estimation from a flight record (no files written).

    Raises
    ------
    ConfigError
        The file cannot be read, or is not a flight record (the message names
        the file, and the record at fault).
    """
    try:
        records = [r for r in read_records(flight) if isinstance(r, dict)]
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(flight, "", f"cannot read it: {exc}") from exc
    head = next((r for r in records if r.get("kind") == "mission"), None)
    if head is None:
        raise ConfigError(flight, "", "no mission record: not a flight.jsonl")
    try:
        mission = MissionFile.model_validate(head.get("mission"))
    except ValidationError as exc:
        raise format_validation_error(flight, exc) from exc
    tracker = make_tracker(mission)
    status = tracker.start()
    path, rows = [], []
    for i, r in enumerate(records):
        if r.get("kind") != "measurement":
            continue
        m = measurement_of(r, flight, i)
        low, high = mission.sensor.valid_range
        if not (
            all(math.isfinite(v) for v in (m.t, *m.xy_m))
            and max(map(abs, m.xy_m)) <= _EARTH_M
            and low <= m.value <= high
        ):  # not a reading the flight's intake would have taken, nor a place on Earth
            raise ConfigError(
                flight,
                f"record {i + 1}",
                f"a measurement with t or xy_m not finite, xy_m off the Earth, or a value "
                f"outside sensor.valid_range {list(mission.sensor.valid_range)}: {r}",
            )
        path.append((m.xy_m[0], m.xy_m[1], m.value))
        rows.append((m.t, str(r.get("utc", "")), mission.mission.altitude_m))
        status = tracker.step(m)
    estimate = tracker.estimate(mission.mission.estimator)
    # the autopilot's position accuracy, as the flight's end record has it
    end = next((r for r in reversed(records) if r.get("kind") == "end"), {})
    # judged as the flight judged it, its band as written
    widen_by_m = position_band_m(mission, end.get("position_accuracy_m"))
    estimate, quality, partial = judged_estimate(tracker, estimate, widen_by_m=widen_by_m)
    summary: dict[str, Any] = {
        "mission_name": mission.name,
        "utc_start": end.get("utc_start", ""),
        "utc_end": end.get("utc_end", ""),
        "replayed_from": str(flight),
        "method": mission.mission.tracker.method,
        "outcome": outcome_label(status.state, quality, closed_boundary=estimate is not None),
        "quality": quality,
        "status": status.state.value,
        "beta": tracker.beta,
        "reference_m": None if tracker.reference_m is None else list(tracker.reference_m),
        "samples": len(path),
    }
    summary.update(estimate_details(tracker))
    summary["position_accuracy_m"] = end.get("position_accuracy_m")
    parts = read_flight(flight).parts  # a mission flown in parts: each one's figures
    if len(parts) > 1:
        summary["parts"] = [p.summary() for p in parts]
        summary["utc_start"] = parts[0].utc_start or summary["utc_start"]
    shown = estimate_outputs(mission, estimate, partial, summary, f"replay of {flight}")
    home = None if end.get("home_m") is None else tuple(end["home_m"])
    return Replayed(mission, summary, path, rows, tracker.reference_m, shown, home)


def check(mission: MissionFile, *, resolved: bool = False, simulate_loop: bool = False) -> str:
    """What the mission will do and cost, and what looks wrong in it, as text.

    ``resolved`` puts the whole mission, every default filled in, first.
    The loop is priced from its boundary's length in the file's ``sim.field``
    at the follower's measured rate, or with ``simulate_loop`` flown offline
    (slower: seconds on the paper's scenes, a minute on a field 100 m across).
    """
    m = mission.mission
    lines = []
    if resolved:
        lines.append("# resolved mission (every default filled in)")
        lines.append(yaml.safe_dump(mission.model_dump(mode="json"), sort_keys=False).rstrip())
        lines.append("")
    lines.append(f"mission {mission.name or '(unnamed)'}: {m.tracker.label}, {_threshold(mission)}")
    lines.extend(_scale_lines(mission))
    if m.geofence is None:
        lines.append("geofence: none (targets are not limited)")
    elif m.geofence.kind == "circle":
        lines.append(
            f"geofence: circle of {m.geofence.radius_m:g} m around {tuple(m.geofence.center_m)}"
        )
    else:
        lines.append(f"geofence: polygon of {len(m.geofence.vertices_m)} vertices")
    vehicle = mission.sim.vehicle  # PX4's defaults unless the file's sim section says otherwise
    speed_m_s = flown_speed_m_s(mission)
    cost = overheads(mission)
    transit_s, back_s = cost.transit_s, cost.back_s
    lines.append(
        f"take-off: about {cost.climb_s:.0f} s to {m.altitude_m:g} m "
        "(the budget's clock starts after it)"
    )
    home = _home_m(mission)
    lines.append(
        f"transit to the start: about {transit_s:.0f} s, "
        + (
            f"from the simulated vehicle's home {home}"
            if home is not None
            else "from the origin (for a real flight: from wherever the vehicle takes off)"
        )
    )
    loop_s: float | None = None
    checking_s = 0.0  # the checking second looks' share of loop_s [s]
    perimeter = math.nan
    if m.tracker.method == "lawnmower":
        # the survey's length is the box's and the spacing's, whatever the field
        survey_m, loop_s, rows, end_m = _survey_estimate(mission)
        # it ends at the box's far corner, not back at the start: home is from there
        back_s = _return_estimate(mission, math.dist(end_m, home or (0.0, 0.0)) / speed_m_s)
        lines.append(
            f"survey: {rows} lines {m.tracker.lawnmower.line_spacing_m:g} m apart, "
            f"{survey_m:.0f} m from the start, about {loop_s:.0f} s to fly (cruise, slowing "
            "at each end of a line)"
        )
    elif (loop := _loop_estimate(mission, simulate_loop=simulate_loop)) is None:
        line = "loop: its length is unknown until flown (the file has no sim.field to fly it on)"
        if m.tracker.method == "contour":
            line += (
                f"; plan on about {_CONTOUR_TIME_RATIO / speed_m_s:.1f} s per metre of "
                f"boundary at {speed_m_s:g} m/s (the contour follower through MAVLink: "
                "docs/results/contour_mavlink.md)"
            )
        lines.append(line)
    else:
        perimeter, loop_s, how, checking_s = loop
        lines.append(
            f"loop: simulated boundary {perimeter:.1f} m long, about {loop_s:.0f} s to fly "
            f"({how}, {loop_s / (perimeter / speed_m_s):.1f}x perimeter / speed)"
        )
    default = "" if "vehicle" in mission.sim.model_fields_set else " (PX4's default)"
    lines.append(
        f"return and landing ({m.return_action}): about {back_s:.0f} s, descending at "
        f"{vehicle.land_speed_m_s:g} m/s{default}"
    )
    if loop_s is not None:
        total = transit_s + loop_s + back_s
        verdict = "fits in" if total <= m.time_budget_s else "EXCEEDS"
        lines.append(
            f"estimated flight: {total:.0f} s, {verdict} the budget of {m.time_budget_s:g} s"
        )
        if checking_s > 0:
            lines.append(
                f"  of it, second looks to check the loop: about {checking_s:.0f} s (flown where "
                f"a stretch's band is {m.tracker.contour.second_look_check_ratio:g}x the "
                f"median, as on most loops; a loop measured evenly all round flies none: "
                f"{total - checking_s:.0f} s)"
            )
        contour = m.tracker.contour
        if (
            m.tracker.method == "contour"
            and contour.second_look
            and contour.second_look_count
            and math.isfinite(perimeter)
        ):
            # each look: a transit of at most half the loop, then at most
            # second_look_max_fraction of it at second_look_speed_fraction of cruise
            slow_m_s = contour.second_look_speed_fraction * speed_m_s
            look_s = 0.5 * perimeter / speed_m_s
            look_s += contour.second_look_max_fraction * perimeter / slow_m_s
            most = total + contour.second_look_count * look_s
            verdict = "fits in" if most <= m.time_budget_s else "EXCEEDS"
            lines.append(
                f"second looks: up to {contour.second_look_count}, where the loop may have cut "
                f"something off; with all of them at their longest {most:.0f} s, {verdict} "
                "the budget"
            )
    resolution = reading_resolution(mission)
    if resolution is not None:
        sigma_m, counts, gradient = resolution
        lines.append(
            f"readings: each places the boundary to +/- {sigma_m:.3g} m (the median round it: "
            f"{counts:.3g} counts a reading, and the field's log changes {gradient:.3g} a metre "
            f"across it, {100 * gradient:.3g} %/m)"
        )
        scale_m = m.scale_m or 1.0
        if sigma_m > UNRESOLVED_SCALES * scale_m:
            lines.append(
                f"warning: the readings cannot hold this boundary: +/- {sigma_m:.3g} m each is "
                f"over {UNRESOLVED_SCALES:g} x the mission's scale ({scale_m:g} m); the follower "
                "will wander and end suspect. Fly lower or slower, read less often, or carry a "
                "larger detector (the counts a reading), or choose a level where the field is "
                "steeper"
            )
    lines.extend(f"warning: {w}" for w in mission_warnings(mission))
    return "\n".join(lines)


def _scale_lines(mission: MissionFile) -> list[str]:
    """What ``mission.scale_m`` is and the defaults it sized, for this mission's tracker."""
    m = mission.mission
    s = m.scale_m or 1.0
    if not mission.derived:
        return [f"scale: the paper's defaults (s {s:g}: {mission.scale_why or 'given'})"]
    method = m.tracker.method
    sections = {"mission", f"mission.tracker.{method}"}  # the mission's own, and its tracker's
    if method not in ("contour", "lawnmower"):  # the paper's polar trackers
        sections |= {"mission.tracker", "mission.acquire"}
        if method == "adaptive_ekf":
            sections.add("mission.tracker.ekf")
    out = [
        f"scale: every default length follows s {s:.3g} ({mission.scale_why}); "
        "the file's own keys win, and mission.scale_m (about a third of the region's "
        "width) sets s"
    ]
    out.extend(
        f"  {d.key.removeprefix('mission.')} {_number(d.value)}  ({d.why})"
        for d in mission.derived
        if d.key.rpartition(".")[0] in sections
    )
    return out


def _number(value: float) -> str:
    """A derived value as a person reads it: 15,000 not 1.5e+04, 0.24 not 0.24000000001."""
    return f"{value:,.0f}" if abs(value) >= 1000 else f"{value:.3g}"


def _simulated_boundary(mission: MissionFile) -> tuple[float, FloatArray] | None:
    """(beta, the simulated boundary through the start on a coarse grid), or None."""
    the_field = _field_of(mission)
    m = mission.mission
    beta = mission.beta()
    if beta is None:
        beta = float(the_field.expected(np.asarray(m.start_m)))
    try:
        ring = the_field.truth_boundary(beta, near_m=m.start_m, spacing_m=_coarse_m(the_field))
    except ValueError:
        return None
    return beta, np.asarray(ring, dtype=float)


UNRESOLVED_SCALES = 0.5  # a reading placing the boundary worse than this x scale_m: warned


def reading_resolution(mission: MissionFile) -> tuple[float, float, float] | None:
    """How well one reading places the simulated boundary: (sigma [m], counts, gradient [1/m]).

    A reading of ``N`` counts has ``ln`` error ``1 / sqrt(N)`` (Poisson); over
    a field whose ``ln`` changes by ``g`` a metre across the boundary it
    places the boundary to ``1 / (sqrt(N) g)``. The median round the
    boundary at the threshold; ``N`` is the threshold's counts over one
    period for a sensor in counts per second. None without a simulated field.
    """
    m = mission.mission
    if "field" not in mission.sim.model_fields_set:
        return None
    the_field = _field_of(mission)
    found = _simulated_boundary(mission)
    if found is None:
        return None
    beta, ring = found
    step_m = 0.01 * (m.scale_m or 1.0)
    points = ring[:: max(1, len(ring) // 40)]
    here = the_field.expected(points)
    east = the_field.expected(points + np.array([step_m, 0.0]))
    north = the_field.expected(points + np.array([0.0, step_m]))
    gradient = float(np.median(np.hypot(np.log(east / here), np.log(north / here)) / step_m))
    counts = beta * mission.sensor.counts_per_unit
    if gradient <= 0 or counts <= 0:
        return None
    return 1.0 / (math.sqrt(counts) * gradient), counts, gradient


def map_gap(mission: MissionFile) -> str | None:
    """Why the mission could fly where its raster map has no cells; None if it cannot.

    Where it could fly: inside the geofence, or without one within twice the
    look-ahead of its simulated boundary. Outside its cells a map is taken
    as its edge value, which is no map at all: ``check`` refuses the file.
    """
    raster = mission.sim.field.raster
    if raster is None:
        return None
    m = mission.mission
    the_field = _field_of(mission)
    if m.geofence is not None:
        ring = Geofence.from_config(m.geofence).ring_m()
        where = "inside its geofence"
    else:
        found = _simulated_boundary(mission)
        ring = np.asarray([m.start_m]) if found is None else found[1]
        ring = np.vstack(
            [
                ring + 2.0 * m.tracker.contour.lookahead_m * np.array(d)
                for d in ((1, 1), (1, -1), (-1, 1), (-1, -1))
            ]
        )
        where = "round its boundary (it has no geofence)"
    box = (
        float(ring[:, 0].min()),
        float(ring[:, 0].max()),
        float(ring[:, 1].min()),
        float(ring[:, 1].max()),
    )
    if the_field.covers(box):
        return None
    return (
        f"the map {raster.path} does not cover where the mission can fly {where}: x "
        f"{box[0]:.0f}..{box[1]:.0f}, y {box[2]:.0f}..{box[3]:.0f} m; move it with "
        "sim.field.raster.offset_m or fence the mission inside it"
    )


def _threshold(mission: MissionFile) -> str:
    if mission.mission.threshold == "start":
        return "threshold: the first reading at the start (beta = z(x0))"
    if isinstance(mission.mission.threshold, DoseThreshold):
        return f"threshold {_beta_text(mission)}"
    return f"threshold {_beta_text(mission)} {mission.sensor.units}"


def _beta_text(mission: MissionFile) -> str:
    """The threshold as the crew gave it, and as the tracker follows it."""
    m = mission.mission
    beta = mission.beta()
    assert beta is not None
    if isinstance(m.threshold, DoseThreshold):
        return (
            f"{m.threshold} on the ground = {beta:.4g} {mission.sensor.units} at "
            f"{m.altitude_m:g} m (the detector's calibration and height correction)"
        )
    return f"{beta:g}"


def _coarse_m(the_field: Any) -> float:
    """A grid spacing for ``check``: 150 cells across the field [m].

    The perimeter it prices comes out within about 1 % of the 3 cm truth's,
    in a tenth of the time (a field of seven components took 4 s at 3 cm).
    """
    x0, x1, y0, y1 = the_field.extent_m()
    return float(max(x1 - x0, y1 - y0) / 150.0)


@functools.lru_cache(maxsize=4)
def _field_of(mission: MissionFile) -> Any:
    """The simulated field of a mission, built once for the checks that read it."""
    from companion.simulation import mission_field

    return mission_field(mission)


def _home_m(mission: MissionFile) -> tuple[float, float] | None:
    """Where the simulated vehicle takes off, if the file says; None for a real flight's."""
    if "vehicle" in mission.sim.model_fields_set:
        return tuple(mission.sim.vehicle.home_m)  # type: ignore[return-value]
    return None


def flown_speed_m_s(mission: MissionFile) -> float:
    """The speed the loop is flown at: cruise, held to the simulated vehicle's limit [m/s]."""
    return min(mission.mission.cruise_speed_m_s, mission.sim.vehicle.max_speed_horizontal_m_s)


def mission_warnings(mission: MissionFile) -> list[str]:
    """What in a valid mission would surprise the crew in flight: each a sentence.

    A cruise speed over the vehicle's limit (the autopilot holds it there);
    with a ``sim.field``: a start where the field reads background, and a
    threshold over the field's peak (no region to find).
    """
    m = mission.mission
    out = []
    limit = mission.sim.vehicle.max_speed_horizontal_m_s
    if m.cruise_speed_m_s > limit:
        out.append(
            f"mission.cruise_speed_m_s {m.cruise_speed_m_s:g} is over the simulated vehicle's "
            f"limit of {limit:g} m/s (sim.vehicle.max_speed_horizontal_m_s): it flies at "
            f"{limit:g} m/s, and a real autopilot holds it to its own (PX4 MPC_XY_VEL_MAX, "
            "ArduPilot WPNAV_SPEED)"
        )
    if "field" not in mission.sim.model_fields_set:
        return out
    from companion.tracking.contour_estimate import COUNT_FLOOR

    the_field = _field_of(mission)
    at_start = float(the_field.expected(np.asarray(m.start_m)))
    xs, ys, z = the_field.grid(_coarse_m(the_field))
    peak_m = np.array([xs[int(np.argmax(z)) % len(xs)], ys[int(np.argmax(z)) // len(xs)]])
    peak = float(the_field.expected(peak_m))
    if at_start <= COUNT_FLOOR:
        out.append(
            f"the field reads background at mission.start_m {tuple(m.start_m)} "
            f"(expected {at_start:.2g} {mission.sensor.units}; its peak is {peak:.3g} at "
            f"{tuple(round(float(v), 1) for v in peak_m)}): the tracker will "
            "find no gradient to follow and end no_region; start on or near the boundary"
        )
    beta = mission.beta()
    if beta is not None and beta > peak:
        out.append(
            f"mission.threshold {_beta_text(mission)} is over the field's peak of {peak:.3g} "
            f"{mission.sensor.units}: there is no region to find (the flight ends no_region)"
        )
    return out


@dataclass(frozen=True)
class Overheads:
    """What a mission's flight costs besides its loop [s], as ``check`` prices it."""

    climb_s: float  # take-off to the mission's altitude
    transit_s: float  # from over home to the start, at cruise
    back_s: float  # from the loop's end to disarmed on the ground: return and landing


def overheads(mission: MissionFile) -> Overheads:
    """Take-off, transit, return and landing, from the file's speeds and its vehicle's.

    The vehicle is the file's ``sim.vehicle``: PX4's defaults unless it says otherwise.
    """
    m = mission.mission
    climb_s = m.altitude_m / mission.sim.vehicle.max_speed_up_m_s
    home = _home_m(mission) or (0.0, 0.0)
    transit_s = math.dist(m.start_m, home) / flown_speed_m_s(mission)
    return Overheads(climb_s, transit_s, _return_estimate(mission, transit_s))


def _survey_estimate(
    mission: MissionFile,
) -> tuple[float, float, int, tuple[float, float]]:
    """A lawnmower's path from the start [m], its time [s], its lines and where it ends [m].

    Each line's end is a waypoint the vehicle comes to rest at: it loses
    about cruise / a_max there, braking and speeding up again.
    """
    from companion.evaluation import path_length_m
    from companion.tracking.lawnmower import survey_waypoints

    m = mission.mission
    waypoints = survey_waypoints(m.tracker.lawnmower, start_m=m.start_m)
    path_m = path_length_m([m.start_m, *waypoints])
    stop_s = m.cruise_speed_m_s / mission.sim.vehicle.max_accel_horizontal_m_s2
    seconds = path_m / m.cruise_speed_m_s + len(waypoints) * stop_s
    return path_m, seconds, len(waypoints) // 2, waypoints[-1]


def _loop_estimate(
    mission: MissionFile, *, simulate_loop: bool = False
) -> tuple[float, float, str, float] | None:
    """The loop's boundary length [m], its time [s], how it was found, and the share of it
    [s] that checking second looks may take (0 if none is priced); None if unknown.

    Step mode is flown offline (cheap: the polar trackers do little per
    step); the contour follower's loop at its measured rate through MAVLink,
    ``_CONTOUR_LOOP_RATIO`` times the perimeter over the speed, unless
    ``simulate_loop`` flies it offline (second looks and all: exact for the
    offline follower, but seconds to a minute of compute).
    """
    from companion.evaluation import path_length_m
    from companion.simulation import SensorTiming, simulate

    m = mission.mission
    if "field" not in mission.sim.model_fields_set:
        return None  # the default field is not this site's
    the_field = _field_of(mission)
    beta = mission.beta()
    if beta is None:
        beta = float(the_field.expected(np.asarray(m.start_m)))
    try:  # a coarse grid: the perimeter to a per cent, in a fraction of a second
        truth = the_field.truth_boundary(beta, near_m=m.start_m, spacing_m=_coarse_m(the_field))
    except ValueError:
        return None
    perimeter = path_length_m(truth)
    speed_m_s = flown_speed_m_s(mission)
    if make_tracker(mission).mode == "step":
        # every target costs its leg, coming to rest there and the dwell: count
        # them by flying the mission offline (the legs are short: settling rules)
        flown = simulate(mission, score=False)
        legs = [(x, y) for x, y, _ in flown.path]
        loop_s = path_length_m(legs) / speed_m_s + len(legs) * (
            _SETTLE_ALLOWANCE_S + m.sample_dwell_s
        )
        return perimeter, loop_s, f"{m.tracker.method}, flown offline point to point", 0.0
    if simulate_loop:
        # fly it offline with the link's delay, second looks and all
        flown = simulate(mission, score=False, timing=SensorTiming(command_delay_s=_LINK_DELAY_S))
        return perimeter, flown.flight_time_s, f"{m.tracker.method}, flown offline", 0.0
    rate = "the contour follower's" if m.tracker.method == "contour" else "the follower's"
    loop_s = _CONTOUR_LOOP_RATIO * perimeter / speed_m_s
    how = f"{rate} median rate through MAVLink"
    contour = m.tracker.contour
    checking_s = 0.0
    if m.tracker.method == "contour" and contour.second_look and contour.second_look_count:
        mending_s, checking_s, said = _second_looks(mission, truth, perimeter)
        loop_s += mending_s + checking_s
        how += said
    return perimeter, loop_s, how + "; --simulate flies it offline", checking_s


def _second_looks(
    mission: MissionFile, truth: FloatArray, perimeter_m: float
) -> tuple[float, float, str]:
    """The contour follower's second looks: the time [s] of those at mouths (which mend a
    cut) and of the others (which check a loop), and what the estimate says of them.

    It flies one at each mouth, up to ``second_look_count``, and on nearly
    every loop longer than two looks ``second_look_check_count`` in all (on a
    loop that passes its checks, a stretch ``second_look_check_ratio`` times
    the median band is found on almost any; the first look goes to the
    widest, a mouth's cut where there is one). Each is priced as a transit across the region
    (its boundary over pi, a circle's diameter) at cruise and the look's
    stretch at ``second_look_speed_fraction`` of it; a look at a mouth narrower than
    the look-ahead re-flies the bay behind it (``_SECOND_LOOK_RATIO`` x the
    bay over cruise), if that is longer.
    """
    m = mission.mission
    contour = m.tracker.contour
    speed_m_s = flown_speed_m_s(mission)
    stretch_m = (
        contour.second_look_lead_m
        + contour.second_look_length_m
        + (m.scale_m or 1.0) * SECOND_LOOK_TAIL_M
    )
    plain_s = perimeter_m / math.pi / speed_m_s
    plain_s += stretch_m / (contour.second_look_speed_fraction * speed_m_s)
    # a boundary shorter than two looks' spans is flown round evenly: no stretch's band
    # stands out (scene-small, 2.8 m round: its widest 1.14x the median; no look flew)
    room = min(contour.second_look_count, int(perimeter_m // (2.0 * stretch_m)))
    mouths = narrow_mouths(truth, contour.lookahead_m, room)
    mending_s = sum(max(plain_s, _SECOND_LOOK_RATIO * bay_m / speed_m_s) for _, bay_m in mouths)
    # the first looks check the loop (the widest stretch: a mouth's cut, where there is one)
    checking = max(0, min(contour.second_look_check_count, room) - len(mouths))
    checking_s = plain_s * checking
    count = len(mouths) + checking
    if not count:
        return 0.0, 0.0, ""
    said = f", and {count} second look{'s' if count > 1 else ''}"
    if mouths:
        widths = " and ".join(f"{w:.2g} m" for w, _ in mouths)
        bays = " and ".join(f"{b:.1f} m" for _, b in mouths)
        said += (
            f", {len(mouths)} of them at {'mouths' if len(mouths) > 1 else 'a mouth'} "
            f"{widths} wide, narrower than the {contour.lookahead_m:g} m look-ahead (the loop "
            f"cuts across; the {bays} of boundary behind re-flown)"
        )
    return mending_s, checking_s, said


def narrow_mouths(
    boundary: FloatArray, narrower_than_m: float, most: int
) -> list[tuple[float, float]]:
    """The narrowest mouths of a closed boundary: (width, the bay's length behind it) [m].

    A mouth is two of the boundary's points closer than ``narrower_than_m``
    whose shorter way round between them is at least ``_MOUTH_DEPTH_RATIO``
    times that: a neck between two lobes, or the entrance to a bay. At most
    ``most`` of them, narrowest first, each with a bay apart from the others'.
    """
    along = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(boundary, axis=0).T))])
    length = float(along[-1])
    if length <= 0.0:
        return []
    s = np.linspace(0.0, length, 400, endpoint=False)
    pts = np.column_stack([np.interp(s, along, boundary[:, i]) for i in (0, 1)])
    width = np.hypot(*(pts[:, None, :] - pts[None, :, :]).transpose(2, 0, 1))
    apart = np.abs(s[:, None] - s[None, :])
    bay = np.minimum(apart, length - apart)
    width[(bay <= 0.0) | (bay < _MOUTH_DEPTH_RATIO * width) | (width >= narrower_than_m)] = np.inf
    found: list[tuple[float, float]] = []
    while len(found) < most and np.isfinite(width).any():
        i, j = np.unravel_index(int(np.argmin(width)), width.shape)
        found.append((float(width[i, j]), float(bay[i, j])))
        # the same bay's other mouths, and pairs astride this one, are the same look
        lo, hi = sorted((int(i), int(j)))
        inside = np.zeros(len(s), dtype=bool)
        if hi - lo <= len(s) // 2:
            inside[lo : hi + 1] = True
        else:
            inside[hi:] = inside[: lo + 1] = True
        for end in (s[i], s[j]):
            gap = np.abs(s - end)
            inside |= np.minimum(gap, length - gap) < _MOUTH_DEPTH_RATIO * narrower_than_m
        width[inside, :] = np.inf
        width[:, inside] = np.inf
    return found


def _return_estimate(mission: MissionFile, transit_s: float) -> float:
    """Seconds from the loop's end (near the start) to disarmed on the ground.

    ``rtl``: climb to the return altitude if below it, fly home (the transit,
    ``transit_s``, the other way), descend at the landing speed; ``land``:
    descend where the loop ended. Then the autopilot's wait before it disarms.
    """
    m, vehicle = mission.mission, mission.sim.vehicle
    height_m = m.altitude_m
    seconds = vehicle.disarm_landed_s
    if m.return_action == "rtl":
        seconds += max(vehicle.return_alt_m - height_m, 0.0) / vehicle.max_speed_up_m_s
        height_m = max(height_m, vehicle.return_alt_m)
        seconds += transit_s
    return seconds + height_m / vehicle.land_speed_m_s


def outcome_exit_code(outcome: MissionOutcome) -> int:
    """0 done (a closed boundary that passed its checks), 3 anything else (``outcome.label``)."""
    return 0 if outcome.label == "done" else 3
