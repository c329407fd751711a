"""The mission runner: the asyncio shell that flies a tracker through MAVLink.

It owns no science. Each phase of :mod:`companion.mission.phases` is one
method; the tracker (sans-IO) decides where to go, the runner gets the
vehicle there, feeds the readings back, and writes everything down.

Task tree, all inside one ``asyncio.TaskGroup`` (see docs/architecture.md)::

    MissionRunner.run
    ├── Vehicle (its state task)          companion.mavlink.vehicle
    ├── _read_sensor    NAMED_VALUE_FLOAT -> ReadingIntake -> queue
    ├── _stream         setpoints at mission.setpoint_rate_hz, only while in control
    ├── _report         progress line and STATUSTEXT
    └── _fly            the phases, in order; failsafes raise out of its waits

Failsafes are checked at every wait of ``_fly`` (:meth:`MissionRunner._guard`).
A pilot taking over stops the setpoint stream at once: the streamer sends
only while the heartbeat shows our mode (OFFBOARD on PX4, GUIDED on
ArduPilot), so the first heartbeat of another mode ends it.
"""

from __future__ import annotations

import asyncio
import collections
import contextlib
import logging
import math
from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.config import MissionFile
from companion.errors import (
    CommandDenied,
    CommandError,
    FailsafeTriggered,
    IsolineError,
    StateTimeout,
)
from companion.evaluation import path_length_m
from companion.mavlink.autopilot import Autopilot
from companion.mavlink.clock import AutopilotClock
from companion.mavlink.command import Commander
from companion.mavlink.connection import MavLink
from companion.mavlink.discovery import discover_autopilot
from companion.mavlink.lockstep import report_progress
from companion.mavlink.setpoint import global_position_target, local_position_target
from companion.mavlink.state import Alert
from companion.mavlink.vehicle import Vehicle
from companion.mission.arrival import arrived, lead_point
from companion.mission.counters import flight_counters
from companion.mission.flight_outputs import position_band_m
from companion.mission.frame import MissionFrame
from companion.mission.geofence import Geofence
from companion.mission.intake import RawReading, Reading, ReadingIntake
from companion.mission.outcome import MissionOutcome
from companion.mission.phases import MissionPhase, PhaseMachine
from companion.mission.progress import doing
from companion.mission.record import FlightRecord, PathRow, utc_now
from companion.tracking.base import BoundaryEstimate, PartialBoundary, Tracker, make_tracker
from companion.tracking.records import Measurement, TrackerState, TrackerStatus
from companion.tracking.verify import judged_estimate, quality_record

__all__ = ["MissionOutcome", "MissionRunner"]

logger = logging.getLogger(__name__)

T = TypeVar("T")

_ARM_ATTEMPTS = 4
# Sends of one command before it counts as lost (1 s apart): on a link that
# loses 20 % each way a command and its ack get through 64 % of the time, so
# 3 sends fail 5 % of the time and 8 fail 0.03 %.
_COMMAND_ATTEMPTS = 8
_TAKEOFF_ATTEMPTS = 3
_RETRY_WAIT_S = 2.0
_POLL_S = 0.05  # how often waits look at the state [s, mission clock]
_PRIME_S = 1.5  # PX4: setpoints streamed this long before OFFBOARD is asked for
_OFFBOARD_ATTEMPTS = 3
_LINK_ALIVE_S = 1.0  # the autopilot heard this recently: the link is up [s]
_SILENCE_S = 0.5  # a silence this long may end PX4's OFFBOARD (COM_OF_LOSS_T 1 s, with losses)
_CONNECT_TIMEOUT_S = 30.0
_PREFLIGHT_TIMEOUT_S = 180.0
_PROGRESS_EVERY_S = 2.0
_STATUSTEXT_EVERY_S = 10.0
# our mode lost with an autopilot alert (STATUSTEXT CRITICAL or worse) this recent, or
# arriving within the wait after: the autopilot's own failsafe, not the pilot [s]
_ALERT_RECENT_S = 3.0
_ALERT_WAIT_S = 1.0


