"""Fault injection: the seeded plan that applies a mission's ``sim.faults`` section.

The section itself is validated by ``companion.config.faults``.

The plan is pure: it reads no clock and does no I/O. The shell asks it, per
packet and per reading, what happens (``uplink(t)``, ``downlink(t)``,
``sensor_reading(value, t)``), and polls ``due(t)`` for scheduled events. Every
fault it injects is appended to ``records`` with its sim time; the shell drains
and logs them (``drain()``).

Each concern draws from its own child of one ``SeedSequence``, so adding a
sensor fault does not change which packets are lost.

A YAML example::

    sim:
      faults:
        seed: 7
        link:
          loss_up_probability: 0.05      # client -> autopilot
          loss_down_probability: 0.05    # autopilot -> client
          duplicate_probability: 0.01
          reorder_probability: 0.01
          latency_s: 0.05
          blackouts: [{start_s: 20, duration_s: 2}]
        sensor:
          dropout_probability: 0.02
          garbage_probability: 0.01
          garbage_kinds: [nan, negative, spike]
        deny_commands: [{command: COMPONENT_ARM_DISARM, count: 1}]
        gps_loss: [{start_s: 40, duration_s: 5}]
        battery_drops: [{at_s: 60, remaining_fraction: 0.12}]
        pilot_takeovers: [{at_s: 80}]
        reboots: [{at_s: 120}]

>>> plan = FaultPlan(FaultsConfig.model_validate({"link": {"loss_up_probability": 1.0}}))
>>> plan.uplink(1.5)
()
>>> plan.drain()[0].kind
'loss_up'
>>> FaultPlan(FaultsConfig()).uplink(1.5)
(0.0,)
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.config.faults import FaultsConfig

__all__ = ["FaultEvent", "FaultKind", "FaultPlan", "FaultRecord"]

_RESULTS = {
    "DENIED": mavlink.MAV_RESULT_DENIED,
    "TEMPORARILY_REJECTED": mavlink.MAV_RESULT_TEMPORARILY_REJECTED,
    "FAILED": mavlink.MAV_RESULT_FAILED,
    "UNSUPPORTED": mavlink.MAV_RESULT_UNSUPPORTED,
}


class FaultKind(enum.Enum):
    """Scheduled events the vehicle must act on."""

    GPS_LOST = "gps_lost"
    GPS_RESTORED = "gps_restored"
    BATTERY_DROP = "battery_drop"
    PILOT_TAKEOVER = "pilot_takeover"
    REBOOT = "reboot"


@dataclass(frozen=True)
class FaultEvent:
    """A scheduled fault that fell due: ``value`` is the fraction or mode, if any."""

    t_s: float
    kind: FaultKind
    value: float | str | None = None


@dataclass(frozen=True)
class FaultRecord:
    """One injected fault, for the log: sim time [s], kind and detail."""

    t_s: float
    kind: str
    detail: str = ""


class FaultPlan:
    """The seeded plan of ``FaultsConfig``; pure, with time passed in.

    Parameters
    ----------
    config
        The validated ``sim.faults`` section.
    """

    def __init__(self, config: FaultsConfig) -> None:
        self.config = config
        children = np.random.SeedSequence(config.seed).spawn(3)
        self._rng_up = np.random.default_rng(children[0])
        self._rng_down = np.random.default_rng(children[1])
        self._rng_sensor = np.random.default_rng(children[2])
        self._denials_left = [d.count for d in config.deny_commands]
        self._pending: list[FaultEvent] = self._schedule(config)
        self.records: list[FaultRecord] = []

    @staticmethod
    def _schedule(config: FaultsConfig) -> list[FaultEvent]:
        events = [FaultEvent(w.start_s, FaultKind.GPS_LOST) for w in config.gps_loss]
        events += [
            FaultEvent(w.start_s + w.duration_s, FaultKind.GPS_RESTORED) for w in config.gps_loss
        ]
        events += [
            FaultEvent(b.at_s, FaultKind.BATTERY_DROP, b.remaining_fraction)
            for b in config.battery_drops
        ]
        events += [
            FaultEvent(p.at_s, FaultKind.PILOT_TAKEOVER, p.mode) for p in config.pilot_takeovers
        ]
        events += [FaultEvent(r.at_s, FaultKind.REBOOT) for r in config.reboots]
        return sorted(events, key=lambda e: e.t_s)

    def _record(self, t: float, kind: str, detail: str = "") -> None:
        self.records.append(FaultRecord(t, kind, detail))

    def drain(self) -> list[FaultRecord]:
        """Return and forget the records injected since the last drain."""
        out, self.records = self.records, []
        return out

    # -- links ---------------------------------------------------------------

    def _blackout(self, t: float) -> bool:
        return any(w.holds(t) for w in self.config.link.blackouts)

    def _packet(
        self, t: float, rng: np.random.Generator, loss: float, direction: str
    ) -> tuple[float, ...]:
        link = self.config.link
        if self._blackout(t):
            self._record(t, "blackout_" + direction)
            return ()
        if loss > 0 and rng.random() < loss:
            self._record(t, "loss_" + direction)
            return ()
        delay = link.latency_s
        if link.jitter_s > 0:
            delay += float(rng.uniform(0.0, link.jitter_s))
        if link.reorder_probability > 0 and rng.random() < link.reorder_probability:
            self._record(t, "reorder_" + direction, f"held {link.reorder_delay_s:g} s")
            delay += link.reorder_delay_s
        if link.duplicate_probability > 0 and rng.random() < link.duplicate_probability:
            self._record(t, "duplicate_" + direction)
            return (delay, delay)
        return (delay,)

    def uplink(self, t: float) -> tuple[float, ...]:
        """Delays [s] with which one received packet reaches the autopilot.

        ``()`` means lost, two entries duplicated; a longer delay than the
        packets after it reorders it.
        """
        return self._packet(t, self._rng_up, self.config.link.loss_up_probability, "up")

    def downlink(self, t: float) -> tuple[float, ...]:
        """Delays [s] with which one sent packet leaves the autopilot (as ``uplink``)."""
        return self._packet(t, self._rng_down, self.config.link.loss_down_probability, "down")

    # -- sensor --------------------------------------------------------------

    def sensor_reading(self, value: float, t: float) -> float | None:
        """The reading as published: ``None`` when dropped, else maybe garbage."""
        cfg = self.config.sensor
        rng = self._rng_sensor
        if any(w.holds(t) for w in cfg.dropouts):
            self._record(t, "sensor_dropout", "scheduled")
            return None
        if cfg.dropout_probability > 0 and rng.random() < cfg.dropout_probability:
            self._record(t, "sensor_dropout", "random")
            return None
        if cfg.garbage_probability > 0 and rng.random() < cfg.garbage_probability:
            kind = cfg.garbage_kinds[int(rng.integers(len(cfg.garbage_kinds)))]
            if kind == "nan":
                garbage = math.nan
            elif kind == "negative":
                garbage = -abs(value) - 1.0
            else:
                garbage = abs(value) * cfg.spike_factor + cfg.spike_factor
            self._record(t, "sensor_garbage", f"{kind}: {value:g} -> {garbage:g}")
            return garbage
        return value

    # -- commands and schedule -----------------------------------------------

    def command_denial(self, command: int, t: float) -> int | None:
        """The MAV_RESULT to deny ``command`` with now, or ``None`` to let it through."""
        for i, denial in enumerate(self.config.deny_commands):
            if denial.command_id == command and t >= denial.after_s and self._denials_left[i] > 0:
                self._denials_left[i] -= 1
                self._record(t, "command_denied", f"command {command}: {denial.result}")
                return _RESULTS[denial.result]
        return None

    def gps_available(self, t: float) -> bool:
        """Whether GPS has a fix at ``t`` (false inside a ``gps_loss`` window)."""
        return not any(w.holds(t) for w in self.config.gps_loss)

    def due(self, t: float) -> list[FaultEvent]:
        """Scheduled events with ``t_s <= t`` not returned before, in time order."""
        out = []
        while self._pending and self._pending[0].t_s <= t:
            event = self._pending.pop(0)
            detail = "" if event.value is None else str(event.value)
            self._record(event.t_s, event.kind.value, detail)
            out.append(event)
        return out
