"""The fake autopilot's vehicle: pure, message in, messages out, time as data.

``FakeVehicle.handle(msg, now, link)`` takes one decoded MAVLink message that
reached the autopilot and returns what it answers; ``tick(now)`` advances the
dynamics, the failsafes and the telemetry streams to ``now`` and returns what
falls due. Neither reads a clock, does I/O, or logs: the asyncio shell
(``fakeautopilot.server``) owns sockets and time.

Outputs are ``Outgoing(message, link, component_id)``; ``link=None`` means
every link. Links are opaque hashable ids chosen by the shell.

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

import enum
import math
from collections.abc import Hashable, Sequence
from dataclasses import dataclass, field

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
    decode_custom_mode,
    decode_set_mode,
    encode_custom_mode,
    mode_from_name,
    mode_name,
)
from fakeautopilot.params import ParamTable
from fakeautopilot.telemetry import (
    ARDUPILOT_STREAM_GROUPS,
    MESSAGE_IDS,
    MESSAGE_NAMES,
    Snapshot,
    StreamTable,
    build,
    default_rates_hz,
)

__all__ = ["FakeVehicle", "LandedState", "LinkKind", "Outgoing", "VehicleStatus"]

LinkId = Hashable
AUTOPILOT_COMPONENT = 1
FORCE_MAGIC = 21196  # MAV_CMD_COMPONENT_ARM_DISARM param2 to force
RETRANSMIT_WINDOW_S = 2.0
DEFAULT_EPOCH_UNIX_S = 1_767_225_600.0  # 2026-01-01T00:00:00Z: deterministic SYSTEM_TIME

_POSITION_MODES = {
    FlightMode.POSITION,
    FlightMode.HOLD,
    FlightMode.TAKEOFF,
    FlightMode.RETURN,
    FlightMode.MISSION,
    FlightMode.OFFBOARD,
    FlightMode.GUIDED,
}
_AUTO_MODES = {
    FlightMode.HOLD,
    FlightMode.TAKEOFF,
    FlightMode.RETURN,
    FlightMode.MISSION,
    FlightMode.LAND,
}

# SET_POSITION_TARGET_* type_mask bits
_IGNORE_POSITION = 0b111
_IGNORE_VELOCITY = 0b111000
_IGNORE_YAW = 1024


class LinkKind(enum.Enum):
    """What is on the other end: a ground station or an onboard computer (PX4 rates differ)."""

    GCS = "gcs"
    ONBOARD = "onboard"


class LandedState(enum.IntEnum):
    """MAV_LANDED_STATE."""

    ON_GROUND = mavlink.MAV_LANDED_STATE_ON_GROUND
    IN_AIR = mavlink.MAV_LANDED_STATE_IN_AIR
    TAKEOFF = mavlink.MAV_LANDED_STATE_TAKEOFF
    LANDING = mavlink.MAV_LANDED_STATE_LANDING


class _ReturnPhase(enum.Enum):
    CLIMB = "climb"
    TRANSIT = "transit"
    DESCEND = "descend"


@dataclass(frozen=True)
class Outgoing:
    """A message to send from ``component_id`` on ``link`` (``None``: every link)."""

    message: mavlink.MAVLink_message
    link: LinkId | None = None
    component_id: int = AUTOPILOT_COMPONENT


@dataclass(frozen=True)
class VehicleStatus:
    """A one-shot view for the status line and for tests."""

    t_s: float
    mode: str
    flight_mode: FlightMode
    armed: bool
    landed_state: LandedState
    position_ned_m: tuple[float, float, float]
    mission_xy_m: tuple[float, float]
    battery_fraction: float
    gps_ok: bool
    rebooting: bool


@dataclass
class _Link:
    kind: LinkKind
    streams: StreamTable
    heartbeat_next_t: float | None = None
    named_value_sent: int = 0


@dataclass
class _CommandRequest:
    command: int
    params: tuple[float, float, float, float, float, float, float]
    source: tuple[int, int]
    link: LinkId
    confirmation: int
    frame: int | None = None  # COMMAND_INT's frame


@dataclass
class _NamedValue:
    name: str
    value: float
    time_boot_ms: int
    count: int = 0


@dataclass
class _Offboard:
    target: Command = None
    last_t: float | None = None
    stream_start_t: float | None = None


@dataclass
class _Guided:
    target: Command = None
    target_t: float = 0.0
    takeoff_down_m: float | None = None
    takeoff_xy: tuple[float, float] = (0.0, 0.0)


@dataclass
class _Battery:
    used_mah: float = 0.0
    failsafe_done: bool = False
    critical_done: bool = False


@dataclass
class _State:
    """Everything a reboot resets."""

    boot_t: float
    mode: FlightMode
    armed: bool = False
    armed_t: float = 0.0
    has_flown: bool = False
    touchdown_t: float | None = None
    hold_ned_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    takeoff_ned_m: tuple[float, float, float] | None = None
    return_phase: _ReturnPhase = _ReturnPhase.CLIMB
    return_height_m: float = 0.0
    failsafe_action_t: float | None = None
    offboard: _Offboard = field(default_factory=_Offboard)
    guided: _Guided = field(default_factory=_Guided)
    accepted: dict[tuple[int, int], tuple[object, float]] = field(default_factory=dict)
    critical: bool = False


class FakeVehicle:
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

    # -- commands ----------------------------------------------------------------

    def _command(self, request: _CommandRequest, now: float) -> list[Outgoing]:
        # A retransmission is the same command again from the same sender with
        # nothing else in between, within a short window: ack it, act once.
        key = (request.command, tuple(_param_key(p) for p in request.params))
        last = self._state.accepted.get(request.source)
        if last is not None and last[0] == key and now - last[1] <= RETRANSMIT_WINDOW_S:
            return [self._ack(request, mavlink.MAV_RESULT_ACCEPTED)]
        self._state.accepted.pop(request.source, None)
        denial = self.faults.command_denial(request.command, now)
        if denial is not None:
            return [self._ack(request, denial)]
        replies: list[Outgoing] = []
        result = self._execute(request, now, replies)
        if result == mavlink.MAV_RESULT_ACCEPTED:
            self._state.accepted[request.source] = (key, now)
        return [self._ack(request, result), *replies]

    def _ack(self, request: _CommandRequest, result: int) -> Outgoing:
        ack = mavlink.MAVLink_command_ack_message(
            request.command, result, 0, 0, request.source[0], request.source[1]
        )
        return Outgoing(ack, request.link)

    def _execute(self, r: _CommandRequest, now: float, replies: list[Outgoing]) -> int:
        p1, p2, p3, _, p5, p6, p7 = r.params
        c = r.command
        if c == mavlink.MAV_CMD_COMPONENT_ARM_DISARM:
            force = _whole(p2) == FORCE_MAGIC
            if p1 >= 0.5:
                return self._arm(now, force)
            return self._disarm(now, force, "Disarmed by external command")
        if c == mavlink.MAV_CMD_NAV_TAKEOFF:
            return self._takeoff(r, now)
        if c == mavlink.MAV_CMD_NAV_LAND:
            if self.kinematics.on_ground and not self._state.armed:
                return (
                    mavlink.MAV_RESULT_ACCEPTED
                    if self.flavour is Flavour.PX4
                    else mavlink.MAV_RESULT_FAILED
                )
            self._set_mode(FlightMode.LAND, now)
            return mavlink.MAV_RESULT_ACCEPTED
        if c == mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            return self._request_mode(FlightMode.RETURN, now)
        if c == mavlink.MAV_CMD_DO_SET_MODE:
            return self._request_mode(decode_set_mode(self.flavour, p1, p2, p3), now)
        if c in (mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES):
            message_id = (
                _whole(p1)
                if c == mavlink.MAV_CMD_REQUEST_MESSAGE
                else MESSAGE_IDS["AUTOPILOT_VERSION"]
            )
            return self._request_message(message_id, now, r.link, replies)
        if c == mavlink.MAV_CMD_GET_HOME_POSITION:
            return self._request_message(MESSAGE_IDS["HOME_POSITION"], now, r.link, replies)
        if c == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL:
            return self._set_message_interval(_whole(p1), _finite(p2), r.link)
        if c == mavlink.MAV_CMD_GET_MESSAGE_INTERVAL:
            return self._get_message_interval(_whole(p1), r.link, replies)
        if c == mavlink.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN:
            if _whole(p1) == 0:
                return mavlink.MAV_RESULT_ACCEPTED
            if _whole(p1) != 1:
                return mavlink.MAV_RESULT_UNSUPPORTED
            if self._state.armed:
                return mavlink.MAV_RESULT_DENIED
            self._begin_reboot(now)
            return mavlink.MAV_RESULT_ACCEPTED
        if c == mavlink.MAV_CMD_DO_SET_HOME:
            return self._set_home(_whole(p1) == 1, p5, p6, p7)
        if c == mavlink.MAV_CMD_DO_CHANGE_SPEED:
            if p2 > 0:
                name = "MPC_XY_VEL_MAX" if self.flavour is Flavour.PX4 else "WPNAV_SPEED"
                scale = 1.0 if self.flavour is Flavour.PX4 else 100.0
                self.params.set(name, p2 * scale)
            return mavlink.MAV_RESULT_ACCEPTED
        return mavlink.MAV_RESULT_UNSUPPORTED

    def _request_message(
        self, message_id: int, now: float, link: LinkId, replies: list[Outgoing]
    ) -> int:
        name = MESSAGE_NAMES.get(message_id)
        message = None if name is None else self._build(name, self._snapshot(now), link)
        if message is None:
            return mavlink.MAV_RESULT_UNSUPPORTED
        replies.append(Outgoing(message, link))
        return mavlink.MAV_RESULT_ACCEPTED

    def _set_message_interval(self, message_id: int, interval_us: float, link: LinkId) -> int:
        name = MESSAGE_NAMES.get(message_id)
        if name is None or name in ("AUTOPILOT_VERSION", "HEARTBEAT"):
            return mavlink.MAV_RESULT_UNSUPPORTED
        if name == "NAMED_VALUE_FLOAT":
            streamable = self.flavour is Flavour.PX4
        else:
            streamable = build(name, self._snapshot(self._last_t)) is not None
        if not streamable:
            return mavlink.MAV_RESULT_UNSUPPORTED
        streams = self._links[link].streams
        if interval_us < 0:
            streams.set_interval(name, None)
        elif interval_us == 0:
            streams.reset_default(name)
        else:
            streams.set_interval(name, interval_us / 1e6)
        return mavlink.MAV_RESULT_ACCEPTED

    def _get_message_interval(self, message_id: int, link: LinkId, replies: list[Outgoing]) -> int:
        name = MESSAGE_NAMES.get(message_id)
        if name is None:
            return mavlink.MAV_RESULT_UNSUPPORTED
        if name == "HEARTBEAT":
            interval_us = 1_000_000
        else:
            interval = self._links[link].streams.interval_s(name)
            interval_us = -1 if interval is None else round(interval * 1e6)
        replies.append(
            Outgoing(mavlink.MAVLink_message_interval_message(message_id, interval_us), link)
        )
        return mavlink.MAV_RESULT_ACCEPTED

    def _set_home(self, use_current: bool, lat: float, lon: float, alt: float) -> int:
        if use_current:
            n, e, d = self.kinematics.position_ned_m
        else:
            if not (math.isfinite(lat) and math.isfinite(lon)):
                return mavlink.MAV_RESULT_DENIED
            east, north, up = self.ekf_frame.from_geodetic(
                lat, lon, alt if math.isfinite(alt) else self.ekf_frame.alt_m
            )
            n, e, d = north, east, -up
        self.home_ned_m = (n, e, d)
        self.home_geodetic = self.ekf_frame.to_geodetic(e, n, -d)
        return mavlink.MAV_RESULT_ACCEPTED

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

    # -- telemetry -----------------------------------------------------------------

    def _snapshot(self, now: float) -> Snapshot:
        s = self._state
        kin = self.kinematics
        reported = self._frozen if self._frozen is not None else kin
        n, e, d = reported.position_ned_m
        lat, lon, alt = self.ekf_frame.to_geodetic(e, n, -d)
        velocity = (0.0, 0.0, 0.0) if self._frozen is not None else kin.velocity_ned_m_s
        an, ae, _ = kin.accel_ned_m_s2
        c, sn = math.cos(kin.yaw_rad), math.sin(kin.yaw_rad)
        forward, right = an * c + ae * sn, -an * sn + ae * c
        base_mode = (
            mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mavlink.MAV_MODE_FLAG_STABILIZE_ENABLED
        )
        if s.armed:
            base_mode |= mavlink.MAV_MODE_FLAG_SAFETY_ARMED
        if s.mode in _AUTO_MODES:
            base_mode |= mavlink.MAV_MODE_FLAG_AUTO_ENABLED
        if s.mode in _POSITION_MODES:
            base_mode |= mavlink.MAV_MODE_FLAG_GUIDED_ENABLED
        if s.critical or not self._gps_ok:
            system_status = mavlink.MAV_STATE_CRITICAL
        elif s.armed:
            system_status = mavlink.MAV_STATE_ACTIVE
        else:
            system_status = mavlink.MAV_STATE_STANDBY
        flying = s.armed and not kin.on_ground
        hover = 50 if flying else (10 if s.armed else 0)
        fraction = self._battery_fraction()
        return Snapshot(
            flavour=self.flavour,
            system_id=self.system_id,
            time_boot_ms=self.time_boot_ms(now),
            time_unix_usec=round((self.epoch_unix_s + now) * 1e6),
            base_mode=int(base_mode),
            custom_mode=encode_custom_mode(self.flavour, s.mode),
            system_status=int(system_status),
            lat_deg=lat,
            lon_deg=lon,
            alt_amsl_m=alt,
            height_above_home_m=alt - self.home_geodetic[2],
            position_ned_m=(n, e, d),
            velocity_ned_m_s=velocity,
            roll_rad=math.atan2(right, 9.81),
            pitch_rad=-math.atan2(forward, 9.81),
            yaw_rad=kin.yaw_rad,
            yaw_rate_rad_s=kin.yaw_rate_rad_s,
            gps_ok=self._gps_ok,
            estimator_ready=self._estimator_ready(now),
            prearm_ok=self._prearm_ok(now),
            landed_state=int(self.landed_state()),
            throttle_percent=hover,
            battery_remaining_fraction=fraction,
            battery_voltage_v=self.config.battery_empty_v
            + (self.config.battery_full_v - self.config.battery_empty_v) * fraction,
            battery_current_a=self._current_a,
            battery_consumed_mah=self.battery.used_mah,
            home_lat_deg=self.home_geodetic[0],
            home_lon_deg=self.home_geodetic[1],
            home_alt_m=self.home_geodetic[2],
            home_ned_m=self.home_ned_m,
            origin_lat_deg=self.ekf_frame.lat_deg,
            origin_lon_deg=self.ekf_frame.lon_deg,
            origin_alt_m=self.ekf_frame.alt_m,
            gps_accuracy_m=self.config.gps_accuracy_m,
        )

    def _build(self, name: str, snap: Snapshot, link: LinkId) -> mavlink.MAVLink_message | None:
        if name == "NAMED_VALUE_FLOAT":
            nv = self._named_value
            if self.flavour is not Flavour.PX4 or nv is None:
                return None
            return mavlink.MAVLink_named_value_float_message(
                nv.time_boot_ms, nv.name.encode("ascii"), nv.value
            )
        return build(name, snap)

    def heartbeat(self, now: float) -> mavlink.MAVLink_message:
        """The HEARTBEAT it would send at ``now``, outside the streams (a sim held at its start)."""
        message = build("HEARTBEAT", self._snapshot(now))
        assert message is not None
        return message

    def _streams(self, now: float) -> list[Outgoing]:
        out: list[Outgoing] = []
        snap: Snapshot | None = None
        cache: dict[str, mavlink.MAVLink_message | None] = {}
        for link_id, link in self._links.items():
            due = link.streams.due(now)
            next_t = link.heartbeat_next_t
            if next_t is None or now >= next_t - 1e-9:
                next_t = now + 1.0 if next_t is None or next_t + 1.0 <= now else next_t + 1.0
                link.heartbeat_next_t = next_t
                due.insert(0, "HEARTBEAT")
            for name in due:
                if name == "NAMED_VALUE_FLOAT":
                    nv = self._named_value
                    if (
                        nv is None
                        or nv.count == link.named_value_sent
                        or self.flavour is not Flavour.PX4
                    ):
                        continue
                    link.named_value_sent = nv.count
                if name not in cache:
                    if snap is None:
                        snap = self._snapshot(now)
                    cache[name] = self._build(name, snap, link_id)
                message = cache[name]
                if message is not None:
                    out.append(Outgoing(message, link_id))
        return out


def _descend(north_m: float, east_m: float, speed_m_s: float) -> PositionCommand:
    # aim below the ground so the vehicle touches down at speed, the ground stops it
    return PositionCommand((north_m, east_m, 1.0), descent_speed_m_s=speed_m_s)


def _whole(value: float) -> int:
    """A command param as an integer; NaN (MAVSDK's "unused") is 0."""
    return round(value) if math.isfinite(value) else 0


def _finite(value: float) -> float:
    return value if math.isfinite(value) else 0.0


def _param_key(value: float) -> float | str:
    return "nan" if math.isnan(value) else round(value, 5)


def _target_ok(system: int, component: int, me: int) -> bool:
    return system in (0, me) and component in (0, AUTOPILOT_COMPONENT)


# -- message handlers -----------------------------------------------------------------


def _on_command_long(
    v: FakeVehicle, msg: mavlink.MAVLink_message, now: float, link: LinkId, out: list[Outgoing]
) -> None:
    if not _target_ok(msg.target_system, msg.target_component, v.system_id):
        return
    params = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7)
    request = _CommandRequest(
        msg.command, params, (msg.get_srcSystem(), msg.get_srcComponent()), link, msg.confirmation
    )
    out.extend(v._command(request, now))


