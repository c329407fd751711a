"""How the vehicle is sent to a point, and when it has arrived there.

Two rules the runner flies by, pure (no I/O, no clock):

- ``lead_point``: a continuous tracker's target is flown towards at cruise,
  slowing near it, as the offline simulation's point-mass controller does;
- ``arrived``: step mode measures only where the vehicle has come to rest
  at its target. Within the tolerance alone is not enough (the paper's arc
  step, 0.1 m, is no longer than the default tolerance, so the vehicle
  "arrived" at once and dwelt while still closing in, measuring ~5 cm short
  of every target): it must be at rest too. And a real GNSS estimate that
  jitters by more than the tolerance (PX4 SIH's, +/- 0.5 m) never has one
  fix within it and at rest: there arrival is judged on the last second's
  average.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from companion.mavlink.history import History
from companion.mavlink.state import GlobalPosition
from companion.mission.frame import MissionFrame

__all__ = ["APPROACH_GAIN_1_S", "arrived", "jitter_m", "lead_point", "settled_on_average"]

FloatArray = NDArray[np.float64]

SETTLE_SPEED_M_S = 0.05  # at rest: slower than this [m/s, horizontal] ...
SETTLE_SPEED_FRACTION = 0.05  # ... or than this fraction of cruise, if faster (field scale)
SETTLE_AFTER_MS = 300  # judged on samples this long after the target was sent [ms, autopilot]
SETTLE_WINDOW_MS = 1000  # an estimate less accurate than the tolerance: settled on average
# A continuous tracker's target is reached at cruise, slowing within cruise / this
# of it [1/s]: the proportional gain of the point-mass controller the offline
# simulation flies (fakeautopilot/dynamics.py), so a target as near as the
# probe's asks for the same slower, tighter pass through MAVLink as offline.
APPROACH_GAIN_1_S = 1.5


def arrived(
    state: Any,
    history: History[GlobalPosition],
    frame: MissionFrame,
    *,
    goal: tuple[float, float],
    sent_ms: int,
    tolerance_m: float,
    cruise_m_s: float = 1.0,
) -> bool:
    """Whether the vehicle (``state``, a ``VehicleState``) has come to rest at ``goal``.

    Judged on positions from ``SETTLE_AFTER_MS`` after the target was sent
    (``sent_ms``, the autopilot's time): before it moves, a vehicle at rest
    one short step away looks settled already. Where the estimate is as
    good as the tolerance (its reported accuracy and twice its measured
    scatter), on the last sample: within ``tolerance_m`` and at rest. Where
    it is worse, on the last second's average (``settled_on_average``).
    At rest is slower than ``SETTLE_SPEED_M_S`` or 5 % of ``cruise_m_s``,
    the faster: a survey flown at 5 m/s in steps of tens of metres, on an
    estimate whose velocity carries GNSS noise (PX4 SIH's), is never at 5 cm/s.
    """
    p = state.global_position
    if p is None or p.time_boot_ms < sent_ms + SETTLE_AFTER_MS:
        return False
    window = _window(history, frame, sent_ms, p.time_boot_ms)
    scatter_m = 0.0 if window is None else jitter_m(window)
    accuracy = max(state.gps_accuracy_m or 0.0, 2.0 * scatter_m)
    if accuracy <= tolerance_m:  # the last sample says
        near = math.dist(frame.to_local(p.lat_deg, p.lon_deg), goal)
        v = state.velocity
        speed = math.inf if v is None else math.hypot(v.north_m_s, v.east_m_s)
        at_rest_m_s = max(SETTLE_SPEED_M_S, SETTLE_SPEED_FRACTION * cruise_m_s)
        return near <= tolerance_m and speed <= at_rest_m_s
    return window is not None and settled_on_average(window, goal, accuracy)


def _window(
    history: History[GlobalPosition], frame: MissionFrame, sent_ms: int, latest_ms: int
) -> FloatArray | None:
    """The last ``SETTLE_WINDOW_MS`` of positions since the target: rows (t [s], x, y [m]).

    None while they span less than 0.8 of the window, or are fewer than 4.
    """
    start_ms = max(sent_ms + SETTLE_AFTER_MS, latest_ms - SETTLE_WINDOW_MS)
    window = history.since(start_ms)
    if len(window) < 4:
        return None
    if window[-1].time_boot_ms - window[0].time_boot_ms < 0.8 * SETTLE_WINDOW_MS:
        return None
    return np.array(
        [(q.time_boot_ms / 1000.0, *frame.to_local(q.lat_deg, q.lon_deg)) for q in window]
    )


def lead_point(
    here: tuple[float, float], goal: tuple[float, float], speed_m_s: float, lead_s: float
) -> tuple[tuple[float, float], tuple[float, float]]:
    """The point ``lead_s`` ahead of ``here`` towards ``goal`` at ``speed_m_s``, and that velocity.

    Nearer the goal than ``speed_m_s / APPROACH_GAIN_1_S`` the speed falls
    in proportion to the distance; once the point would pass the goal, the
    goal itself, at rest. The velocity is (x east, y north) [m/s].

    >>> lead_point((0.0, 0.0), (2.0, 0.0), 1.0, 0.1)
    ((0.1, 0.0), (1.0, 0.0))
    >>> lead_point((0.0, 0.0), (0.5, 0.0), 1.0, 0.25)  # near: 1.5 /s x 0.5 m
    ((0.1875, 0.0), (0.75, 0.0))
    >>> lead_point((0.0, 0.0), (0.5, 0.0), 1.0, 1.0)
    ((0.5, 0.0), (0.0, 0.0))
    """
    d = math.dist(here, goal)
    speed_m_s = min(speed_m_s, APPROACH_GAIN_1_S * d)
    step = speed_m_s * lead_s
    if d <= step:
        return goal, (0.0, 0.0)
    ux, uy = (goal[0] - here[0]) / d, (goal[1] - here[1]) / d
    return (here[0] + step * ux, here[1] + step * uy), (speed_m_s * ux, speed_m_s * uy)


def jitter_m(window: FloatArray) -> float:
    """RMS scatter [m] of a window of positions (t, x, y) about a straight, steady path.

    What the estimate moves by from fix to fix, its motion taken out: 0 on
    the fake's smooth estimate, about 0.3 m on PX4 SIH's.
    """
    t = window[:, 0] - window[:, 0].mean()
    design = np.column_stack([np.ones_like(t), t])
    residuals = window[:, 1:] - design @ np.linalg.lstsq(design, window[:, 1:], rcond=None)[0]
    return float(np.sqrt(np.mean(np.sum(residuals**2, axis=1))))


def settled_on_average(window: FloatArray, goal: tuple[float, float], accuracy_m: float) -> bool:
    """Settled, judged on the window's average: for an estimate that jitters.

    A real GNSS estimate moves by about its accuracy from fix to fix (PX4
    SIH: h_acc 0.9 m, the estimate +/- 0.5 m, its velocity +/- 0.3 m/s), so
    no single sample is within a 0.1 m tolerance and at rest, and the
    vehicle would hover at its target until the transit timed out. Here the
    window's mean must be within ``accuracy_m`` of the goal (the reported
    accuracy, or twice the scatter measured, whichever is more), and the
    move between its halves' means slower than a quarter of that per second.
    """
    half = len(window) // 2
    moved_m = float(np.hypot(*(window[half:, 1:].mean(axis=0) - window[:half, 1:].mean(axis=0))))
    span_s = float(window[-1, 0] - window[0, 0])
    near = math.dist(tuple(window[:, 1:].mean(axis=0)), goal)
    speed = moved_m / (0.5 * span_s)
    return near <= accuracy_m and speed <= max(SETTLE_SPEED_M_S, 0.25 * accuracy_m)
