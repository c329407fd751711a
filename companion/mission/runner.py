"""The mission runner: the asyncio shell that flies a tracker through MAVLink.

It owns no science. Each phase of :mod:`companion.mission.phases` is one
method; the tracker (sans-IO) decides where to go, the runner gets the
vehicle there, feeds the readings back, and writes everything down.

Task tree, all inside one ``asyncio.TaskGroup`` (see docs/architecture.md)::

    MissionRunner.run
    ├── Vehicle (its state task)          companion.mavlink.vehicle
    ├── _read_sensor    NAMED_VALUE_FLOAT -> ReadingIntake -> queue
    ├── _read_source    or a source of our own (sensor.source) -> ReadingIntake.take
    ├── _stream         setpoints at mission.setpoint_rate_hz, only while in control
    ├── _report         progress line and STATUSTEXT
    └── _fly            the phases, in order; failsafes raise out of its waits

Failsafes are checked at every wait of ``_fly`` (:meth:`MissionRunner._guard`,
in :mod:`companion.mission.guard`; the background tasks are in
:mod:`companion.mission.streams`, the state all share in
:mod:`companion.mission.runner_state`).
A pilot taking over stops the setpoint stream at once: the streamer sends
only while the heartbeat shows our mode (OFFBOARD on PX4, GUIDED on
ArduPilot), so the first heartbeat of another mode ends it.
"""

from __future__ import annotations

import asyncio
import dataclasses
import math
from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.errors import (
    CommandDenied,
    CommandError,
    FailsafeTriggered,
    IsolineError,
    StateTimeout,
)
from companion.estimation import region_measures
from companion.mavlink.clock import AutopilotClock
from companion.mavlink.command import Commander
from companion.mavlink.discovery import discover_autopilot
from companion.mavlink.state import LandedState
from companion.mavlink.vehicle import Vehicle
from companion.mission.arrival import arrived
from companion.mission.counters import flight_counters
from companion.mission.flight_outputs import position_band_m
from companion.mission.guard import FailsafeGuard
from companion.mission.intake import Reading, ReadingIntake
from companion.mission.outcome import (
    MissionOutcome,
    ground_station_boundary,
    ground_station_outcome,
)
from companion.mission.phases import MissionPhase
from companion.mission.record import utc_now
from companion.mission.runner_state import POLL_S
from companion.mission.signing import setup_signing
from companion.mission.streams import RunnerStreams
from companion.tracking.base import BoundaryEstimate, PartialBoundary, visible_ring
from companion.tracking.records import Measurement, TrackerState, TrackerStatus
from companion.tracking.verify import judged_estimate, quality_record

__all__ = ["MissionOutcome", "MissionRunner"]

T = TypeVar("T")

_ARM_ATTEMPTS = 4
# Sends of one command before it counts as lost (1 s apart): on a link that
# loses 20 % each way a command and its ack get through 64 % of the time, so
# 3 sends fail 5 % of the time and 8 fail 0.03 %.
_COMMAND_ATTEMPTS = 8
_TAKEOFF_ATTEMPTS = 3
_RETRY_WAIT_S = 2.0
_PRIME_S = 1.5  # PX4: setpoints streamed this long before OFFBOARD is asked for
_OFFBOARD_ATTEMPTS = 3
_REJOIN_READINGS_BACK = 5  # a resumed loop is joined again this many readings before it stopped
_CONNECT_TIMEOUT_S = 30.0
_PREFLIGHT_TIMEOUT_S = 180.0
_LANDED_WAIT_S = 3.0  # resumed: wait this long for the landed state [s]