def _on_command_int(
    v: FakeVehicle, msg: mavlink.MAVLink_message, now: float, link: LinkId, out: list[Outgoing]
) -> None:
    if not _target_ok(msg.target_system, msg.target_component, v.system_id):
        return
    global_frames = (
        mavlink.MAV_FRAME_GLOBAL,
        mavlink.MAV_FRAME_GLOBAL_INT,
        mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
        mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    )
    scale = 1e-7 if msg.frame in global_frames else 1.0
    x = math.nan if msg.x == 0x7FFFFFFF else msg.x * scale
    y = math.nan if msg.y == 0x7FFFFFFF else msg.y * scale
    z = msg.z
    if msg.frame in (
        mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
        mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    ):
        z = z + v.home_geodetic[2] if math.isfinite(z) else z
    params = (msg.param1, msg.param2, msg.param3, msg.param4, x, y, z)
    request = _CommandRequest(
        msg.command, params, (msg.get_srcSystem(), msg.get_srcComponent()), link, 0, msg.frame
    )
    out.extend(v._command(request, now))


def _on_set_mode(
    v: FakeVehicle, msg: mavlink.MAVLink_message, now: float, link: LinkId, out: list[Outgoing]
) -> None:
    if msg.target_system not in (0, v.system_id):
        return
    if not msg.base_mode & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
        return
    result = v._request_mode(decode_custom_mode(v.flavour, msg.custom_mode), now)
    # SET_MODE has no ack of its own; both autopilots answer with COMMAND_ACK for DO_SET_MODE
    ack = mavlink.MAVLink_command_ack_message(
        mavlink.MAV_CMD_DO_SET_MODE, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()
    )
    out.append(Outgoing(ack, link))