class MissionRunner:
    """Flies ``mission`` with the vehicle on ``link``.

    Parameters
    ----------
    mission
        The validated mission file.
    link
        An open :class:`MavLink` (its clock is the mission clock: sim time
        with ``--speedup``).
    record
        The open flight record.
    say
        Where progress lines go (default: ``print``).
    progress_every_s
        Mission-clock seconds between progress lines (on an `AutopilotClock`,
        scaled by the speed the autopilot is measured to run at over the one
        its hint asked for).
    offload_compute
        Run the tracker's steps and the estimate in a worker thread, so a
        slow fit never stalls the setpoint stream or the heartbeat (PX4 leaves
        OFFBOARD after ``COM_OF_LOSS_T`` without setpoints). Tests on a fake
        clock turn it off to stay deterministic.
    lockstep
        Say how far in the autopilot's time the runner has got, for the fake
        autopilot's lockstep (`companion.mavlink.lockstep`); the link's clock
        must be an `AutopilotClock`.
    """

    def __init__(
        self,
        mission: MissionFile,
        link: MavLink,
        record: FlightRecord,
        *,
        say: Callable[[str], None] = print,
        progress_every_s: float = _PROGRESS_EVERY_S,
        offload_compute: bool = True,
        lockstep: bool = False,
    ) -> None:
        self.mission = mission
        self.m = mission.mission
        self.link = link
        self.clock = link.clock
        self.record = record
        self.say = say
        self.progress_every_s = progress_every_s
        self.offload_compute = offload_compute
        if lockstep and not isinstance(link.clock, AutopilotClock):
            raise ValueError("lockstep needs the link on an AutopilotClock")
        self.lockstep = lockstep
        if isinstance(link.clock, AutopilotClock) and lockstep:
            # the sim waits while we hold it: so does our clock
            link.clock.holding = lambda: self._held_t() is not None
        self.frame = MissionFrame(mission.origin)
        self.fence = None if self.m.geofence is None else Geofence.from_config(self.m.geofence)
        self.phases = PhaseMachine()
        self.tracker: Tracker = make_tracker(mission)
        self.status: TrackerStatus | None = None
        self.vehicle: Vehicle | None = None
        self.intake: ReadingIntake | None = None
        self.readings: asyncio.Queue[tuple[float, Reading]] = asyncio.Queue()  # (arrival, r)
        self.path: list[tuple[float, float, float]] = []
        self.path_rows: list[PathRow] = []  # each reading's (t [s], UTC, height above home [m])
        self.utc_start = utc_now()
        self.track: list[tuple[float, float]] = []
        self.events: list[str] = []
        self.fence_clamps = 0
        self.setpoint_m: tuple[float, float] | None = None  # None: stream nothing
        self.setpoint_speed_m_s: float | None = None  # the tracker's cap on the speed towards it
        self._looks_reported = 0  # the contour tracker's second looks announced so far
        self._false_closures_reported = 0  # ... and its closures that failed their checks
        self.quality: dict[str, Any] | None = None  # the estimate's checks, once judged
        self._measured: PartialBoundary | None = None  # ... and the line kept where none passed
        self._judged = False
        self.position_accuracies_m: list[float] = []  # GPS_RAW_INT h_acc at each reading fed
        self.priming = False  # PX4: stream before OFFBOARD is ours
        self.setpoints_sent = 0
        self.latencies_s: list[float] = []  # reading arrival -> next setpoint [s, clock]
        self.compute_s = 0.0  # the tracker's and estimator's compute, on the clock [s]
        self.step_compute_s = 0.0  # ... of which the tracker's steps, while tracking
        self._fed_arrival_t: float | None = None
        self._target_changed = asyncio.Event()
        self._target_set_t = 0.0  # when the target not yet streamed was set [s, clock]
        self._computing_from: float | None = None  # a compute under way since [s, clock]
        self._queued_t: collections.deque[float] = collections.deque()  # readings' arrivals
        self._awaiting_reading = False  # the tracking loop waits on the readings queue
        self._flight_start_t: float | None = None
        self._last_reading_t: float | None = None
        self._sensor_needed_t: float | None = None  # the phase that needs readings began [s]
        self._silent_since: float | None = None  # the autopilot is silent since [s, clock]
        self._abort: str | None = None  # abort(): why, until the guard acts on it
        self._silence: tuple[float, float] | None = None  # the last silence: (ended, lasted) [s]
        self._control_mode = ""
        self._waiting = ""  # what a pause waits for, for the progress line ("" while flying)
        self.speed_limit_m_s: float | None = None  # the autopilot's, as read at preflight
        self._shown_fraction = 0.0  # the loop's fraction as last shown: it never goes back

    # -- entry -----------------------------------------------------------------

    async def run(self) -> MissionOutcome:
        """Fly the whole mission; never raises for a failsafe (see the outcome)."""
        failsafe: FailsafeTriggered | None = None
        estimate: BoundaryEstimate | None = None
        self.record.write("mission", self.clock.now(), mission=self.mission.model_dump(mode="json"))
        self.say(f"waiting up to {_CONNECT_TIMEOUT_S:g} s for an autopilot's heartbeat")
        try:
            found = await discover_autopilot(self.link, timeout_s=_CONNECT_TIMEOUT_S)
        except IsolineError as exc:
            return self._finish(FailsafeTriggered("connect", str(exc), returns=False), None)
        self.say(f"autopilot: {found.autopilot.name}, system {found.system_id}")
        if isinstance(self.clock, AutopilotClock):
            self.clock.follow(found.system_id)  # its time, not another system's
        commander = Commander(self.link, max_attempts=_COMMAND_ATTEMPTS)
        vehicle = Vehicle(self.link, found, commander=commander)
        async with vehicle, asyncio.TaskGroup() as tasks:
            self.vehicle = vehicle
            self.intake = ReadingIntake(
                self.mission.sensor, autopilot_system_id=vehicle.target[0], on_reading=self._took
            )
            self._control_mode = "OFFBOARD" if self._px4 else "GUIDED"
            helpers = [
                tasks.create_task(self._read_sensor()),
                tasks.create_task(self._stream()),
                tasks.create_task(self._report()),
            ]
            if self.lockstep:
                assert isinstance(self.clock, AutopilotClock)
                helpers.append(
                    tasks.create_task(report_progress(self.link, self.clock, self._held_t))
                )
            try:
                estimate = await self._fly()
            except FailsafeTriggered as exc:
                failsafe = exc
                await self._fail_safe(exc)
                estimate = await self._estimate()
            except (CommandError, StateTimeout) as exc:
                failsafe = FailsafeTriggered(
                    self.phases.phase.value, str(exc), returns=self._airborne
                )
                await self._fail_safe(failsafe)
                estimate = await self._estimate()
            finally:
                self.setpoint_m = None
                for task in helpers:
                    task.cancel()
        partial = await self._partial() if estimate is None else None
        return self._finish(failsafe, estimate, partial)

    # -- the phases --------------------------------------------------------------

    async def _fly(self) -> BoundaryEstimate | None:
        v = self._vehicle
        await v.request_telemetry()
        self._phase(MissionPhase.PREFLIGHT)
        await self._wait(
            lambda s: s.is_armable and s.home is not None and s.global_position is not None,
            "armable with home set",
            _PREFLIGHT_TIMEOUT_S,
            guarded=False,
        )
        await self._say_the_speed()
        self._phase(MissionPhase.ARM)
        if self.m.takeoff == "manual":
            await self._await_handover()
            self._phase(MissionPhase.TRANSIT)
        else:
            await self._arm_and_take_off()
            self._phase(MissionPhase.TRANSIT)
        self._flight_start_t = self.clock.now()
        await self._go_to(self.m.start_m, "the start")
        self._phase(MissionPhase.ACQUIRE)
        self._sensor_needed_t = self.clock.now()  # a sensor never heard is silent from here
        status = self._tracker_start()
        if self.tracker.mode == "step":
            await self._track_in_steps(status)
        else:
            await self._track_continuously(status)
        return await self._estimate_and_return()

    async def _say_the_speed(self) -> None:
        """Say the speed the loop will be flown at: cruise, or the autopilot's limit if lower."""
        limit_m_s, param = await self._vehicle.speed_limit_m_s()
        cruise = self.m.cruise_speed_m_s
        self.speed_limit_m_s = limit_m_s
        if limit_m_s is None:
            self._event(f"speed: cruise {cruise:g} m/s (the autopilot did not say its {param})")
        elif cruise > limit_m_s:
            self._event(
                f"speed: cruise {cruise:g} m/s is over the autopilot's {param} of "
                f"{limit_m_s:g} m/s: the vehicle flies at {limit_m_s:g} m/s",
                severity=mavlink.MAV_SEVERITY_WARNING,
            )
        else:
            self._event(f"speed: cruise {cruise:g} m/s (the autopilot's {param}: {limit_m_s:g})")

    async def _arm_and_take_off(self) -> None:
        v = self._vehicle
        if not self._px4:
            await v.set_mode("GUIDED")
        for attempt in range(1, _ARM_ATTEMPTS + 1):
            try:
                await v.arm()
                break
            except CommandError as exc:
                self._event(f"arm attempt {attempt} refused: {exc}")
                if attempt == _ARM_ATTEMPTS:
                    raise
                await self.clock.sleep(_RETRY_WAIT_S)
        self._phase(MissionPhase.TAKEOFF)
        altitude = self._altitude_m
        home = v.state.home
        assert home is not None
        for attempt in range(1, _TAKEOFF_ATTEMPTS + 1):
            if self._px4:  # param7 is AMSL on PX4, relative on ArduPilot
                params = (0.0, 0.0, 0.0, math.nan, math.nan, math.nan, home.alt_m + altitude)
            else:
                params = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, altitude)
            try:
                await v.command(mavlink.MAV_CMD_NAV_TAKEOFF, *params)
                await self._wait(
                    lambda s: (
                        s.global_position is not None and s.global_position.relative_alt_m > 0.3
                    ),
                    "climbing",
                    8.0,
                    guarded=False,
                )
                break
            except (CommandError, StateTimeout) as exc:
                position = v.state.global_position
                if position is not None and position.relative_alt_m > 0.3:
                    # an earlier send took and its ack was lost: the vehicle climbs, and
                    # ArduPilot refuses the repeat once it is off the ground
                    self._event(f"takeoff: climbing (the repeat was refused: {exc})")
                    break
                # ArduPilot accepts a takeoff before its EKF is settled and then
                # does not climb: check, wait, retry.
                self._event(f"takeoff attempt {attempt} failed: {exc}")
                if attempt == _TAKEOFF_ATTEMPTS:
                    raise
                await self.clock.sleep(_RETRY_WAIT_S)
                if not v.state.armed:
                    await v.arm()
        await self._wait(
            lambda s: (
                s.global_position is not None and s.global_position.relative_alt_m > 0.9 * altitude
            ),
            f"at {altitude:g} m",
            60.0,
            guarded=False,
        )
        await self._take_control()

    async def _take_control(self) -> None:
        """Hold here with our setpoints and make our mode the vehicle's."""
        v = self._vehicle
        self._set_target(self._position_m())  # fenced like any target
        if self._px4:
            self.priming = True  # PX4 refuses OFFBOARD without a setpoint stream
            for attempt in range(1, _OFFBOARD_ATTEMPTS + 1):
                await self.clock.sleep(_PRIME_S)
                try:
                    await v.set_mode("OFFBOARD")
                    break
                except CommandDenied as exc:
                    # TEMPORARILY_REJECTED: PX4 saw a gap in the stream; stream on, ask again
                    if exc.result != mavlink.MAV_RESULT_TEMPORARILY_REJECTED:
                        raise
                    self._event(f"OFFBOARD attempt {attempt} refused: {exc}")
                    if attempt == _OFFBOARD_ATTEMPTS:
                        raise
            self.priming = False
        elif v.state.mode != "GUIDED":
            await v.set_mode("GUIDED")
        self._event(f"in control ({self._control_mode})")

    async def _await_handover(self) -> None:
        """``takeoff: manual``: the pilot flies up and switches to our mode."""
        self._event(f"waiting for the pilot to take off and switch to {self._control_mode}")
        self.priming = self._px4
        self.setpoint_m = None
        wait_s = self.m.failsafes.handback_wait_s
        since = self.clock.now()
        while True:
            s = self._vehicle.state
            if self._px4 and s.global_position is not None:
                self._set_target(self._position_m())  # a live hold point to hand over to
            if s.armed and s.in_air and s.mode == self._control_mode:
                break
            if self.clock.now() - since > wait_s:
                self.priming = False
                self.setpoint_m = None
                raise FailsafeTriggered(
                    "handover",
                    f"the pilot did not switch to {self._control_mode} within {wait_s:g} s",
                    returns=False,
                )
            await self.clock.sleep(_POLL_S)
        self.priming = False
        self._set_target(self._position_m())
        self._event("pilot handed over")

    async def _go_to(self, xy_m: tuple[float, float], what: str) -> None:
        """Fly to ``xy_m`` and settle there: within the tolerance and at rest."""
        self._set_target(xy_m)
        distance = math.dist(self._position_m(), xy_m)
        # judge only samples taken after the vehicle had the target: before it
        # moves, a vehicle at rest one short step away looks settled already
        sent_ms = self._vehicle.state.time_boot_ms or 0

        def settled(s: Any) -> bool:
            return arrived(
                s,
                self._vehicle.tracker.global_history,
                self.frame,
                goal=self.setpoint_m or xy_m,
                sent_ms=sent_ms,
                tolerance_m=self.m.settle_tolerance_m,
                cruise_m_s=self.m.cruise_speed_m_s,
            )

        await self._wait(settled, what, 30.0 + 4.0 * distance / self.m.cruise_speed_m_s)

    def _tracker_start(self) -> TrackerStatus:
        status = self.tracker.start()
        self._note_status(status)
        return status

    async def _track_in_steps(self, status: TrackerStatus) -> None:
        """Step mode: fly to each target, settle, dwell, feed the mean reading."""
        while status.target is not None:
            await self._go_to(status.target.xy_m, "the next target")
            m = await self._dwell()
            status = await self._feed(m)

    async def _dwell(self) -> Measurement:
        self._drain_readings()
        start_ms = self._vehicle.state.time_boot_ms or 0  # the autopilot's clock
        got: list[Reading] = []
        deadline = self.clock.now() + self.m.sample_dwell_s
        while self.clock.now() < deadline or not got:
            reading = await self._next_reading()
            if reading.time_boot_ms >= start_ms - 1:
                got.append(reading)
        xs = np.array([r.xy_m for r in got])
        value = float(np.mean([r.value for r in got]))
        x, y = xs.mean(axis=0)
        return Measurement(self.clock.now(), (float(x), float(y)), value)

    async def _track_continuously(self, status: TrackerStatus) -> None:
        """Continuous mode: every reading goes to the tracker as it arrives."""
        self._drain_readings()
        while status.target is not None:
            self._set_target(status.target.xy_m)
            self.setpoint_speed_m_s = status.target.speed_m_s
            reading = await self._next_reading()
            m = Measurement(reading.time_boot_ms / 1000.0, reading.xy_m, reading.value)
            status = await self._feed(m)

    async def _feed(self, m: Measurement) -> TrackerStatus:
        self.record.measurement(m)
        accuracy = self._vehicle.state.gps_accuracy_m
        if accuracy is not None:
            self.position_accuracies_m.append(accuracy)
        self.path.append((m.xy_m[0], m.xy_m[1], m.value))
        position = self._vehicle.state.global_position
        height_m = None if position is None else position.relative_alt_m
        self.path_rows.append((m.t, utc_now(), height_m))
        before = self.compute_s
        status = await self._compute(self.tracker.step, m)
        self.step_compute_s += self.compute_s - before
        self._note_status(status)
        return status

    async def _compute(self, function: Callable[[Any], T], argument: Any) -> T:
        """``function(argument)``, in a worker thread when ``offload_compute``.

        The time it takes, on the mission's clock, adds to ``compute_s``: at a
        sim speed-up k it is k times the wall time, which a benchmark may take out.
        """
        started = self.clock.now()
        self._computing_from = started
        try:
            if self.offload_compute:
                return await asyncio.to_thread(function, argument)
            return function(argument)
        finally:
            self._computing_from = None
            self.compute_s += self.clock.now() - started

    def _held_t(self) -> float | None:
        """The arrival [s, clock] of the oldest thing not yet answered; None if none (lockstep).

        A compute under way, a reading queued for the tracking loop that waits
        for it, a new target the setpoint stream has not sent yet.
        """
        held = [] if self._computing_from is None else [self._computing_from]
        if self._queued_t and self._awaiting_reading:  # queued, and about to be taken
            held.append(self._queued_t[0])
        if self._target_changed.is_set():
            held.append(self._target_set_t)
        return min(held) if held else None

    def _note_status(self, status: TrackerStatus) -> None:
        previous = self.status
        self.status = status
        self.record.status(self.clock.now(), status)
        if status.state is TrackerState.TRACKING and self.phases.phase is MissionPhase.ACQUIRE:
            self._phase(MissionPhase.TRACK)
            ref = status.reference_m
            where = "" if ref is None else f", O_ref ({ref[0]:.2f}, {ref[1]:.2f}) m"
            beta = "from the first reading" if status.beta is None else f"{status.beta:g} counts"
            self._event(f"threshold beta = {beta}{where}: tracking")
        looks: list[dict[str, Any]] = getattr(self.tracker, "second_looks", [])  # contour only
        if len(looks) > self._looks_reported:
            self._looks_reported = len(looks)
            x, y = looks[-1]["centre_m"]
            self._event(
                f"second look {len(looks)}: to the stretch at ({x:.1f}, {y:.1f}) m, "
                f"band {looks[-1]['stretch_band_before_m']:.2f} m"
            )
        false: list[dict[str, Any]] = getattr(self.tracker, "false_closures", [])
        if len(false) > self._false_closures_reported:
            self._false_closures_reported = len(false)
            self._event(
                f"closure {len(false)} not believed ({false[-1]['why']}): flying on round the loop",
                severity=mavlink.MAV_SEVERITY_WARNING,
            )
        if status.state.terminal and (previous is None or not previous.state.terminal):
            self._event(f"tracker {status.state.value} {status.message}".strip())

    async def _estimate_and_return(self) -> BoundaryEstimate | None:
        self._phase(MissionPhase.ESTIMATE)
        self._waiting = "computing the boundary's estimate and its checks"
        estimate = await self._estimate()
        self._waiting = ""
        self._phase(MissionPhase.RETURN)
        await self._return()
        self._phase(MissionPhase.DONE)
        return estimate

    async def _estimate(self) -> BoundaryEstimate | None:
        """The tracker's estimate, if it passes its checks as it will be written; else None."""
        try:
            estimate = await self._compute(self.tracker.estimate, self.m.estimator)
        except ValueError as exc:
            self._event(f"no estimate: {exc}")
            return None
        note = getattr(self.tracker, "estimate_note", "")
        if note:
            self._event(note, severity=mavlink.MAV_SEVERITY_WARNING)
        accuracy_m = np.median(self.position_accuracies_m) if self.position_accuracies_m else None
        widen_by_m = position_band_m(self.mission, accuracy_m)
        try:  # the checks and, where there is no boundary, the line measured: off the loop
            judged = await self._compute(
                lambda found: judged_estimate(self.tracker, found, widen_by_m=widen_by_m), estimate
            )
        except (ValueError, np.linalg.LinAlgError) as exc:
            self._event(f"no partial boundary: {exc}")
            return None
        written, self.quality, self._measured = judged
        self._judged = True
        if estimate is not None and written is None and self.quality is not None:
            failed = [name for name, v in self.quality["checks"].items() if v == "fail"]
            self._event(
                f"the boundary failed its checks ({', '.join(failed)}): not written as closed",
                severity=mavlink.MAV_SEVERITY_WARNING,
            )
        return written

    async def _partial(self) -> PartialBoundary | None:
        """What the tracker measured of a boundary it did not close; None if nothing."""
        partial = self._measured
        if not self._judged:  # the estimate was never judged: a tracker that raised
            try:
                partial = await self._compute(lambda _: self.tracker.partial_boundary(), None)
            except (ValueError, np.linalg.LinAlgError) as exc:
                self._event(f"no partial boundary: {exc}")
                return None
        if partial is not None:
            self._event(
                f"no closed boundary: keeping the {partial.length_m:.1f} m of it measured "
                "(boundary_partial.geojson)"
            )
        return partial

    async def _return(self) -> None:
        v = self._vehicle
        self.setpoint_m = None  # stop streaming before handing the vehicle back
        if not v.state.in_air and not v.state.armed:
            return
        if self.m.return_action == "rtl":
            await v.command(mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH)
        else:
            await v.command(mavlink.MAV_CMD_NAV_LAND, 0, 0, 0, math.nan, math.nan, math.nan, 0)
        self._event(f"returning ({self.m.return_action})")
        home = v.state.home
        distance = 0.0 if home is None else math.dist(self._position_m(), self._home_m())
        await self._wait(
            lambda s: not s.armed and not s.in_air,
            "landed and disarmed",
            90.0 + 3.0 * distance / self.m.cruise_speed_m_s,
            guarded=False,
        )

    async def _fail_safe(self, failsafe: FailsafeTriggered) -> None:
        """After a failsafe: stop commanding; return if it asks for it."""
        self.setpoint_m = None
        self._event(f"FAILSAFE {failsafe}", severity=mavlink.MAV_SEVERITY_CRITICAL)
        if not self.phases.phase.terminal:  # the progress lines say so from here on
            self._phase(MissionPhase.ABORTED)
        if failsafe.returns and self._airborne:
            try:
                await self._return()
            except (CommandError, StateTimeout, FailsafeTriggered) as exc:
                self._event(f"return after failsafe failed: {exc}")

    def _finish(
        self,
        failsafe: FailsafeTriggered | None,
        estimate: BoundaryEstimate | None,
        partial: PartialBoundary | None = None,
    ) -> MissionOutcome:
        if failsafe is not None and not self.phases.phase.terminal:
            self.phases.advance(MissionPhase.ABORTED)
        end = self.clock.now()
        outcome = MissionOutcome(
            phase=self.phases.phase,
            failsafe=failsafe,
            status=self.status,
            estimate=estimate,
            partial=partial,
            beta=self.tracker.beta,
            reference_m=self.tracker.reference_m,
            path=list(self.path),
            path_rows=list(self.path_rows),
            utc_start=self.utc_start,
            utc_end=utc_now(),
            track_m=list(self.track),
            flight_time_s=0.0 if self._flight_start_t is None else end - self._flight_start_t,
            counters=flight_counters(self),
            events=list(self.events),
            quality=self.quality if self._judged else quality_record(self.tracker, None),
        )
        self.record.write("end", end, **outcome.summary())
        return outcome

    # -- waiting, with the failsafes -----------------------------------------------

    async def _wait(
        self, condition: Callable[[Any], bool], what: str, timeout_s: float, *, guarded: bool = True
    ) -> None:
        deadline = self.clock.now() + timeout_s
        while True:
            if guarded:
                await self._guard()
            state = self._vehicle.state
            if condition(state):
                return
            if self.clock.now() > deadline:
                raise StateTimeout(what, timeout_s)
            await self.clock.sleep(_POLL_S)

    async def _next_reading(self) -> Reading:
        """The next accepted reading; the sensor failsafe guards the wait."""
        while True:
            await self._guard()
            with contextlib.suppress(TimeoutError):
                async with self.clock.timeout(_POLL_S):  # wake on arrival, guard meanwhile
                    self._awaiting_reading = True
                    try:
                        arrival_t, reading = await self.readings.get()
                    finally:
                        self._awaiting_reading = False
                    if self._queued_t:
                        self._queued_t.popleft()
                    self._fed_arrival_t = arrival_t
                    return reading

    def _drain_readings(self) -> None:
        while not self.readings.empty():
            self.readings.get_nowait()
        self._queued_t.clear()

    def abort(self, why: str) -> None:
        """End the mission at the next check, as a failsafe that returns (the operator's)."""
        self._abort = why

    async def _guard(self) -> None:
        """Check every failsafe; pause, or raise :class:`FailsafeTriggered`."""
        if self._abort is not None:
            why, self._abort = self._abort, None
            raise FailsafeTriggered("operator_abort", why, returns=True)
        s = self._vehicle.state
        f = self.m.failsafes
        now = self.clock.now()
        heard_t = self._last_heard_t()
        self._note_silence(now, heard_t)
        self._end_if_rebooted()
        # the pilot, or the autopilot's own failsafe, took the vehicle: never fight them
        if s.mode != self._control_mode and not self.priming and self.setpoint_m is not None:
            self.setpoint_m = None
            alert = await self._autopilot_alert(since=now - _ALERT_RECENT_S)
            self._end_if_rebooted()  # its heartbeat may come before the telemetry that shows it
            if alert is not None:
                mode = self._vehicle.state.mode
                self._event(f"the autopilot left {self._control_mode} itself: {alert.text}")
                raise FailsafeTriggered(
                    "autopilot_failsafe", f"{alert.text} (now {mode})", returns=False
                )
            silence = self._silence
            if silence is not None and now - silence[0] < _ALERT_RECENT_S:
                # its alert was lost with the rest: the mode came back changed after a
                # silence that PX4's offboard timeout (COM_OF_LOSS_T, 1 s) would end
                why = (
                    f"the autopilot left {self._control_mode} for {s.mode} after "
                    f"{silence[1]:.1f} s without a link (its own failsafe, most likely; "
                    "no alert was heard)"
                )
                self._event(why)
                raise FailsafeTriggered("autopilot_failsafe", why, returns=False)
            self._event(f"pilot took over (mode {s.mode}): stopped commanding")
            if not f.resume_after_takeover:
                raise FailsafeTriggered(
                    "pilot_takeover", f"mode changed to {s.mode}", returns=False
                )
            await self._wait_for_handback()
        # the link: nothing heard from the autopilot for link_timeout_s
        if heard_t is not None and now - heard_t > f.link_timeout_s:
            await self._ride_out_link_loss()
        # the sensor: silent for sensor_timeout_s while the autopilot is heard (its
        # readings come over the same link: a quiet link is the link failsafe's)
        last_reading_t = (
            self._last_reading_t if self._last_reading_t is not None else self._sensor_needed_t
        )
        if (
            last_reading_t is not None
            and now - last_reading_t > f.sensor_timeout_s
            and self._link_alive()
        ):
            await self._hold_for_sensor()
        # budget and battery trigger the return
        if self._flight_start_t is not None and now - self._flight_start_t > self.m.time_budget_s:
            raise FailsafeTriggered("time_budget", f"{self.m.time_budget_s:g} s used", returns=True)
        remaining = None if s.battery is None else s.battery.remaining
        if remaining is not None and remaining < f.battery_reserve_fraction and self._airborne:
            raise FailsafeTriggered(
                "battery_reserve",
                f"{100 * remaining:.0f} % left, reserve {100 * f.battery_reserve_fraction:.0f} %",
                returns=True,
            )

    def _end_if_rebooted(self) -> None:
        s = self._vehicle.state
        if s.reboot_t is not None and not s.armed:  # up again disarmed, its home and state gone
            self.setpoint_m = None
            why = f"the autopilot rebooted (its clock started again): now {s.mode}, disarmed"
            raise FailsafeTriggered("autopilot_reboot", why, returns=False)

    async def _autopilot_alert(self, *, since: float) -> Alert | None:
        """The autopilot's alert since ``since`` [s, clock], waiting briefly for one.

        PX4 and ArduPilot announce their own failsafes (offboard or GPS lost,
        battery, geofence) by a STATUSTEXT of severity CRITICAL or worse, about
        when their heartbeat shows the new mode: it may come just after it.
        """
        deadline = self.clock.now() + _ALERT_WAIT_S
        while True:
            alert = self._vehicle.state.alert
            if alert is not None and alert.t >= since:
                return alert
            if self.clock.now() >= deadline:
                return None
            await self.clock.sleep(_POLL_S)

    async def _wait_for_handback(self) -> None:
        """Until the pilot switches back to our mode; the mission ends if they land instead."""
        self._event(f"waiting for the pilot to switch back to {self._control_mode}")
        wait_s = self.m.failsafes.handback_wait_s
        since = self.clock.now()
        while (s := self._vehicle.state).mode != self._control_mode:
            if not s.armed:
                raise FailsafeTriggered(
                    "pilot_takeover",
                    f"the pilot landed and disarmed (mode {s.mode})",
                    returns=False,
                )
            if self.clock.now() - since > wait_s:
                raise FailsafeTriggered(
                    "pilot_takeover", f"not handed back within {wait_s:g} s", returns=False
                )
            await self.clock.sleep(_POLL_S)
        self._set_target(self._position_m())
        self._event("pilot handed back: resuming")

    async def _ride_out_link_loss(self) -> None:
        f = self.m.failsafes
        held, self.setpoint_m = self.setpoint_m, None
        self._event("link lost: stopped streaming, keeping the data, waiting")
        self._waiting = "waiting for the autopilot's link"
        lost_at = self.clock.now()
        while True:
            heard_t = self._last_heard_t()
            if heard_t is not None and heard_t > lost_at:
                break
            if self.clock.now() - lost_at > f.link_wait_s:
                raise FailsafeTriggered(
                    "link_lost", f"nothing heard for {f.link_wait_s:g} s", returns=False
                )
            await self.clock.sleep(_POLL_S)
        back_at = self.clock.now()
        self._event(f"link back after {back_at - lost_at:.1f} s")
        # judge the mode by a heartbeat sent after the outage, not the one before it
        # (PX4 may have left OFFBOARD meanwhile: its heartbeat saying so is not here yet)
        while (self._vehicle.state.last_heartbeat_t or -math.inf) < back_at:
            if self.clock.now() - back_at > f.link_timeout_s:
                raise FailsafeTriggered(
                    "link_lost", "telemetry is back but no heartbeat", returns=False
                )
            await self.clock.sleep(_POLL_S)
        mode = self._vehicle.state.mode
        if mode != self._control_mode:
            raise FailsafeTriggered(
                "link_lost", f"the autopilot left {self._control_mode} (now {mode})", returns=False
            )
        self._waiting = ""
        self.setpoint_m = held
        self._last_reading_t = self.clock.now()

    async def _hold_for_sensor(self) -> None:
        f = self.m.failsafes
        target = self.setpoint_m
        self._set_target(self._position_m())
        never = self._last_reading_t is None
        self._event(
            f"sensor: no reading in {f.sensor_timeout_s:g} s since {self.phases.phase} began: "
            "holding position"
            if never
            else "sensor silent: holding position"
        )
        self._waiting = "holding position, waiting for the sensor"
        silent_at = self.clock.now()
        while self.readings.empty():
            heard_t = self._last_heard_t()
            if heard_t is not None and self.clock.now() - heard_t > f.link_timeout_s:
                await self._ride_out_link_loss()  # raises unless the vehicle is still ours
                silent_at = self.clock.now()
            if self.clock.now() - silent_at > f.sensor_hold_s:
                waited_s = f.sensor_timeout_s + f.sensor_hold_s
                raise FailsafeTriggered(
                    "sensor_silent",
                    f"sensor: no reading in {waited_s:g} s (check the sensor's link and "
                    f"component id {self.mission.sensor.component_id})"
                    if never
                    else f"no valid reading for {waited_s:g} s",
                    returns=True,
                )
            await self.clock.sleep(_POLL_S)
        self._event("sensor back: resuming")
        self._waiting = ""
        if target is not None:
            self._set_target(target)

    def _note_silence(self, now: float, heard_t: float | None) -> None:
        """Remember the last silence from the autopilot over ``_SILENCE_S``: (ended at, lasted)."""
        if heard_t is None:
            return
        if now - heard_t > _SILENCE_S:
            self._silent_since = heard_t if self._silent_since is None else self._silent_since
        elif self._silent_since is not None:
            self._silence = (now, now - self._silent_since)
            self._silent_since = None

    def _link_alive(self) -> bool:
        heard_t = self._last_heard_t()
        return heard_t is not None and self.clock.now() - heard_t < _LINK_ALIVE_S

    def _last_heard_t(self) -> float | None:
        """When anything last came from the autopilot [s, clock].

        The heartbeat alone is 1 Hz: on a lossy radio three in a row go
        missing often enough to call the link lost when it is not (and on PX4
        the pause in the stream that follows then ends OFFBOARD). Telemetry at
        5-10 Hz says the link is alive as well.
        """
        system_id, component_id = self._vehicle.target
        times = [self._vehicle.state.last_heartbeat_t]
        for kind in ("GLOBAL_POSITION_INT", "ATTITUDE"):
            latest = self.link.latest(kind, system_id=system_id, component_id=component_id)
            times.append(None if latest is None else latest[1])
        known = [t for t in times if t is not None]
        return max(known) if known else None

    # -- background tasks ------------------------------------------------------------

    async def _read_sensor(self) -> None:
        intake = self.intake
        assert intake is not None
        pending: list[tuple[float, RawReading]] = []  # (arrival [s], reading)
        # Positions wake this task too: a reading is placed as soon as the
        # position sample that covers its time has arrived.
        with self.link.subscribe("NAMED_VALUE_FLOAT", "GLOBAL_POSITION_INT", maxlen=1024) as sub:
            while True:
                with contextlib.suppress(TimeoutError):
                    async with self.clock.timeout(_POLL_S):
                        msg = await sub.get()
                        if msg.get_type() == "GLOBAL_POSITION_INT":
                            await asyncio.sleep(0)  # the vehicle's state task applies it first
                        else:
                            raw = intake.accept(msg, msg.get_srcSystem(), msg.get_srcComponent())
                            if raw is not None:
                                pending.append((self.clock.now(), raw))
                # place what the position history now covers, in time order
                latest = self._vehicle.state.global_position
                latest_ms = None if latest is None else latest.time_boot_ms
                still: list[tuple[float, RawReading]] = []
                for arrival_t, raw in pending:
                    placed = intake.place(raw, self._position_at, latest_ms)
                    if isinstance(placed, Reading):
                        self._last_reading_t = self.clock.now()
                        self.readings.put_nowait((arrival_t, placed))
                        self._queued_t.append(arrival_t)
                    elif placed is not None:
                        still.append((arrival_t, placed))
                pending = still

    def _took(self, time_boot_ms: int, value: float, rejected: str) -> None:
        self.record.reading(self.clock.now(), time_boot_ms, value, rejected)

    def _position_at(self, time_boot_ms: int) -> tuple[float, float] | None:
        p = self._vehicle.global_position_at(time_boot_ms)
        return None if p is None else self.frame.to_local(p.lat_deg, p.lon_deg)

    async def _stream(self) -> None:
        """Setpoints at the mission's rate, only while we hold the vehicle."""
        period = 1.0 / self.m.setpoint_rate_hz
        while True:
            # at the stream's rate, and at once when a new target is set
            with contextlib.suppress(TimeoutError):
                async with self.clock.timeout(period):
                    await self._target_changed.wait()
            self._target_changed.clear()
            s = self._vehicle.state
            if s.global_position is not None:
                xy = self.frame.to_local(s.global_position.lat_deg, s.global_position.lon_deg)
                if not self.track or math.dist(xy, self.track[-1]) > 0.02:
                    self.track.append(xy)
            if self.setpoint_m is None or (not self.priming and s.mode != self._control_mode):
                continue  # nothing to hold, or the pilot (or the autopilot) has it: send nothing
            goal = self.setpoint_m
            velocity = None
            if self._speed_limited:
                # A continuous tracker's target sits ahead of the vehicle, and an
                # autopilot flies to a position target at its own top speed. So the
                # vehicle is sent towards it at cruise speed instead (slower when
                # the target is near): a point one stream period ahead of it, with
                # that velocity as the feed-forward (what the offline simulation
                # flies, and what the tracker expects).
                speed_m_s = self.m.cruise_speed_m_s
                if self.setpoint_speed_m_s is not None:
                    speed_m_s = min(speed_m_s, self.setpoint_speed_m_s)
                goal, velocity = lead_point(self._position_m(), goal, speed_m_s, period)
            self._send_setpoint(goal, velocity)

    def _send_setpoint(
        self, xy_m: tuple[float, float], velocity_m_s: tuple[float, float] | None = None
    ) -> None:
        """One setpoint at ``xy_m``; with ``velocity_m_s`` (x east, y north) as feed-forward."""
        v = self._vehicle
        alt = self._altitude_m
        ned = None if velocity_m_s is None else (velocity_m_s[1], velocity_m_s[0], 0.0)
        if self.m.setpoint_frame == "global":
            lat, lon = self.frame.to_global(xy_m)
            msg = global_position_target(
                lat,
                lon,
                alt,
                target=v.target,
                time_boot_ms=self.link.time_boot_ms,
                velocity_ned_m_s=ned,
            )
        else:
            home = v.state.home
            assert home is not None
            hx, hy = self._home_m()
            msg = local_position_target(
                home.north_m + (xy_m[1] - hy),
                home.east_m + (xy_m[0] - hx),
                home.down_m - alt,
                target=v.target,
                time_boot_ms=self.link.time_boot_ms,
                velocity_ned_m_s=ned,
            )
        self.link.send(msg)
        self.setpoints_sent += 1
        if self._fed_arrival_t is not None:
            self.latencies_s.append(self.clock.now() - self._fed_arrival_t)
            self._fed_arrival_t = None

    async def _report(self) -> None:
        last_text = -math.inf
        while True:
            every_s = self.progress_every_s
            if isinstance(self.clock, AutopilotClock) and self.clock.following:
                # as often in wall time as asked, at the speed the autopilot really runs
                every_s *= self.clock.rate / self.clock.speedup_hint
            await self.clock.sleep(every_s)
            line = self._progress_line()
            self.say(line)
            now = self.clock.now()
            if now - last_text >= _STATUSTEXT_EVERY_S:
                self._statustext(line[:50])
                last_text = now

    def _progress_line(self) -> str:
        left = ""
        if self._flight_start_t is not None:
            remaining = self.m.time_budget_s - (self.clock.now() - self._flight_start_t)
            left = f", {remaining:.0f} s of budget left"
        return (
            f"[{self.phases.phase.value:8s}] {self._doing()}, "
            f"{len(self.path)} samples, path {path_length_m(self.track):.1f} m{left}"
        )

    def _doing(self) -> str:
        """What the progress line says the vehicle is doing, or what it waits for."""
        text, self._shown_fraction = doing(
            self.phases.phase,
            waiting=self._waiting,
            status=self.status,
            tracker=self.tracker,
            altitude_m=self.m.altitude_m,
            shown_fraction=self._shown_fraction,
        )
        return text

    # -- small things -------------------------------------------------------------

    @property
    def _vehicle(self) -> Vehicle:
        assert self.vehicle is not None
        return self.vehicle

    @property
    def _speed_limited(self) -> bool:
        return self.tracker.mode == "continuous" and self.phases.phase in (
            MissionPhase.ACQUIRE,
            MissionPhase.TRACK,
        )

    @property
    def _px4(self) -> bool:
        return self._vehicle.autopilot.autopilot is Autopilot.PX4

    @property
    def _airborne(self) -> bool:
        return self.vehicle is not None and (self.vehicle.state.in_air or self.vehicle.state.armed)

    @property
    def _altitude_m(self) -> float:
        limits = self.m.altitude_limits
        return min(max(self.m.altitude_m, limits.min_m), limits.max_m)

    def _position_m(self) -> tuple[float, float]:
        p = self._vehicle.state.global_position
        if p is None:
            raise StateTimeout("a position fix", 0.0)
        return self.frame.to_local(p.lat_deg, p.lon_deg)

    def home_or_none(self) -> list[float] | None:
        """Where the vehicle took off, in the mission's frame [m]; None if never heard."""
        if self.vehicle is None or self.vehicle.state.home is None:
            return None
        return list(self._home_m())

    def _home_m(self) -> tuple[float, float]:
        home = self._vehicle.state.home
        assert home is not None
        return self.frame.to_local(home.lat_deg, home.lon_deg)

    def _set_target(self, xy_m: tuple[float, float]) -> None:
        if self.fence is not None and not self.fence.contains(xy_m):
            clamped = self.fence.clamp(xy_m)
            self.fence_clamps += 1
            if self.fence_clamps == 1 or self.fence_clamps % 20 == 0:
                self._event(
                    f"geofence: target ({xy_m[0]:.1f}, {xy_m[1]:.1f}) moved inside "
                    f"({self.fence_clamps} so far)",
                    severity=mavlink.MAV_SEVERITY_WARNING,
                )
            xy_m = clamped
        if xy_m != self.setpoint_m:
            if not self._target_changed.is_set():
                self._target_set_t = self.clock.now()
            self._target_changed.set()
        self.setpoint_m = xy_m

    def _phase(self, to: MissionPhase) -> None:
        self.phases.advance(to)
        self.record.write("phase", self.clock.now(), phase=to.value)
        self.say(f"phase: {to.value}")

    def _event(self, text: str, *, severity: int = mavlink.MAV_SEVERITY_INFO) -> None:
        logger.info("%s", text)
        self.events.append(text)
        self.record.write("event", self.clock.now(), text=text)
        self.say(text)
        self._statustext(text)

    def _statustext(self, text: str, severity: int = mavlink.MAV_SEVERITY_INFO) -> None:
        with contextlib.suppress(IsolineError):
            self.link.send(
                mavlink.MAVLink_statustext_message(severity, ("Isoline: " + text)[:50].encode())
            )