class MissionRunner(FailsafeGuard, RunnerStreams):
    """Flies ``mission`` with the vehicle on ``link`` (the parameters: :class:`RunnerState`)."""

    # -- entry -----------------------------------------------------------------

    async def run(self) -> MissionOutcome:
        """Fly the whole mission; never raises for a failsafe (see the outcome)."""
        failsafe: FailsafeTriggered | None = None
        estimate: BoundaryEstimate | None = None
        if self.resume is None:
            mission = self.mission.model_dump(mode="json")
            self.record.write("mission", self.clock.now(), mission=mission)
        else:
            point = self.resume.point
            self.record.write(
                "resume",
                self.clock.now(),
                part=self.resume.part,
                readings_before=len(point.measurements),
                last_t=point.last_t,
                stop_m=None if point.stop_m is None else list(point.stop_m),
                utc=self.part_utc_start,
            )
            where = "" if point.stop_m is None else " at ({:.1f}, {:.1f}) m".format(*point.stop_m)
            self.say(
                f"resume: part {self.resume.part}, after {len(point.measurements)} readings; "
                f"the loop stopped{where} ({self.resume.status.state.value})"
            )
        if self._gate is not None:
            self._gate.start()  # from here the fake's sim waits for us
        self.say(f"waiting up to {_CONNECT_TIMEOUT_S:g} s for an autopilot's heartbeat")
        try:
            found = await discover_autopilot(self.link, timeout_s=_CONNECT_TIMEOUT_S)
        except IsolineError as exc:
            return self._finish(FailsafeTriggered("connect", str(exc), returns=False), None)
        self.say(f"autopilot: {found.autopilot.name}, system {found.system_id}")
        signing = self.mission.link.signing
        if signing is not None and signing.setup:
            try:
                await setup_signing(self.link, found, required=signing.required)
            except IsolineError as exc:
                return self._finish(FailsafeTriggered("connect", str(exc), returns=False), None)
            self.say("signing: the autopilot took the key (SETUP_SIGNING) and signs")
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
                *([tasks.create_task(self._read_source())] if self.source else []),
                *([tasks.create_task(self.rehearsal.run(self.link))] if self.rehearsal else []),
                tasks.create_task(self._stream()),
                tasks.create_task(self._report()),
            ]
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
            lambda s: (
                (s.is_armable or (self.resume is not None and s.armed))
                and s.home is not None
                and s.global_position is not None
            ),
            "armable with home set",
            _PREFLIGHT_TIMEOUT_S,
            guarded=False,
        )
        await self._say_the_speed()
        self._phase(MissionPhase.ARM)
        if self.resume is not None and await self._flying():
            # the companion died in the air: the autopilot's own failsafe has it (PX4's
            # COM_OBL_RC_ACT after COM_OF_LOSS_T; ArduPilot holds after GUID_TIMEOUT)
            self._event(f"resume: the vehicle is in the air ({v.state.mode}): taking it back")
            await self._take_control()
            self._phase(MissionPhase.TRANSIT)
        elif self.m.takeoff == "manual":
            await self._await_handover()
            self._phase(MissionPhase.TRANSIT)
        else:
            await self._arm_and_take_off()
            self._phase(MissionPhase.TRANSIT)
        self._flight_start_t = self.clock.now()
        battery = v.state.battery
        self._battery_at_start = None if battery is None else battery.remaining
        goal, what = self._first_goal()
        await self._go_to(goal, what)
        self._phase(MissionPhase.ACQUIRE)
        self._sensor_needed_t = self.clock.now()  # a sensor never heard is silent from here
        if self.resume is not None and self.resume.point.measurements:
            status = self.resume.status  # the tracker as the flight before left it
            self._note_status(status)
        else:
            status = self._tracker_start()
        if self.tracker.mode == "step":
            await self._track_in_steps(status)
        else:
            await self._track_continuously(status)
        return await self._estimate_and_return()

    def _first_goal(self) -> tuple[tuple[float, float], str]:
        """Where the transit goes: the start; resumed, where the loop stopped.

        A step tracker goes straight to the target it had set next. A
        continuous one goes to the place of its reading ``_REJOIN_READINGS_BACK``
        before the last, so that it flies over where it stopped at speed and
        along the loop, as the unbroken flight did, not from rest there: over
        14 kill points of the demo that took the resumed flights' median
        Hausdorff from 1.17x the unbroken flight's to 1.05x
        (docs/results/resume.md).
        """
        if self.resume is None or self.resume.point.stop_m is None:
            return self.m.start_m, "the start"
        target = self.resume.status.target
        if self.tracker.mode == "step" and target is not None:
            return target.xy_m, "the next target"
        back = self.resume.point.measurements[-_REJOIN_READINGS_BACK:]
        return back[0].xy_m, "where the loop stopped"

    async def _flying(self) -> bool:
        """Whether the vehicle is in the air: its landed state, once heard (3 s at most)."""
        await self._wait(
            lambda s: s.landed_state is not LandedState.UNDEFINED, "", _LANDED_WAIT_S,
            guarded=False, raises=False,
        )  # fmt: skip
        s = self._vehicle.state
        if s.landed_state is not LandedState.UNDEFINED:
            return s.in_air
        position = s.global_position
        return s.armed and position is not None and position.relative_alt_m > 0.5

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
            await self.clock.sleep(POLL_S)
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
        m = self._on_tracker_axis(m)
        accuracy = self._vehicle.state.gps_accuracy_m
        position = self._vehicle.state.global_position
        height_m = None if position is None else position.relative_alt_m
        read = m.value
        # as read at the mission's altitude, which its beta is (a dose-rate threshold):
        # an autopilot holds its altitude to a metre or two, which moves the boundary metres
        m = Measurement(m.t, m.xy_m, self.mission.at_altitude(read, height_m))
        extra = {} if m.value == read else {"read": read}
        self.record.measurement(m, height_m=height_m, h_acc_m=accuracy, **extra)
        if accuracy is not None:
            self.position_accuracies_m.append(accuracy)
        self.path.append((m.xy_m[0], m.xy_m[1], m.value))
        self.path_rows.append((m.t, utc_now(), height_m))
        self._loop_t = (m.t, m.t) if self._loop_t is None else (self._loop_t[0], m.t)
        before = self.compute_s
        status = await self._compute(self.tracker.step, m)
        self.step_compute_s += self.compute_s - before
        self._note_status(status)
        return status

    def _on_tracker_axis(self, m: Measurement) -> Measurement:
        """``m`` with its time on the tracker's axis: resumed, after the last reading recorded.

        The autopilot's clock of a new flight (a reboot, a battery swap) starts
        again; the tracker's fit window and budget run on reading times. This
        part's readings are shifted as one, its first a sensor period after the
        last before it: the tracker sees one flight, paused where it stopped.
        """
        last_t = None if self.resume is None else self.resume.point.last_t
        if last_t is None:
            return m
        if self._t_offset is None:
            self._t_offset = last_t + 1.0 / self.mission.sensor.rate_hz - m.t
            self.record.write("event", self.clock.now(), text="resume", t_offset_s=self._t_offset)
        return dataclasses.replace(m, t=m.t + self._t_offset)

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
        if written is not None:  # the crew's ground station and live map see it at once
            self._statustext(ground_station_boundary(written.ring_m))
            self.record.write(
                "boundary",
                self.clock.now(),
                **{
                    name: None if ring is None else np.round(ring, 3).tolist()
                    for name, ring in (
                        ("ring_m", written.ring_m),
                        ("inner_m", written.inner_m),
                        ("outer_m", written.outer_m),
                    )
                },
                **region_measures(written.ring_m),
            )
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
        if self._gate is not None:
            self._gate.stop()
        if failsafe is not None and not self.phases.phase.terminal:
            self.phases.advance(MissionPhase.ABORTED)
        end = self.clock.now()
        outcome = MissionOutcome(
            phase=self.phases.phase,
            failsafe=failsafe,
            status=self.status,
            estimate=estimate,
            partial=partial,
            visible_m=visible_ring(self.tracker) if estimate is not None else None,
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
            earlier_parts=[]
            if self.resume is None
            else [p.summary() for p in self.resume.point.parts],
            earlier_tracks_m=[]
            if self.resume is None
            else [p.track_m for p in self.resume.point.parts],
            part_utc_start=self.part_utc_start,
            budget_used_before_s=self._budget_used_s,
        )
        self._write_track(force=True)
        self.record.write("end", end, **outcome.summary())
        self._statustext(ground_station_outcome(outcome.label, failsafe))
        return outcome