def _on_param_request_list(
    v: FakeVehicle, msg: mavlink.MAVLink_message, now: float, link: LinkId, out: list[Outgoing]
) -> None:
    if _target_ok(msg.target_system, msg.target_component, v.system_id):
        out.extend(Outgoing(v.params.value_message(name), link) for name in v.params.names)


def _on_param_request_read(
    v: FakeVehicle, msg: mavlink.MAVLink_message, now: float, link: LinkId, out: list[Outgoing]
) -> None:
    if not _target_ok(msg.target_system, msg.target_component, v.system_id):
        return
    names = v.params.names
    if msg.param_index >= 0:
        name = names[msg.param_index] if msg.param_index < len(names) else None
    else:
        name = _param_name(msg.param_id)
    if name is not None and name in v.params:
        out.append(Outgoing(v.params.value_message(name), link))


def _on_param_set(
    v: FakeVehicle, msg: mavlink.MAVLink_message, now: float, link: LinkId, out: list[Outgoing]
) -> None:
    if not _target_ok(msg.target_system, msg.target_component, v.system_id):
        return
    name = _param_name(msg.param_id)
    if name not in v.params:
        return  # both autopilots stay silent about unknown names
    v.params.set(name, float(v.params.decode_wire(name, msg.param_value)))
    out.append(Outgoing(v.params.value_message(name)))  # broadcast, as both do


