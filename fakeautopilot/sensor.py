"""The radiation sensor as a MAVLink component (compid 158, MAV_COMP_ID_PERIPHERAL).

MAVLink has no radiation message (a proposal was closed unmerged), so the
sensor publishes NAMED_VALUE_FLOAT, which PX4 and ArduPilot both forward and
log: ``name`` from the mission's ``sensor`` section (default ``RAD_CPS``),
``value`` the field emulator's reading at the vehicle's true position,
``time_boot_ms`` on the autopilot's clock. It sends its own 1 Hz HEARTBEAT.

Two pure pieces live here:

- ``RadiationSensor.tick(now, xy_m, time_boot_ms, height_m=None)``: the
  messages due at ``now`` for a vehicle at ``xy_m`` (mission frame, x east,
  y north [m]) and ``height_m`` above ground. A field that integrates
  (:class:`IntegratingField`, the aerial detector) is read at every tick
  and a reading is the Poisson count of the mean rate over its period; any
  other field is read once, when the reading is due (the paper's).
- ``AutopilotTracker.apply(msg, t)``: what a standalone sensor learns from an
  autopilot's telemetry: its system id, position (GLOBAL_POSITION_INT placed
  in the mission frame through ``origin``) and clock (``time_boot_ms``).

>>> from companion.config import SensorConfig
>>> class Flat:
...     def reading(self, xy_m, rng):
...         return 42.0
>>> sensor = RadiationSensor(SensorConfig(rate_hz=2.0), Flat())
>>> [m.get_type() for m in sensor.tick(0.0, (1.0, 2.0), 0)]
['HEARTBEAT', 'NAMED_VALUE_FLOAT']
>>> [m.value for m in sensor.tick(0.5, (1.0, 2.0), 500)]
[42.0]
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.config import SensorConfig
from fakeautopilot.faults import FaultPlan
from fakeautopilot.geodesy import LocalFrame

__all__ = [
    "AutopilotFix",
    "AutopilotTracker",
    "FieldModel",
    "IntegratingField",
    "RadiationSensor",
    "RateCounter",
]


SAMPLES_PER_PERIOD = 10  # an integrating field is read this often per reading, not every tick


class FieldModel(Protocol):
    """What the sensor needs of ``fakeautopilot.field.RadiationField``."""

    def reading(self, xy_m: np.ndarray, rng: np.random.Generator) -> float: ...


@runtime_checkable
class IntegratingField(Protocol):
    """A field read as a rate over time (``fakeautopilot.field.AerialField``)."""

    integrate: bool

    def rate_cps(self, xy_m: np.ndarray, height_m: float | None = None) -> float: ...

    def counts_cps(self, mean_cps: float, period_s: float, rng: np.random.Generator) -> float: ...


class RadiationSensor:
    """Heartbeat at 1 Hz and one NAMED_VALUE_FLOAT per ``1 / rate_hz``, in sim time.

    Parameters
    ----------
    config
        The mission's ``sensor`` section (name, component id, rate).
    field
        The radiation field; ``reading(xy_m, rng)`` gives one noisy count.
    faults
        Optional plan for dropouts and garbage readings.
    seed
        Seed of the reading noise.
    """

    def __init__(
        self,
        config: SensorConfig,
        field: FieldModel,
        faults: FaultPlan | None = None,
        *,
        seed: int = 0,
    ) -> None:
        self.config = config
        self.field = field
        self.faults = faults
        self.rng = np.random.default_rng(np.random.SeedSequence([seed, config.component_id]))
        self._name = config.name.encode("ascii")
        self._next_heartbeat_t: float | None = None
        self._next_reading_t: float | None = None
        self.published = 0
        # what an integrating field has counted of the reading's period so far
        self._counter = RateCounter(field) if isinstance(field, IntegratingField) else None

    @property
    def component_id(self) -> int:
        return self.config.component_id

    def heartbeat(self) -> mavlink.MAVLink_heartbeat_message:
        return mavlink.MAVLink_heartbeat_message(
            mavlink.MAV_TYPE_GENERIC,
            mavlink.MAV_AUTOPILOT_INVALID,
            0,
            0,
            mavlink.MAV_STATE_ACTIVE,
            3,
        )

    def tick(
        self,
        now: float,
        xy_m: tuple[float, float] | None,
        time_boot_ms: int,
        height_m: float | None = None,
    ) -> list[mavlink.MAVLink_message]:
        """Messages due at ``now`` for a vehicle truly at ``xy_m`` (``None``: heartbeat only).

        ``height_m`` is the vehicle's true height above ground [m], read by an
        :class:`IntegratingField` (None: the field's flight height).
        """
        out: list[mavlink.MAVLink_message] = []
        if self._next_heartbeat_t is not None and now < self._next_heartbeat_t - 1.0:
            self._next_heartbeat_t = self._next_reading_t = None  # a new time base: start over
            if self._counter is not None:
                self._counter.restart()
        if self._next_heartbeat_t is None or now >= self._next_heartbeat_t - 1e-9:
            out.append(self.heartbeat())
            self._next_heartbeat_t = _next(self._next_heartbeat_t, 1.0, now)
        period = 1.0 / self.config.rate_hz
        counter = self._counter
        if xy_m is None:
            if counter is not None:
                counter.restart()  # no position: the period's count starts again
            return out
        due = self._next_reading_t is None or now >= self._next_reading_t - 1e-9
        if counter is not None and (due or counter.since(now) >= period / SAMPLES_PER_PERIOD):
            counter.add(xy_m, height_m, now)
        if due:
            self._next_reading_t = _next(self._next_reading_t, period, now)
            value: float | None
            if counter is not None:
                value = counter.reading(period, self.rng)
            else:
                value = float(self.field.reading(np.asarray(xy_m, dtype=float), self.rng))
            if self.faults is not None and value is not None:
                value = self.faults.sensor_reading(value, now)
            if value is not None:
                out.append(
                    mavlink.MAVLink_named_value_float_message(time_boot_ms, self._name, value)
                )
                self.published += 1
        return out


class RateCounter:
    """What an integrating detector counts over one reading: its rate along the path.

    ``add`` the rate at each sampled position (the trapezoid rule between
    samples); ``reading`` then draws the period's Poisson counts at the mean
    rate and starts the next period. The fake's sensor and the offline
    simulation both count this way.
    """

    def __init__(self, field: IntegratingField) -> None:
        self.field = field
        self._counted = 0.0  # [counts] of the period so far ...
        self._counted_s = 0.0  # ... over this long [s]
        self._last: tuple[float, float] | None = None  # (t [s], rate [cps]) of the last sample

    def restart(self) -> None:
        """Forget the period so far (no position, or a new time base)."""
        self._counted = self._counted_s = 0.0
        self._last = None

    def since(self, t: float) -> float:
        """Seconds from the last sample to ``t`` (infinite before the first)."""
        return math.inf if self._last is None else t - self._last[0]

    def add(self, xy_m: tuple[float, float], height_m: float | None, t: float) -> None:
        """The rate at ``xy_m`` and ``height_m`` at time ``t``, added to the period's count."""
        rate = self.field.rate_cps(np.asarray(xy_m, dtype=float), height_m)
        if self._last is not None and t > self._last[0]:
            dt = t - self._last[0]
            self._counted += 0.5 * (rate + self._last[1]) * dt
            self._counted_s += dt
        self._last = (t, rate)

    def reading(self, period_s: float, rng: np.random.Generator) -> float:
        """The reading due now [cps]: Poisson counts of the period's mean rate, over the period."""
        mean = 0.0 if self._last is None else self._last[1]
        if self.field.integrate and self._counted_s > 0:
            mean = self._counted / self._counted_s
        self._counted = self._counted_s = 0.0
        return self.field.counts_cps(mean, period_s, rng)


def _next(previous: float | None, period: float, now: float) -> float:
    if previous is None or previous + period <= now:
        return now + period
    return previous + period


REBOOT_JUMP_MS = 1000  # the autopilot's boot time going back by more: it rebooted


@dataclass(frozen=True)
class AutopilotFix:
    """The autopilot's position at local time ``t`` [s], in the mission frame."""

    t_s: float
    xy_m: tuple[float, float]
    velocity_en_m_s: tuple[float, float]
    time_boot_ms: int
    height_m: float | None = None  # above home (GLOBAL_POSITION_INT.relative_alt) [m]


class AutopilotTracker:
    """Follows one autopilot's GLOBAL_POSITION_INT and clock from its telemetry.

    The first HEARTBEAT from a flight controller (``autopilot`` not INVALID)
    picks the system; messages of other systems are ignored.
    """

    def __init__(self, frame: LocalFrame) -> None:
        self.frame = frame
        self.system_id: int | None = None
        self.autopilot: int | None = None  # the HEARTBEAT's MAV_AUTOPILOT
        self.fix: AutopilotFix | None = None
        self._latest: tuple[float, int] | None = None  # (local t [s], its time_boot_ms)

    def apply(self, msg: mavlink.MAVLink_message, t: float) -> None:
        """Take one received message at local time ``t`` [s]."""
        kind = msg.get_type()
        if kind == "HEARTBEAT":
            if self.system_id is None and msg.autopilot != mavlink.MAV_AUTOPILOT_INVALID:
                self.system_id = msg.get_srcSystem()
                self.autopilot = msg.autopilot
            return
        if (
            self.system_id is None
            or msg.get_srcSystem() != self.system_id
            or msg.get_srcComponent() != 1
        ):
            return
        boot_ms = getattr(msg, "time_boot_ms", None)
        if isinstance(boot_ms, int) and (
            self._latest is None
            or boot_ms >= self._latest[1]
            or boot_ms < self._latest[1] - REBOOT_JUMP_MS  # it rebooted
        ):
            # the latest, not the least delayed: a lockstep SITL's time runs slower
            # than the speed-up asked for, and the sensor's local clock with it
            self._latest = (t, boot_ms)
        if kind == "GLOBAL_POSITION_INT" and (msg.lat, msg.lon) != (0, 0):
            # lat = lon = 0 is no position: ArduPilot's before its GPS fix
            east, north, _ = self.frame.from_geodetic(
                msg.lat * 1e-7, msg.lon * 1e-7, msg.alt * 1e-3
            )
            velocity = (msg.vy / 100.0, msg.vx / 100.0)  # NED cm/s -> east, north m/s
            height = msg.relative_alt * 1e-3  # [mm] -> [m], above home: the ground at home
            self.fix = AutopilotFix(t, (east, north), velocity, msg.time_boot_ms, height)

    def time_boot_ms(self, t: float, max_gap_s: float = 1.0) -> int | None:
        """The autopilot's ``time_boot_ms`` at local time ``t``: its latest, run on from there.

        None until known, and once nothing timed has come for ``max_gap_s``.
        """
        if self._latest is None or t - self._latest[0] > max_gap_s:
            return None
        since_s = max(0.0, t - self._latest[0])
        return self._latest[1] + math.floor(since_s * 1000.0)

    def position_xy_m(self, t: float, max_age_s: float = 1.0) -> tuple[float, float] | None:
        """Position extrapolated to ``t`` with the last velocity; ``None`` if stale."""
        fix = self.fix
        if fix is None or t - fix.t_s > max_age_s:
            return None
        dt = t - fix.t_s
        return (
            fix.xy_m[0] + fix.velocity_en_m_s[0] * dt,
            fix.xy_m[1] + fix.velocity_en_m_s[1] * dt,
        )
