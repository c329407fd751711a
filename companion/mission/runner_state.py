"""The mission runner's state, and the small things every part of it uses.

:class:`RunnerState` holds what the runner knows of its flight (the vehicle,
the tracker, the readings queued, the path measured, the counters) and the
helpers each of its parts calls: where the vehicle is, setting a target
(fenced), moving to a phase, announcing an event. The parts are mixins on
it, each one concern: :mod:`companion.mission.guard` (every wait and the
failsafes checked at each), :mod:`companion.mission.streams` (the
background tasks: the sensor, the setpoint stream, the progress line), and
:mod:`companion.mission.runner` (the phases, in order).
"""

from __future__ import annotations

import asyncio
import collections
import contextlib
import logging
import math
from collections.abc import Callable
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.config import MissionFile
from companion.errors import IsolineError, StateTimeout
from companion.mavlink.autopilot import Autopilot
from companion.mavlink.clock import AutopilotClock
from companion.mavlink.connection import MavLink
from companion.mavlink.lockstep import LockstepGate
from companion.mavlink.vehicle import Vehicle
from companion.mission.frame import MissionFrame
from companion.mission.geofence import Geofence
from companion.mission.intake import RawReading, Reading, ReadingIntake
from companion.mission.phases import MissionPhase, PhaseMachine
from companion.mission.record import FlightRecord, utc_now
from companion.mission.resume import Resumed
from companion.sensors import SensorSource, open_source
from companion.sensors.rehearsal import Rehearsal
from companion.tracking.base import PartialBoundary, Tracker, make_tracker
from companion.tracking.records import PathRow, TrackerStatus

__all__ = ["POLL_S", "RunnerState"]

logger = logging.getLogger(__name__)

POLL_S = 0.05  # how often waits look at the state [s, mission clock]
_PROGRESS_EVERY_S = 2.0


class RunnerState:
    """What the runner flying ``mission`` with the vehicle on ``link`` knows, and its helpers.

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
    resume
        The flight to continue (``--resume``): its tracker, rebuilt from the
        readings recorded, is flown on from where it stopped, and this
        flight's records are appended to the same record as its next part
        (`companion.mission.resume`).
    source
        Where the readings come from, when not MAVLink: by default the
        source ``sensor.source`` names (`companion.sensors.open_source`);
        the demo passes its stand-in for the device.
    rehearsal
        The demo's stand-in device (`companion.sensors.rehearsal`), fed by
        the simulator's readings on this link: run with the flight, and in
        lockstep the flight waits for what it wrote until the source has
        taken it in.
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
        resume: Resumed | None = None,
        source: SensorSource | None = None,
        rehearsal: Rehearsal | None = None,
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
        self._gate: LockstepGate | None = None
        if isinstance(link.clock, AutopilotClock) and lockstep:
            # the sim waits while we hold it: so does our clock
            link.clock.holding = lambda: self._held_t() is not None
            self._gate = LockstepGate(link, link.clock, self._held_t)
        self.frame = MissionFrame(mission.origin)
        self.fence = None if self.m.geofence is None else Geofence.from_config(self.m.geofence)
        self.phases = PhaseMachine()
        self.resume = resume
        self.tracker: Tracker = make_tracker(mission) if resume is None else resume.tracker
        self.status: TrackerStatus | None = None
        self.vehicle: Vehicle | None = None
        self.intake: ReadingIntake | None = None
        self.rehearsal = rehearsal
        if source is None and rehearsal is not None:
            source = rehearsal.sensor(self._now_ms)
        self.source = source if source is not None else open_source(mission.sensor, self._now_ms)
        self._pending: list[tuple[float, RawReading]] = []  # (arrival [s], reading) to place
        self.readings: asyncio.Queue[tuple[float, Reading]] = asyncio.Queue()  # (arrival, r)
        self.path: list[tuple[float, float, float]] = []
        self.path_rows: list[PathRow] = []  # each reading's (t [s], UTC, height above home [m])
        self.utc_start = utc_now()  # the mission's: its first part's, when resumed
        self.part_utc_start = self.utc_start  # this flight's
        self._budget_used_s = 0.0  # the time budget spent by the flights before this one [s]
        self._t_offset: float | None = None  # this part's readings' shift onto the tracker's axis
        self._loop_t: tuple[float, float] | None = None  # (first, latest) reading's t, that axis
        self._battery_at_start: float | None = None  # the charge at this flight's transit
        self._track_written = 0  # the track's points in the record so far
        self._track_written_t = -math.inf  # when last written [s, clock]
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
        # readings taken up to this time [ms, the autopilot's] were before the tracking began
        # (`_drain_readings`): dropped by their time, not by whether they had been queued yet
        self._readings_from_ms: int | None = None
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
        if resume is not None:  # what the flights before this one measured
            point = resume.point
            self.path = [(m.xy_m[0], m.xy_m[1], m.value) for m in point.measurements]
            self.path_rows = list(point.rows)
            self.position_accuracies_m = list(point.accuracies_m)
            self.utc_start = point.parts[0].utc_start or self.utc_start
            self._budget_used_s = point.flight_time_s
            if point.measurements:
                self._loop_t = (point.measurements[0].t, point.measurements[-1].t)
            self._looks_reported = len(getattr(self.tracker, "second_looks", []))
            self._false_closures_reported = len(getattr(self.tracker, "false_closures", []))

    def _held_t(self) -> float | None:
        """The arrival [s, clock] of the oldest thing not yet answered; None if none (lockstep).

        A compute under way, a reading queued for the tracking loop that waits
        for it, a new target the setpoint stream has not sent yet.
        """
        held = [] if self._computing_from is None else [self._computing_from]
        if self.rehearsal is not None and (fed := self.rehearsal.held_t()) is not None:
            held.append(fed)  # the demo's device wrote what the source has not taken yet
        if self._queued_t and self._awaiting_reading:  # queued, and about to be taken
            held.append(self._queued_t[0])
        if self._target_changed.is_set():
            held.append(self._target_set_t)
        return min(held) if held else None

    # -- small things -------------------------------------------------------------

    def _now_ms(self) -> int | None:
        """The autopilot's time now [ms] (None until heard): what a source stamps with."""
        if isinstance(self.clock, AutopilotClock):
            return self.clock.autopilot_ms()
        return round(self.clock.now() * 1000.0)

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
        self.record.write("phase", self.clock.now(), phase=to.value, utc=utc_now())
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