def _param_name(raw: bytes | str) -> str:
    text = raw.decode("ascii", "replace") if isinstance(raw, bytes) else raw
    return text.split("\x00", 1)[0]


def _mask_command(
    v: FakeVehicle,
    type_mask: int,
    position: tuple[float, float, float],
    velocity: tuple[float, float, float],
    yaw: float,
) -> Command:
    yaw_rad = None if type_mask & _IGNORE_YAW else yaw
    if type_mask & _IGNORE_POSITION == 0:
        # position and velocity both given: the velocity is the trajectory's feed-forward
        feed_forward = velocity if type_mask & _IGNORE_VELOCITY == 0 else None
        return PositionCommand(position, yaw_rad, velocity_ff_ned_m_s=feed_forward)
    if type_mask & _IGNORE_POSITION == _IGNORE_POSITION and type_mask & _IGNORE_VELOCITY == 0:
        return VelocityCommand(velocity, yaw_rad)
    return None  # partial masks and acceleration-only targets are not flown


def _on_position_target_local(
    v: FakeVehicle, msg: mavlink.MAVLink_message, now: float, link: LinkId, out: list[Outgoing]
) -> None:
    if not _target_ok(msg.target_system, msg.target_component, v.system_id):
        return
    frame = msg.coordinate_frame
    kin = v.kinematics
    position = (msg.x, msg.y, msg.z)
    velocity = (msg.vx, msg.vy, msg.vz)
    yaw = kin.yaw_rad
    c, s = math.cos(yaw), math.sin(yaw)
    body = frame in (
        mavlink.MAV_FRAME_BODY_NED,
        mavlink.MAV_FRAME_BODY_OFFSET_NED,
        mavlink.MAV_FRAME_BODY_FRD,
    )
    offset = frame in (mavlink.MAV_FRAME_LOCAL_OFFSET_NED, mavlink.MAV_FRAME_BODY_OFFSET_NED)
    if v.flavour is Flavour.PX4:
        supported = frame in (
            mavlink.MAV_FRAME_LOCAL_NED,
            mavlink.MAV_FRAME_BODY_NED,
            mavlink.MAV_FRAME_BODY_FRD,
        )
        if frame != mavlink.MAV_FRAME_LOCAL_NED and msg.type_mask & _IGNORE_POSITION == 0:
            supported = False  # PX4 flies body-frame velocities only
    else:
        supported = frame in (
            mavlink.MAV_FRAME_LOCAL_NED,
            mavlink.MAV_FRAME_LOCAL_OFFSET_NED,
            mavlink.MAV_FRAME_BODY_NED,
            mavlink.MAV_FRAME_BODY_OFFSET_NED,
        )
    if not supported:
        return
    if body:
        velocity = (c * msg.vx - s * msg.vy, s * msg.vx + c * msg.vy, msg.vz)
        position = (c * msg.x - s * msg.y, s * msg.x + c * msg.y, msg.z)
    if offset or (body and v.flavour is Flavour.ARDUPILOT):
        pn, pe, pd = kin.position_ned_m
        position = (pn + position[0], pe + position[1], pd + position[2])
    v._setpoint(_mask_command(v, msg.type_mask, position, velocity, msg.yaw), now)


