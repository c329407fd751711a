"""The mission runner's background tasks: the sensor, the setpoint stream, the progress line.

Each runs for the whole flight in the runner's task group: ``_read_sensor``
takes NAMED_VALUE_FLOAT readings through the intake and places them by the
autopilot's time (or, with ``_read_source``, from the detector's own
source); ``_stream`` sends setpoints at the mission's rate, and at
once on a new target, only while the heartbeat shows our mode; ``_report``
prints the progress line and sends it as STATUSTEXT now and then.
"""

from __future__ import annotations

import contextlib
import math

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.evaluation import path_length_m
from companion.mavlink.clock import AutopilotClock
from companion.mavlink.setpoint import global_position_target, local_position_target
from companion.mission.arrival import lead_point
from companion.mission.intake import RawReading, Reading
from companion.mission.progress import doing
from companion.mission.runner_state import POLL_S, RunnerState
from companion.sensors import reopened

__all__ = ["RunnerStreams"]

_STATUSTEXT_EVERY_S = 10.0
_TRACK_EVERY_S = 1.0  # the vehicle's track goes into the record this often [s, clock]


class RunnerStreams(RunnerState):
    """The runner's background tasks (a mixin of :class:`MissionRunner`)."""

    async def _read_sensor(self) -> None:
        intake = self.intake
        assert intake is not None
        # Positions wake this task too: a reading is placed as soon as the
        # position sample that covers its time has arrived. A source of our
        # own (`companion.sensors`) gives the readings instead of MAVLink.
        kinds = ["GLOBAL_POSITION_INT"] + ([] if self.source else ["NAMED_VALUE_FLOAT"])
        with self.link.subscribe(*kinds, maxlen=1024) as sub:
            while True:
                with contextlib.suppress(TimeoutError):
                    async with self.clock.timeout(POLL_S):
                        msg = await sub.get()
                        # a position is in the vehicle's state already (`MavLink.listen`)
                        if msg.get_type() != "GLOBAL_POSITION_INT":
                            raw = intake.accept(msg, msg.get_srcSystem(), msg.get_srcComponent())
                            if raw is not None:
                                self._pending.append((self.clock.now(), raw))
                self._place_pending()

    def _place_pending(self) -> None:
        """Place what the position history now covers, in time order."""
        intake = self.intake
        assert intake is not None
        latest = self._vehicle.state.global_position
        latest_ms = None if latest is None else latest.time_boot_ms
        still: list[tuple[float, RawReading]] = []
        for arrival_t, raw in self._pending:
            placed = intake.place(raw, self._position_at, latest_ms)
            if isinstance(placed, Reading):
                self._last_reading_t = self.clock.now()
                self.readings.put_nowait((arrival_t, placed))
                self._queued_t.append(arrival_t)
            elif placed is not None:
                still.append((arrival_t, placed))
        self._pending = still

    async def _read_source(self) -> None:
        """The source's readings into the intake; a failed source is opened again.

        While it is failed (unplugged) nothing comes in, and the sensor
        failsafe acts on the silence as on a silent MAVLink sensor's.
        """
        source, intake = self.source, self.intake
        assert source is not None and intake is not None

        def say(text: str) -> None:
            self._event(text, severity=mavlink.MAV_SEVERITY_WARNING)

        async for item in reopened(source, sleep=self.clock.sleep, say=say):
            raw = intake.take(item.time_boot_ms, item.value, item.problem, now_ms=self._now_ms())
            if raw is not None:
                self._pending.append((self.clock.now(), raw))
                self._place_pending()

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
                self._write_track()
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

    def _write_track(self, *, force: bool = False) -> None:
        """The track's new points into the record, once a second (or now, with ``force``)."""
        now = self.clock.now()
        if len(self.track) > self._track_written and (
            force or now - self._track_written_t >= _TRACK_EVERY_S
        ):
            points = [[round(x, 3), round(y, 3)] for x, y in self.track[self._track_written :]]
            self.record.write("track", now, xy_m=points)
            self._track_written, self._track_written_t = len(self.track), now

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
            spent = self.clock.now() - self._flight_start_t + self._budget_used_s
            remaining = self.m.time_budget_s - spent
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
