"""What the progress line says the vehicle is doing: a crew follows a flight by it.

Pure: the runner passes its phase and its tracker's state, and keeps the
loop fraction shown so far.

>>> from companion.mission.phases import MissionPhase
>>> doing(MissionPhase.TRANSIT, waiting="", status=None, tracker=None, altitude_m=5.0,
...       shown_fraction=0.0)
('flying to the start', 0.0)
>>> doing(MissionPhase.TRACK, waiting="holding position, waiting for the sensor",
...       status=None, tracker=None, altitude_m=5.0, shown_fraction=0.4)
('holding position, waiting for the sensor', 0.4)
"""

from __future__ import annotations

from typing import Any

from companion.mission.phases import MissionPhase
from companion.tracking.records import TrackerStatus

__all__ = ["doing"]


def doing(
    phase: MissionPhase,
    *,
    waiting: str,
    status: TrackerStatus | None,
    tracker: Any,
    altitude_m: float,
    shown_fraction: float,
) -> tuple[str, float]:
    """The line's words, and the loop fraction shown from now on.

    ``waiting`` (what a pause waits for) wins. The loop's fraction is the
    heading's turn over 2 pi, which a weaving loop turns back and forth: it
    is shown as the most it has been (``shown_fraction``), so it never goes
    back. Past 100 % the loop is round and looks for its start; a closure
    not believed starts lap 2.
    """
    if waiting:
        return waiting, shown_fraction
    state = None if status is None else status.state
    if phase not in (MissionPhase.ACQUIRE, MissionPhase.TRACK):
        text = {
            MissionPhase.PREFLIGHT: "waiting for the autopilot: armable, home set",
            MissionPhase.ARM: "arming",
            MissionPhase.TAKEOFF: f"climbing to {altitude_m:g} m",
            MissionPhase.TRANSIT: "flying to the start",
            MissionPhase.RETURN: "going home"
            + ("" if state is None else f", the tracker {state.value}"),
        }.get(phase, phase.value)
        return text, shown_fraction
    step = getattr(tracker, "phase", "")  # the contour follower's: probe, seek, follow, ...
    looks = len(getattr(tracker, "second_looks", []))
    laps = 1 + len(getattr(tracker, "false_closures", []))
    if step == "probe":
        return "probing the field round the start for its gradient", shown_fraction
    if step == "seek":
        return "searching along the gradient for the threshold", shown_fraction
    if step in ("transit", "second_look"):
        how = "on the way" if step == "transit" else "flying it"
        return f"second look {looks} ({how})", shown_fraction
    if step == "ground_survey":  # after the loop: rings round it for the ground's line
        ring, rings, done = tracker.survey_progress
        return f"ground survey: ring {ring} of {rings}, {100 * done:3.0f} %", shown_fraction
    if phase is MissionPhase.ACQUIRE:
        return "looking for the region from the start", shown_fraction
    swept = 0.0 if status is None else status.swept_fraction
    shown_fraction = max(shown_fraction, swept)
    if laps > 1:
        return f"lap {laps} (closure {laps - 1} not believed)", shown_fraction
    if shown_fraction >= 1.0:
        return "loop 100 %, closing: looking for its first readings", shown_fraction
    return f"loop {100 * shown_fraction:3.0f} %", shown_fraction