def _on_position_target_global(
    v: FakeVehicle, msg: mavlink.MAVLink_message, now: float, link: LinkId, out: list[Outgoing]
) -> None:
    if not _target_ok(msg.target_system, msg.target_component, v.system_id):
        return
    frame = msg.coordinate_frame
    if frame == mavlink.MAV_FRAME_GLOBAL_INT:
        alt = msg.alt
    elif frame in (
        mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
    ):
        alt = msg.alt + v.home_geodetic[2]  # flat ground: terrain height is home height
    else:
        return
    east, north, up = v.ekf_frame.from_geodetic(msg.lat_int * 1e-7, msg.lon_int * 1e-7, alt)
    v._setpoint(
        _mask_command(v, msg.type_mask, (north, east, -up), (msg.vx, msg.vy, msg.vz), msg.yaw), now
    )


def _on_request_data_stream(
    v: FakeVehicle, msg: mavlink.MAVLink_message, now: float, link: LinkId, out: list[Outgoing]
) -> None:
    if v.flavour is not Flavour.ARDUPILOT or msg.target_system not in (0, v.system_id):
        return
    if msg.req_stream_id == mavlink.MAV_DATA_STREAM_ALL:
        groups: Sequence[int] = tuple(ARDUPILOT_STREAM_GROUPS)
    else:
        groups = (msg.req_stream_id,) if msg.req_stream_id in ARDUPILOT_STREAM_GROUPS else ()
    streams = v._links[link].streams
    for group in groups:
        for name in ARDUPILOT_STREAM_GROUPS[group]:
            on = msg.start_stop and msg.req_message_rate > 0
            streams.set_interval(name, 1.0 / msg.req_message_rate if on else None)


