"""What a flight counted, for its summary: readings, the link's drops, the senders ignored.

`flight_counters` reads a finished (or ending) `MissionRunner`; `link_counters`
reads its link alone: what MAVLink 2 signing dropped, by reason; on a
``udpin`` link the peer's address and the datagrams dropped from any other;
and every sender on the link that the mission did not listen to (another
vehicle, a second sensor, a ground station), with how many messages each sent.

>>> link_counters(None, None, sensor_component_id=158)
{'signing': 'off'}
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from companion.mavlink.clock import AutopilotClock
from companion.mavlink.connection import MavLink
from companion.mavlink.signing import DROP_REASONS
from companion.mission.flight_outputs import estimate_details

if TYPE_CHECKING:
    from companion.mission.runner import MissionRunner

__all__ = ["flight_counters", "link_counters"]


def link_counters(
    link: MavLink | None, autopilot: tuple[int, int] | None, *, sensor_component_id: int
) -> dict[str, Any]:
    """The link's signing drops and the senders it heard but did not listen to.

    Parameters
    ----------
    link
        The flight's link (None: none was opened).
    autopilot
        The autopilot's ``(system_id, component_id)``, once discovered.
    sensor_component_id
        The configured sensor's component (on the autopilot's system).
    """
    if link is None:
        return {"signing": "off"}
    signing = link.codec.signing
    out: dict[str, Any] = {
        "signing": "off" if signing is None else "required" if signing.required else "optional"
    }
    if signing is not None:
        out["frames_dropped"] = {k: link.codec.stats.dropped.get(k, 0) for k in DROP_REASONS}
        out["frames_signed"] = signing.accepted_signed
        out["frames_unsigned_taken"] = signing.accepted_unsigned
    if link.pin is not None:  # udpin: the one address taken, and what came from others
        out.update(link.pin.counters())
    expected = set() if autopilot is None else {autopilot, (autopilot[0], sensor_component_id)}
    out["other_senders"] = {
        f"{system}/{component}": count
        for (system, component), count in sorted(link.sources.items())
        if (system, component) not in expected
    }
    return out


def flight_counters(runner: MissionRunner) -> dict[str, Any]:
    """Every count of the flight, for its summary (see docs/outputs.md)."""
    intake, vehicle, clock = runner.intake, runner.vehicle, runner.clock
    return {
        "readings_accepted": 0 if intake is None else intake.accepted,
        "readings_rejected": {} if intake is None else dict(intake.rejected),
        "messages_ignored": {} if intake is None else dict(intake.ignored),
        "link": link_counters(
            runner.link,
            None if vehicle is None else vehicle.target,
            sensor_component_id=runner.mission.sensor.component_id,
        ),
        "geofence_clamps": runner.fence_clamps,
        # GLOBAL_POSITION_INT from before a GPS fix (lat = lon = 0 and the like): not taken
        "positions_before_fix": 0 if vehicle is None else vehicle.tracker.before_fix,
        # where the vehicle took off, in the mission's frame [m] (None: never heard)
        "home_m": runner.home_or_none(),
        "setpoints_sent": runner.setpoints_sent,
        **estimate_details(runner.tracker),
        "compute_s": runner.compute_s,
        "step_compute_s": runner.step_compute_s,
        "reading_to_setpoint_median_s": (
            float(np.median(runner.latencies_s)) if runner.latencies_s else None
        ),
        # the autopilot's time per wall second, as the companion's clock measured it
        # (a simulator's achieved speed-up; None: not on the autopilot's clock)
        "autopilot_time_rate": (
            round(clock.rate, 3) if isinstance(clock, AutopilotClock) else None
        ),
        # the autopilot's own horizontal accuracy over the readings (None: not reported)
        "position_accuracy_m": (
            float(np.median(runner.position_accuracies_m)) if runner.position_accuracies_m else None
        ),
    }
