"""The simulator's journal: what the fake did, as JSON lines, for a soak to check against.

A flight's record (the companion's ``flight.jsonl``) says what the companion
took in; the journal says what the simulator gave it, from the simulator's
side, so that the two can be compared without taking the companion's word:

- ``reading``: every NAMED_VALUE_FLOAT the sensor sent: the sim time ``t``
  [s], its ``time_boot_ms`` and ``value`` as they went on the wire (the value
  rounded to float32, NaN and infinities as ``null``, as JSON and
  ``flight.jsonl`` write them), ``boot`` (the autopilot's reboots so far: a
  ``time_boot_ms`` starts again at each) and ``copies``, how many copies the
  link faults let out (0: lost on the way, 2: duplicated), summed over links;
- ``state``: the vehicle as the autopilot holds it, at every change of mode,
  armed, landed state or reboot: ``mode``, ``armed``, ``landed`` (a
  ``LandedState`` name), ``height_m``, ``xy_m`` (the mission frame),
  ``rebooting``; and at every ``every_s`` of sim time;
- ``fault``: each fault injected that is not a per-packet one (GPS lost and
  regained, a reboot, a battery drop, a sensor dropout or garbage reading);
- ``final``: the last ``state``, written when the journal closes.

A reading is identified by ``(time_boot_ms, value)``: the sensor sends at
most one a period, and a reboot that restarts the clock would have to repeat
both to be confused (a soak compares multisets, so even that is counted).

The writer does I/O but keeps no clock: time comes in as data.

>>> import io, json
>>> out = io.StringIO()
>>> journal = Journal(out)
>>> journal.reading(1.25, 1250, 3.1, copies=1)
>>> json.loads(out.getvalue())["value"] == float32(3.1)
True
"""

from __future__ import annotations

import json
import math
import struct
from pathlib import Path
from typing import IO, Any

from fakeautopilot.faults import FaultRecord
from fakeautopilot.vehicle import VehicleStatus

__all__ = ["JOURNALLED_FAULTS", "Journal", "float32", "state_fields"]

# the fault records journalled: not the per-packet ones (loss_up, duplicate_down, ...)
JOURNALLED_FAULTS = frozenset(
    {
        "gps_lost",
        "gps_restored",
        "reboot",
        "battery_drop",
        "pilot_takeover",
        "sensor_dropout",
        "sensor_garbage",
        "command_denied",
    }
)


def float32(value: float) -> float | None:
    """``value`` as a NAMED_VALUE_FLOAT carries it, or None when it is not finite."""
    if not math.isfinite(value):
        return None
    try:
        rounded = float(struct.unpack("<f", struct.pack("<f", value))[0])
    except OverflowError:  # past float32's range: the wire says inf
        return None
    return rounded if math.isfinite(rounded) else None


def state_fields(status: VehicleStatus) -> dict[str, Any]:
    """What a ``state`` record holds of the vehicle's status."""
    x, y = status.mission_xy_m
    return {
        "mode": status.flight_mode.name,
        "armed": status.armed,
        "landed": status.landed_state.name,
        "height_m": round(-status.position_ned_m[2], 3),
        "xy_m": [round(x, 3), round(y, 3)],
        "rebooting": status.rebooting,
    }


class Journal:
    """JSON lines to ``out`` (a path, opened and owned, or an open text stream).

    Parameters
    ----------
    out
        Where to write.
    every_s
        Sim time between two ``state`` records when nothing changes [s].
    """

    def __init__(self, out: str | Path | IO[str], *, every_s: float = 10.0) -> None:
        if isinstance(out, str | Path):
            self._fh: IO[str] | None = Path(out).open("w", encoding="utf-8")  # noqa: SIM115
            self._owned = True
        else:
            self._fh, self._owned = out, False
        self.every_s = every_s
        self.boot = 0
        self.readings = 0
        self._last_state: tuple[Any, ...] | None = None
        self._last_state_t = -math.inf
        self._last: dict[str, Any] | None = None

    def _write(self, kind: str, t: float, **data: Any) -> None:
        if self._fh is None:
            return
        self._fh.write(json.dumps({"kind": kind, "t": round(t, 4), **data}) + "\n")
        self._fh.flush()

    def reading(self, t: float, time_boot_ms: int, value: float, *, copies: int) -> None:
        """The sensor sent one reading at sim time ``t`` [s]."""
        self.readings += 1
        self._write(
            "reading",
            t,
            time_boot_ms=int(time_boot_ms),
            value=float32(value),
            boot=self.boot,
            copies=copies,
        )

    def state(self, t: float, status: VehicleStatus) -> None:
        """The vehicle at ``t``: written when it changed, or ``every_s`` after the last."""
        fields = state_fields(status)
        key = (fields["mode"], fields["armed"], fields["landed"], fields["rebooting"])
        if key == self._last_state and t - self._last_state_t < self.every_s:
            self._last = fields
            return
        if self._last_state is not None and self._last_state[3] and not fields["rebooting"]:
            self.boot += 1  # back from a reboot: its clock starts again
        self._last_state, self._last_state_t, self._last = key, t, fields
        self._write("state", t, **fields)

    def fault(self, record: FaultRecord) -> None:
        if record.kind in JOURNALLED_FAULTS:
            self._write("fault", record.t_s, fault=record.kind, detail=record.detail)

    def close(self, t: float) -> None:
        """Write the ``final`` state (the last seen) and close."""
        if self._fh is None:
            return
        if self._last is not None:
            self._write("final", t, **self._last)
        if self._owned:
            self._fh.close()
        self._fh = None