def _on_named_value_float(
    v: FakeVehicle, msg: mavlink.MAVLink_message, now: float, link: LinkId, out: list[Outgoing]
) -> None:
    own = (msg.get_srcSystem(), msg.get_srcComponent()) == (v.system_id, AUTOPILOT_COMPONENT)
    if v.flavour is not Flavour.PX4 or own:
        return
    count = 1 if v._named_value is None else v._named_value.count + 1
    # PX4 stamps the debug value on reception, on its own clock
    v._named_value = _NamedValue(
        _param_name(msg.name), float(msg.value), v.time_boot_ms(now), count
    )


def _on_ping(
    v: FakeVehicle, msg: mavlink.MAVLink_message, now: float, link: LinkId, out: list[Outgoing]
) -> None:
    if msg.target_system == 0 and msg.target_component == 0:
        reply = mavlink.MAVLink_ping_message(
            msg.time_usec, msg.seq, msg.get_srcSystem(), msg.get_srcComponent()
        )
        out.append(Outgoing(reply, link))


def _on_timesync(
    v: FakeVehicle, msg: mavlink.MAVLink_message, now: float, link: LinkId, out: list[Outgoing]
) -> None:
    if msg.tc1 == 0:
        reply = mavlink.MAVLink_timesync_message(round((now - v._state.boot_t) * 1e9), msg.ts1)
        out.append(Outgoing(reply, link))


_HANDLERS = {
    "COMMAND_LONG": _on_command_long,
    "COMMAND_INT": _on_command_int,
    "SET_MODE": _on_set_mode,
    "PARAM_REQUEST_LIST": _on_param_request_list,
    "PARAM_REQUEST_READ": _on_param_request_read,
    "PARAM_SET": _on_param_set,
    "SET_POSITION_TARGET_LOCAL_NED": _on_position_target_local,
    "SET_POSITION_TARGET_GLOBAL_INT": _on_position_target_global,
    "REQUEST_DATA_STREAM": _on_request_data_stream,
    "NAMED_VALUE_FLOAT": _on_named_value_float,
    "PING": _on_ping,
    "TIMESYNC": _on_timesync,
}
