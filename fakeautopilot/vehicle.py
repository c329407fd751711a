"""The fake autopilot's vehicle: pure, message in, messages out, time as data.

``FakeVehicle.handle(msg, now, link)`` takes one decoded MAVLink message that
reached the autopilot and returns what it answers; ``tick(now)`` advances the
dynamics, the failsafes and the telemetry streams to ``now`` and returns what
falls due. Neither reads a clock, does I/O, or logs: the asyncio shell
(``fakeautopilot.server``) owns sockets and time.

Outputs are ``Outgoing(message, link, component_id)``; ``link=None`` means
every link. Links are opaque hashable ids chosen by the shell.

The vehicle is in five files, one idea each: this one holds its state and
flight logic (modes, arming, take-off, what each mode flies, the failsafes,
faults and reboots); :mod:`fakeautopilot.vehicle_messages` what each MAVLink
message it hears does; :mod:`fakeautopilot.vehicle_commands` what each
MAV_CMD does and how it is acked; :mod:`fakeautopilot.vehicle_telemetry` the
snapshot it reports and the streams that carry it; and
:mod:`fakeautopilot.vehicle_state` its records.

The behaviour table, per flavour (see ``docs/mavlink.md``):

======================  ============================  ==============================
rule                    PX4                           ArduPilot
======================  ============================  ==============================
boot mode               AUTO.LOITER (Hold)            STABILIZE
take-off (22)           any mode, NaN params ->       GUIDED and armed only, param7
                        MIS_TAKEOFF_ALT; mode         = height above home; stays
                        AUTO.TAKEOFF then Hold        GUIDED
position targets        used in OFFBOARD only;        used in GUIDED only; position
                        OFFBOARD needs ~1 s of        targets persist, velocity
                        setpoints first               targets stop after GUID_TIMEOUT
setpoint loss           > COM_OF_LOSS_T: Hold, then   none (position targets hold)
                        COM_OBL_RC_ACT after
                        COM_FAIL_ACT_T
NAMED_VALUE_FLOAT in    re-emitted under 1/1 on       not re-emitted
                        every link (stream rate)
======================  ============================  ==============================

>>> from companion.config import Origin
>>> from companion.config import VehicleConfig
>>> origin = Origin(lat_deg=36.4, lon_deg=136.6)
>>> v = FakeVehicle(Flavour.PX4, VehicleConfig(estimator_warmup_s=1.0), origin)
>>> v.add_link("gcs")
>>> sorted({o.message.get_type() for o in v.tick(0.0)})[:3]
['ATTITUDE', 'BATTERY_STATUS', 'EXTENDED_SYS_STATE']
>>> v.status(0.0).mode
'AUTO.LOITER'
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.config import FaultsConfig, Origin, VehicleConfig
from fakeautopilot.dynamics import (
    Command,
    Kinematics,
    MotionLimits,
    PositionCommand,
    VelocityCommand,
    advance,
)
from fakeautopilot.faults import FaultEvent, FaultKind, FaultPlan
from fakeautopilot.geodesy import LocalFrame
from fakeautopilot.gnss import PositionError
from fakeautopilot.modes import (
    Flavour,
    FlightMode,
    available_modes,
    mode_from_name,
    mode_name,
)
from fakeautopilot.params import ParamTable
from fakeautopilot.telemetry import StreamTable, default_rates_hz
from fakeautopilot.vehicle_commands import VehicleCommands
from fakeautopilot.vehicle_messages import _HANDLERS
from fakeautopilot.vehicle_state import (
    _POSITION_MODES,
    LandedState,
    LinkId,
    LinkKind,
    Outgoing,
    VehicleStatus,
    _Battery,
    _CommandRequest,
    _Guided,
    _Link,
    _NamedValue,
    _ReturnPhase,
    _State,
)

__all__ = ["FakeVehicle", "LandedState", "LinkKind", "Outgoing", "VehicleStatus"]

DEFAULT_EPOCH_UNIX_S = 1_767_225_600.0  # 2026-01-01T00:00:00Z: deterministic SYSTEM_TIME


class FakeVehicle(VehicleCommands):
    """A PX4 or ArduPilot quadrotor as its MAVLink peers see it.

    Parameters
    ----------
    flavour
        Which autopilot to impersonate.
    config
        The ``sim.vehicle`` section.
    origin
        The mission's ``origin``: local frame x east, y north [m].
    faults
        The fault plan (scheduled events, command denial); default none.
    system_id
        MAVLink system id (1 as PX4 and ArduPilot SITL).
    t0
        Sim time [s] of boot.
    """

    def __init__(
        self,
        flavour: Flavour,
        config: VehicleConfig,
        origin: Origin,
        *,
        faults: FaultPlan | None = None,
        system_id: int = 1,
        t0: float = 0.0,
        epoch_unix_s: float = DEFAULT_EPOCH_UNIX_S,
    ) -> None:
        self.flavour = flavour
        self.config = config
        self.system_id = system_id
        self.faults = faults if faults is not None else FaultPlan(FaultsConfig())
        self.params = ParamTable(flavour, config)
        self.epoch_unix_s = epoch_unix_s
        self.mission_frame = LocalFrame(origin.lat_deg, origin.lon_deg, origin.alt_m)
        self.home_xy_m = config.home_m
        home = self.mission_frame.to_geodetic(config.home_m[0], config.home_m[1], 0.0)
        # The EKF origin is where the vehicle boots, as on a real autopilot.
        self.ekf_frame = LocalFrame(*home)
        self.home_geodetic = home
        self.home_ned_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self.kinematics = Kinematics.at_rest((0.0, 0.0, 0.0))
        self.position_error = PositionError(
            config.gps_accuracy_m, config.gps_error_correlation_s, seed=config.gps_error_seed
        )
        self.battery = _Battery()
        self._links: dict[LinkId, _Link] = {}
        self._named_value: _NamedValue | None = None
        self._gps_ok = True
        self._frozen: Kinematics | None = None  # reported state while GPS is lost
        self._rebooting_until: float | None = None
        self._last_t = t0
        self._current_a = config.current_idle_a
        self._pending: list[Outgoing] = []
        self._state = _State(boot_t=t0, mode=self._boot_mode())

    # -- public views ------------------------------------------------------------

    @property
    def mode(self) -> FlightMode:
        return self._state.mode

    @property
    def armed(self) -> bool:
        return self._state.armed

    @property
    def rebooting(self) -> bool:
        return self._rebooting_until is not None

    @property
    def boot_t(self) -> float:
        """Sim time [s] of the last boot: where ``time_boot_ms`` counts from."""
        return self._state.boot_t

    def time_boot_ms(self, now: float) -> int:
        """The autopilot's ``time_boot_ms`` at sim time ``now``."""
        return max(0, int((now - self._state.boot_t) * 1000.0))

    def mission_xy_m(self) -> tuple[float, float]:
        """Position in the mission frame (x east, y north) [m], as the autopilot estimates it.

        What it reports and flies; the vehicle is really at :meth:`true_xy_m`.
        """
        n, e, _ = self.kinematics.position_ned_m
        return (self.home_xy_m[0] + e, self.home_xy_m[1] + n)

    def true_xy_m(self, now: float) -> tuple[float, float]:
        """Where the vehicle really is at ``now`` [m]: its estimate less the GNSS error."""
        x, y = self.mission_xy_m()
        east, north = self.position_error.at(now)
        return (x - east, y - north)

    def landed_state(self) -> LandedState:
        s, kin = self._state, self.kinematics
        if kin.on_ground and not (s.armed and self._climbing_from_ground()):
            return LandedState.ON_GROUND
        if s.mode is FlightMode.LAND or (
            s.mode is FlightMode.RETURN and s.return_phase is _ReturnPhase.DESCEND
        ):
            return LandedState.LANDING
        if self._climbing_from_ground():
            return LandedState.TAKEOFF
        return LandedState.IN_AIR

    def status(self, now: float) -> VehicleStatus:
        return VehicleStatus(
            t_s=now,
            mode=mode_name(self.flavour, self._state.mode),
            flight_mode=self._state.mode,
            armed=self._state.armed,
            landed_state=self.landed_state(),
            position_ned_m=self.kinematics.position_ned_m,
            mission_xy_m=self.mission_xy_m(),
            battery_fraction=self._battery_fraction(),
            gps_ok=self._gps_ok,
            rebooting=self.rebooting,
        )

    # -- links -------------------------------------------------------------------

    def add_link(self, link: LinkId, kind: LinkKind = LinkKind.GCS) -> None:
        """Start streaming telemetry on ``link`` (idempotent)."""
        if link not in self._links:
            rates = default_rates_hz(self.flavour, kind is LinkKind.ONBOARD)
            self._links[link] = _Link(kind, StreamTable(rates))

    def remove_link(self, link: LinkId) -> None:
        self._links.pop(link, None)

    # -- input -------------------------------------------------------------------

    def handle(self, msg: mavlink.MAVLink_message, now: float, link: LinkId = 0) -> list[Outgoing]:
        """React to one message that reached the autopilot on ``link`` at ``now``."""
        if self._rebooting_until is not None:
            return []
        self.add_link(link)
        kind = msg.get_type()
        handler = _HANDLERS.get(kind)
        out: list[Outgoing] = []
        if handler is not None:
            handler(self, msg, now, link, out)
        out.extend(self._pending)
        self._pending.clear()
        return out

    def tick(self, now: float) -> list[Outgoing]:
        """Advance to ``now``: scheduled faults, dynamics, failsafes, battery, streams."""
        out: list[Outgoing] = []
        for event in self.faults.due(now):
            self._apply_fault(event, now)
        if self._rebooting_until is not None:
            if now < self._rebooting_until:
                self._last_t = now
                return []
            self._finish_reboot(self._rebooting_until)
        dt = now - self._last_t
        self._last_t = now
        if dt > 0:
            self._advance(now, dt)
        out.extend(self._pending)
        self._pending.clear()
        out.extend(self._streams(now))
        return out

    # -- the flight logic ----------------------------------------------------------

    def _boot_mode(self) -> FlightMode:
        return FlightMode.HOLD if self.flavour is Flavour.PX4 else FlightMode.STABILIZED

    def _estimator_ready(self, now: float) -> bool:
        return now - self._state.boot_t >= self.config.estimator_warmup_s

    def _position_ok(self, now: float) -> bool:
        return self._gps_ok and self._estimator_ready(now)

    def _battery_fraction(self) -> float:
        capacity = self.params.si("battery_capacity_mah")
        return min(1.0, max(0.0, 1.0 - self.battery.used_mah / capacity))

    def _prearm_ok(self, now: float) -> bool:
        return (
            self._position_ok(now)
            and self._battery_fraction() > self.config.battery_failsafe_fraction
        )

    def _limits(self) -> MotionLimits:
        p = self.params
        return MotionLimits(
            p.si("max_speed_horizontal_m_s"),
            p.si("max_speed_up_m_s"),
            p.si("max_speed_down_m_s"),
            p.si("max_accel_horizontal_m_s2"),
            p.si("max_accel_vertical_m_s2"),
        )

    def _climbing_from_ground(self) -> bool:
        s = self._state
        if s.mode is FlightMode.TAKEOFF and s.takeoff_ned_m is not None:
            return self.kinematics.height_m < 0.95 * -s.takeoff_ned_m[2]
        if s.mode is FlightMode.GUIDED and s.guided.takeoff_down_m is not None:
            return self.kinematics.height_m < 0.95 * -s.guided.takeoff_down_m
        return False

    def _text(self, severity: int, text: str) -> None:
        msg = mavlink.MAVLink_statustext_message(severity, text[:50].encode("ascii", "replace"))
        self._pending.append(Outgoing(msg))

    def _set_mode(self, mode: FlightMode, now: float) -> None:
        s, kin = self._state, self.kinematics
        s.mode = mode
        s.failsafe_action_t = None
        s.hold_ned_m = self._stopping_point()
        if mode is FlightMode.RETURN:
            s.return_phase = _ReturnPhase.CLIMB
        if mode is FlightMode.GUIDED:
            s.guided = _Guided(target=None if kin.on_ground else PositionCommand(s.hold_ned_m))
        if mode is FlightMode.TAKEOFF and s.takeoff_ned_m is None:
            n, e, _ = kin.position_ned_m
            s.takeoff_ned_m = (n, e, -self.params.si("takeoff_alt_m"))

    def _stopping_point(self) -> tuple[float, float, float]:
        """Where the vehicle comes to rest if it brakes now (p + v|v| / 2a)."""
        (pn, pe, pd), (vn, ve, vd) = (
            self.kinematics.position_ned_m,
            self.kinematics.velocity_ned_m_s,
        )
        limits = self._limits()
        a_h, a_v = limits.accel_horizontal_m_s2, limits.accel_vertical_m_s2
        speed = math.hypot(vn, ve)
        brake = speed / (2.0 * a_h)
        down = min(pd + vd * abs(vd) / (2.0 * a_v), 0.0)
        return (pn + vn * brake, pe + ve * brake, down)

    def _arm(self, now: float, force: bool) -> int:
        s = self._state
        if s.armed:
            return mavlink.MAV_RESULT_ACCEPTED
        rejected = (
            mavlink.MAV_RESULT_TEMPORARILY_REJECTED
            if self.flavour is Flavour.PX4
            else mavlink.MAV_RESULT_FAILED
        )
        prefix = "Arming denied: " if self.flavour is Flavour.PX4 else "PreArm: "
        if not force:
            if not self._estimator_ready(now):
                self._text(mavlink.MAV_SEVERITY_CRITICAL, prefix + "estimator not ready")
                return rejected
            if not self._gps_ok:
                self._text(mavlink.MAV_SEVERITY_CRITICAL, prefix + "no GPS fix")
                return rejected
            if self._battery_fraction() <= self.config.battery_failsafe_fraction:
                self._text(mavlink.MAV_SEVERITY_CRITICAL, prefix + "battery low")
                return rejected
            if s.mode in (FlightMode.LAND, FlightMode.RETURN, FlightMode.MISSION):
                self._text(mavlink.MAV_SEVERITY_CRITICAL, prefix + "mode not armable")
                return rejected
            if s.mode is FlightMode.OFFBOARD and not self._offboard_available(now):
                self._text(mavlink.MAV_SEVERITY_CRITICAL, prefix + "no offboard signal")
                return rejected
        s.armed, s.armed_t, s.has_flown, s.touchdown_t = True, now, False, None
        s.hold_ned_m = self.kinematics.position_ned_m
        if s.mode is FlightMode.TAKEOFF and s.takeoff_ned_m is None:
            n, e, _ = self.kinematics.position_ned_m
            s.takeoff_ned_m = (n, e, -self.params.si("takeoff_alt_m"))
        self._text(
            mavlink.MAV_SEVERITY_INFO,
            "Armed by external command" if self.flavour is Flavour.PX4 else "Arming motors",
        )
        return mavlink.MAV_RESULT_ACCEPTED

    def _disarm(self, now: float, force: bool, reason: str) -> int:
        s = self._state
        if not s.armed:
            return mavlink.MAV_RESULT_ACCEPTED
        if not force and not self.kinematics.on_ground:
            self._text(mavlink.MAV_SEVERITY_CRITICAL, "Disarming denied: not landed")
            return (
                mavlink.MAV_RESULT_TEMPORARILY_REJECTED
                if self.flavour is Flavour.PX4
                else mavlink.MAV_RESULT_FAILED
            )
        s.armed = False
        s.takeoff_ned_m = None
        s.guided.takeoff_down_m = None
        s.touchdown_t = None
        self._text(mavlink.MAV_SEVERITY_INFO, reason)
        if self.flavour is Flavour.PX4 and s.mode in (
            FlightMode.LAND,
            FlightMode.RETURN,
            FlightMode.TAKEOFF,
        ):
            self._set_mode(FlightMode.HOLD, now)  # PX4 leaves the auto mode after landing
        return mavlink.MAV_RESULT_ACCEPTED

    def _offboard_available(self, now: float) -> bool:
        o = self._state.offboard
        if o.last_t is None or o.stream_start_t is None or o.target is None:
            return False
        fresh = now - o.last_t <= self.params.si("offboard_loss_timeout_s")
        return fresh and now - o.stream_start_t >= self.config.offboard_stream_min_s

    def _request_mode(self, mode: FlightMode | None, now: float) -> int:
        """MAV_RESULT of a mode change request (DO_SET_MODE, SET_MODE)."""
        if mode is None or mode not in available_modes(self.flavour):
            return mavlink.MAV_RESULT_DENIED
        if mode is self._state.mode:
            return mavlink.MAV_RESULT_ACCEPTED
        if mode is FlightMode.MISSION:
            self._text(mavlink.MAV_SEVERITY_CRITICAL, "Mode denied: no mission uploaded")
            return mavlink.MAV_RESULT_DENIED
        if mode in _POSITION_MODES and not self._position_ok(now):
            self._text(mavlink.MAV_SEVERITY_CRITICAL, "Mode denied: no position estimate")
            return mavlink.MAV_RESULT_TEMPORARILY_REJECTED
        if mode is FlightMode.OFFBOARD and not self._offboard_available(now):
            self._text(
                mavlink.MAV_SEVERITY_CRITICAL, "Switching to Offboard is currently not available"
            )
            return mavlink.MAV_RESULT_TEMPORARILY_REJECTED
        self._set_mode(mode, now)
        return mavlink.MAV_RESULT_ACCEPTED

    def _takeoff(self, request: _CommandRequest, now: float) -> int:
        s, kin = self._state, self.kinematics
        _, _, _, _, lat, lon, alt = request.params
        if self.flavour is Flavour.ARDUPILOT:
            # ArduCopter: GUIDED, armed and on the ground; param7 = height above home [m]
            if s.mode is not FlightMode.GUIDED or not s.armed or not kin.on_ground:
                self._text(
                    mavlink.MAV_SEVERITY_WARNING, "Takeoff rejected: need GUIDED, armed, landed"
                )
                return mavlink.MAV_RESULT_FAILED
            height = alt if math.isfinite(alt) and alt > 0 else 0.0
            if height <= 0.0:
                return mavlink.MAV_RESULT_FAILED
            n, e, _ = kin.position_ned_m
            s.guided = _Guided(target=None, target_t=now, takeoff_down_m=-height, takeoff_xy=(n, e))
            return mavlink.MAV_RESULT_ACCEPTED
        # PX4: NaN params mean "here" and MIS_TAKEOFF_ALT; param7 is AMSL
        if not self._position_ok(now):
            self._text(mavlink.MAV_SEVERITY_CRITICAL, "Takeoff denied: no position estimate")
            return mavlink.MAV_RESULT_FAILED
        n, e, _ = kin.position_ned_m
        if math.isfinite(lat) and math.isfinite(lon):
            east, north, _ = self.ekf_frame.from_geodetic(lat, lon, self.ekf_frame.alt_m)
            n, e = north, east
        height = self.params.si("takeoff_alt_m")
        if math.isfinite(alt):
            height = max(alt - self.home_geodetic[2], 0.5)
        s.mode = FlightMode.TAKEOFF
        s.failsafe_action_t = None
        s.takeoff_ned_m = (n, e, -height)
        return mavlink.MAV_RESULT_ACCEPTED

    def _command_for_mode(self, now: float) -> Command:
        """The controller target the current mode asks for."""
        s, kin = self._state, self.kinematics
        if not s.armed:
            return None
        n, e, _ = kin.position_ned_m
        land_speed = self.params.si("land_speed_m_s")
        mode = s.mode
        if mode is FlightMode.TAKEOFF and s.takeoff_ned_m is not None:
            return PositionCommand(s.takeoff_ned_m)
        if mode is FlightMode.LAND:
            return _descend(s.hold_ned_m[0], s.hold_ned_m[1], land_speed)
        if mode is FlightMode.RETURN:
            return self._return_command()
        if mode is FlightMode.OFFBOARD:
            return (
                s.offboard.target
                if s.offboard.target is not None
                else PositionCommand(s.hold_ned_m)
            )
        if mode is FlightMode.GUIDED:
            g = s.guided
            if g.takeoff_down_m is not None:
                return PositionCommand((g.takeoff_xy[0], g.takeoff_xy[1], g.takeoff_down_m))
            if kin.on_ground or g.target is None:
                return (
                    PositionCommand((n, e, 0.0)) if kin.on_ground else PositionCommand(s.hold_ned_m)
                )
            if isinstance(g.target, VelocityCommand) and now - g.target_t > self.params.si(
                "guided_timeout_s"
            ):
                g.target = PositionCommand(self._stopping_point())  # GUID_TIMEOUT: stop and hold
            return g.target
        return PositionCommand(s.hold_ned_m)

    def _return_command(self) -> Command:
        s, kin = self._state, self.kinematics
        n, e, _ = kin.position_ned_m
        home_n, home_e, _ = self.home_ned_m
        rtl_height = self.params.si("return_alt_m")
        if s.return_phase is _ReturnPhase.CLIMB:
            if kin.on_ground and not s.has_flown:
                return PositionCommand((n, e, 0.0))
            if kin.height_m < rtl_height - 0.1 and math.hypot(home_n - n, home_e - e) > 0.5:
                return PositionCommand((n, e, -rtl_height))
            s.return_phase = _ReturnPhase.TRANSIT
            s.return_height_m = kin.height_m
        if s.return_phase is _ReturnPhase.TRANSIT:
            speed = math.hypot(*kin.velocity_ned_m_s[:2])
            if math.hypot(home_n - n, home_e - e) > 0.05 or speed > 0.1:
                return PositionCommand((home_n, home_e, -s.return_height_m))
            s.return_phase = _ReturnPhase.DESCEND
        return _descend(home_n, home_e, self.params.si("land_speed_m_s"))

    def _advance(self, now: float, dt: float) -> None:
        s = self._state
        self._failsafes(now)
        command = self._command_for_mode(now)
        self.kinematics = advance(
            self.kinematics, command, self._limits(), dt, self.config.physics_step_s
        )
        kin = self.kinematics
        if s.armed and kin.height_m > 0.2:
            s.has_flown = True
        self._mode_progress(now)
        self._auto_disarm(now)
        # battery: used += I dt
        flying = s.armed and not kin.on_ground
        if flying:
            current = self.config.current_flying_a
        elif s.armed:
            current = self.config.current_armed_a
        else:
            current = self.config.current_idle_a
        self._current_a = current
        self.battery.used_mah += current * dt / 3.6  # [A s] -> [mAh]
        self._battery_failsafe(now)

    def _mode_progress(self, now: float) -> None:
        s, kin = self._state, self.kinematics
        if not s.armed:
            return
        if (
            s.mode is FlightMode.TAKEOFF
            and s.takeoff_ned_m is not None
            and (
                abs(kin.position_ned_m[2] - s.takeoff_ned_m[2]) < 0.1
                and abs(kin.velocity_ned_m_s[2]) < 0.2
            )
        ):
            s.takeoff_ned_m = None
            self._set_mode(FlightMode.HOLD, now)  # PX4: take-off complete, loiter
            s.hold_ned_m = kin.position_ned_m
        g = s.guided
        if (
            s.mode is FlightMode.GUIDED
            and g.takeoff_down_m is not None
            and (
                abs(kin.position_ned_m[2] - g.takeoff_down_m) < 0.1
                and abs(kin.velocity_ned_m_s[2]) < 0.2
            )
        ):
            g.target = PositionCommand((g.takeoff_xy[0], g.takeoff_xy[1], g.takeoff_down_m))
            g.takeoff_down_m = None

    def _auto_disarm(self, now: float) -> None:
        s, kin = self._state, self.kinematics
        if not s.armed:
            return
        if not kin.on_ground or self._climbing_from_ground():
            s.touchdown_t = None
            return
        if not s.has_flown:
            delay = self.params.si("disarm_unflown_s")
            if delay > 0 and now - s.armed_t >= delay:
                self._disarm(now, True, "Disarmed: not flown after arming")
            return
        if s.touchdown_t is None:
            s.touchdown_t = now
            self._text(mavlink.MAV_SEVERITY_INFO, "Landing detected")
        if now - s.touchdown_t >= self.params.si("disarm_landed_s"):
            self._disarm(now, True, "Disarmed by landing")

    def _failsafes(self, now: float) -> None:
        s = self._state
        if self.flavour is Flavour.PX4:
            o = s.offboard
            timeout = self.params.si("offboard_loss_timeout_s")
            if s.mode is FlightMode.OFFBOARD and (o.last_t is None or now - o.last_t > timeout):
                self._text(mavlink.MAV_SEVERITY_CRITICAL, "Failsafe: offboard control lost, hold")
                self._set_mode(FlightMode.HOLD, now)
                s.failsafe_action_t = now + self.params.si("failsafe_hold_s")
            if s.failsafe_action_t is not None and now >= s.failsafe_action_t:
                s.failsafe_action_t = None
                action = int(self.params.get("COM_OBL_RC_ACT"))
                if s.mode is FlightMode.HOLD and s.armed and not self.kinematics.on_ground:
                    if action == 3:
                        self._text(mavlink.MAV_SEVERITY_CRITICAL, "Failsafe: returning")
                        self._set_mode(FlightMode.RETURN, now)
                    elif action == 4:
                        self._text(mavlink.MAV_SEVERITY_CRITICAL, "Failsafe: landing")
                        self._set_mode(FlightMode.LAND, now)

    def _battery_failsafe(self, now: float) -> None:
        s, b = self._state, self.battery
        if not s.armed or self.kinematics.on_ground:
            return
        fraction = self._battery_fraction()
        if fraction <= self.config.battery_critical_fraction and not b.critical_done:
            b.critical_done = b.failsafe_done = True
            s.critical = True
            self._text(mavlink.MAV_SEVERITY_EMERGENCY, "Battery critical: landing")
            self._set_mode(FlightMode.LAND, now)
        elif fraction <= self.config.battery_failsafe_fraction and not b.failsafe_done:
            b.failsafe_done = True
            s.critical = True
            self._text(mavlink.MAV_SEVERITY_CRITICAL, "Battery low: returning")
            self._set_mode(FlightMode.RETURN, now)

    # -- faults ------------------------------------------------------------------

    def _apply_fault(self, event: FaultEvent, now: float) -> None:
        s = self._state
        if event.kind is FaultKind.GPS_LOST:
            self._gps_ok = False
            self._frozen = self.kinematics
            self._text(mavlink.MAV_SEVERITY_CRITICAL, "GPS lost: no global position")
            if s.armed and not self.kinematics.on_ground and s.mode in _POSITION_MODES:
                self._set_mode(FlightMode.LAND, now)  # PX4 descends, ArduPilot's EKF failsafe lands
        elif event.kind is FaultKind.GPS_RESTORED:
            self._gps_ok = True
            self._frozen = None
            self._text(mavlink.MAV_SEVERITY_INFO, "GPS fix regained")
        elif event.kind is FaultKind.BATTERY_DROP:
            assert isinstance(event.value, float)
            capacity = self.params.si("battery_capacity_mah")
            self.battery.used_mah = max(self.battery.used_mah, (1.0 - event.value) * capacity)
        elif event.kind is FaultKind.PILOT_TAKEOVER:
            wanted = mode_from_name(self.flavour, str(event.value))
            if wanted is not None:
                self._set_mode(wanted, now)
        elif event.kind is FaultKind.REBOOT:
            self._begin_reboot(now)

    def _begin_reboot(self, now: float) -> None:
        self._rebooting_until = now + self.config.reboot_silence_s

    def _finish_reboot(self, t: float) -> None:
        n, e, _ = self.kinematics.position_ned_m
        self.kinematics = Kinematics.at_rest((n, e, 0.0), self.kinematics.yaw_rad)
        self._rebooting_until = None
        self._last_t = t
        self._state = _State(boot_t=t, mode=self._boot_mode())
        for link_id, link in list(self._links.items()):
            self._links[link_id] = _Link(
                link.kind,
                StreamTable(default_rates_hz(self.flavour, link.kind is LinkKind.ONBOARD)),
            )
        self._named_value = None

    # -- setpoints -----------------------------------------------------------------

    def _setpoint(self, command: Command, now: float) -> None:
        s = self._state
        if command is None:
            return
        if self.flavour is Flavour.PX4:
            o = s.offboard
            gap_ok = o.last_t is not None and now - o.last_t <= self.params.si(
                "offboard_loss_timeout_s"
            )
            if not gap_ok:
                o.stream_start_t = now
            o.last_t = now
            o.target = command
        elif s.mode is FlightMode.GUIDED:
            g = s.guided
            g.target, g.target_t = command, now
            g.takeoff_down_m = None if not self.kinematics.on_ground else g.takeoff_down_m


def _descend(north_m: float, east_m: float, speed_m_s: float) -> PositionCommand:
    # aim below the ground so the vehicle touches down at speed, the ground stops it
    return PositionCommand((north_m, east_m, 1.0), descent_speed_m_s=speed_m_s)
