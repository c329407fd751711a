"""Every wait of the mission runner, and the failsafes checked at each.

A wait polls the vehicle's state on the mission clock and, unless told
otherwise, calls :meth:`FailsafeGuard._guard` first: the operator's abort,
the pilot's takeover or the autopilot's own failsafe, the link, the sensor,
the time budget and the battery (the table in docs/architecture.md,
"Failsafes"). A failsafe that ends the mission raises
:class:`~companion.errors.FailsafeTriggered`; one that can be ridden out
(the link back, the sensor back, the pilot handing back) pauses the wait.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.errors import FailsafeTriggered, StateTimeout
from companion.mavlink.state import Alert
from companion.mission.intake import Reading
from companion.mission.runner_state import POLL_S, RunnerState
from companion.tracking.records import TrackerState

__all__ = ["FailsafeGuard"]

_LINK_ALIVE_S = 1.0  # the autopilot heard this recently: the link is up [s]
_SILENCE_S = 0.5  # a silence this long may end PX4's OFFBOARD (COM_OF_LOSS_T 1 s, with losses)
# our mode lost with an autopilot alert (STATUSTEXT CRITICAL or worse) this recent, or
# arriving within the wait after: the autopilot's own failsafe, not the pilot [s]
_ALERT_RECENT_S = 3.0
_ALERT_WAIT_S = 1.0
# the battery swap's forecast (_swap_needed)
_SWAP_LEARN_S = 10.0  # this flight's drain is measured over this much of it first [s]
_SWAP_FROM_FRACTION = 0.1  # ... and the loop's time per fraction once it is this far round
_SWAP_MARGIN = 1.5  # the way home is priced this many times its time at cruise
_DESCENT_M_S = 1.0  # the landing's descent rate, for that price [m/s]


class FailsafeGuard(RunnerState):
    """The runner's waits, each guarded by the failsafes (a mixin of :class:`MissionRunner`)."""

    async def _wait(
        self,
        condition: Callable[[Any], bool],
        what: str,
        timeout_s: float,
        *,
        guarded: bool = True,
        raises: bool = True,
    ) -> None:
        """Until ``condition(state)``; past ``timeout_s``, raise `StateTimeout` (or return)."""
        deadline = self.clock.now() + timeout_s
        while True:
            if guarded:
                await self._guard()
            state = self._vehicle.state
            if condition(state):
                return
            if self.clock.now() > deadline:
                if not raises:
                    return
                raise StateTimeout(what, timeout_s)
            await self.clock.sleep(POLL_S)

    async def _next_reading(self) -> Reading:
        """The next accepted reading; the sensor failsafe guards the wait."""
        while True:
            await self._guard()
            with contextlib.suppress(TimeoutError):
                async with self.clock.timeout(POLL_S):  # wake on arrival, guard meanwhile
                    self._awaiting_reading = True
                    try:
                        arrival_t, reading = await self.readings.get()
                    finally:
                        self._awaiting_reading = False
                    if self._queued_t:
                        self._queued_t.popleft()
                    before = self._readings_from_ms
                    if before is not None and reading.time_boot_ms <= before:
                        continue  # taken before the tracking began, placed only since
                    self._readings_from_ms = None  # readings are placed in time order
                    self._fed_arrival_t = arrival_t
                    return reading

    def _drain_readings(self) -> None:
        """Drop the readings taken so far: the tracking begins with the next one.

        Which readings are "so far" is decided by their time, not by what has
        been queued: a reading of this very instant may be placed (its
        position heard) a moment before this or after, as the host schedules
        the sensor's task; dropped by time, it goes the same way on every host
        (in lockstep: the same flight at any speed-up).
        """
        position = self._vehicle.state.global_position
        self._readings_from_ms = None if position is None else position.time_boot_ms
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
            s = self._vehicle.state  # as heard by now, after the alert's wait
            if alert is not None:
                self._event(f"the autopilot left {self._control_mode} itself: {alert.text}")
                raise FailsafeTriggered(
                    "autopilot_failsafe", f"{alert.text} (now {s.mode})", returns=False
                )
            silence = self._silence
            if silence is not None and now - silence[0] >= _ALERT_RECENT_S:
                silence = None  # an old one: what changed the mode since is not it
            if silence is not None and not s.armed and silence[1] < f.link_timeout_s:
                # back disarmed after a silence too short to land in: no failsafe of either
                # autopilot disarms in the air (they land or return armed). It rebooted, and
                # ArduPilot streams only its heartbeat after a boot until asked, so the
                # clock that would show it (_end_if_rebooted) is not heard starting again
                why = (
                    f"the autopilot came back disarmed in {s.mode} after {silence[1]:.1f} s "
                    "without a link: it rebooted, most likely"
                )
                self._event(why)
                raise FailsafeTriggered("autopilot_reboot", why, returns=False)
            if silence is not None:
                # its alert was lost with the rest: the mode came back changed after a
                # silence that PX4's offboard timeout (COM_OF_LOSS_T, 1 s) would end
                why = (
                    f"the autopilot left {self._control_mode} for {s.mode} after "
                    f"{silence[1]:.1f} s without a link (its own failsafe, most likely; "
                    "no alert was heard)"
                )
                self._event(why)
                raise FailsafeTriggered("autopilot_failsafe", why, returns=False)
            fix = s.gps_fix_type
            if fix is not None and fix < mavlink.GPS_FIX_TYPE_3D_FIX:
                # its alert was lost, but its GPS_RAW_INT says why: both autopilots leave
                # an external-position mode by themselves when the fix goes
                why = (
                    f"the autopilot left {self._control_mode} for {s.mode} with its GPS fix "
                    f"lost (GPS_RAW_INT fix_type {fix}; its own failsafe, most likely; no "
                    "alert was heard)"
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
        if self._flight_start_t is not None and (
            now - self._flight_start_t + self._budget_used_s > self.m.time_budget_s
        ):  # the flights before a resumed one spent their share
            raise FailsafeTriggered("time_budget", f"{self.m.time_budget_s:g} s used", returns=True)
        remaining = None if s.battery is None else s.battery.remaining
        if remaining is not None and remaining < f.battery_reserve_fraction and self._airborne:
            raise FailsafeTriggered(
                "battery_reserve",
                f"{100 * remaining:.0f} % left, reserve {100 * f.battery_reserve_fraction:.0f} %",
                returns=True,
            )
        if remaining is not None and f.battery_swap and self._airborne:
            swap = self._swap_needed(now, remaining)
            if swap is not None:
                raise FailsafeTriggered("battery_swap", swap, returns=True)

    def _swap_needed(self, now: float, remaining: float) -> str | None:
        """Why the loop cannot be finished on the charge left; None if it can, or is not known.

        Judged once the loop is a tenth round and this flight has flown
        ``_SWAP_LEARN_S``: the charge it has used per second so far, times the
        loop's time still to fly (its time so far over the fraction swept, for
        the rest) and the way home (at cruise, and the descent at
        ``_DESCENT_M_S``, ``_SWAP_MARGIN`` over), must leave the reserve. When
        it does not, the vehicle still flies on while the charge left covers
        the way home and the reserve: it lands for the swap at the last safe
        moment, with as much of the loop flown as the battery allows, not at
        the first forecast (which lands a real PX4 SIH, whose simulated
        battery drains to half and holds there, at 51 %).
        """
        status, start_t = self.status, self._flight_start_t
        if (
            status is None
            or status.state is not TrackerState.TRACKING
            or self._loop_t is None
            or start_t is None
            or self._battery_at_start is None
            or now - start_t < _SWAP_LEARN_S
        ):
            return None
        swept = status.swept_fraction
        if not _SWAP_FROM_FRACTION <= swept < 1.0:
            return None
        per_s = (self._battery_at_start - remaining) / (now - start_t)  # [1/s]
        if per_s <= 0.0:
            return None
        loop_left_s = (self._loop_t[1] - self._loop_t[0]) * (1.0 - swept) / swept
        home_s = 0.0
        if self._vehicle.state.home is not None and self._vehicle.state.global_position:
            home_s = math.dist(self._position_m(), self._home_m()) / self.m.cruise_speed_m_s
        home_s = _SWAP_MARGIN * (home_s + self._altitude_m / _DESCENT_M_S)
        needed = per_s * (loop_left_s + home_s)
        reserve = self.m.failsafes.battery_reserve_fraction
        if remaining - needed >= reserve or remaining - per_s * home_s >= reserve:
            return None  # the loop can be finished, or there is charge to fly more of it
        return (
            f"{100 * remaining:.0f} % left; the {100 * (1.0 - swept):.0f} % of the loop still "
            f"to fly ({loop_left_s:.0f} s) and the way home need {100 * needed:.0f} %, over the "
            f"reserve of {100 * reserve:.0f} %: landing for a battery swap"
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
            await self.clock.sleep(POLL_S)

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
            await self.clock.sleep(POLL_S)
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
            await self.clock.sleep(POLL_S)
        back_at = self.clock.now()
        self._event(f"link back after {back_at - lost_at:.1f} s")
        # judge the mode by a heartbeat sent after the outage, not the one before it
        # (PX4 may have left OFFBOARD meanwhile: its heartbeat saying so is not here yet)
        while (self._vehicle.state.last_heartbeat_t or -math.inf) < back_at:
            if self.clock.now() - back_at > f.link_timeout_s:
                raise FailsafeTriggered(
                    "link_lost", "telemetry is back but no heartbeat", returns=False
                )
            await self.clock.sleep(POLL_S)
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
                    f"sensor: no reading in {waited_s:g} s ({self._check_the_sensor()})"
                    if never
                    else f"no valid reading for {waited_s:g} s",
                    returns=True,
                )
            await self.clock.sleep(POLL_S)
        self._event("sensor back: resuming")
        self._waiting = ""
        if target is not None:
            self._set_target(target)

    def _check_the_sensor(self) -> str:
        """What the crew should look at when the sensor was never heard."""
        if self.source is not None:
            return f"check {self.source.where}"
        return f"check the sensor's link and component id {self.mission.sensor.component_id}"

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
