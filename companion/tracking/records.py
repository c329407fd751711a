"""Input and output records of the tracking core: small frozen nouns."""

from __future__ import annotations

import enum
from dataclasses import dataclass

__all__ = [
    "NO_LEVEL_AT_START",
    "Measurement",
    "PathRow",
    "PositionTarget",
    "TrackerState",
    "TrackerStatus",
]

NO_LEVEL_AT_START = (
    "the reading at the start x0 is 0, so beta = z(x0) bounds no region: "
    "start on the boundary, or give mission.threshold"
)
"""The ``no_region`` message when ``threshold: start`` reads nothing at x0."""


@dataclass(frozen=True)
class Measurement:
    """One sensor reading and where it was taken.

    Attributes
    ----------
    t : float
        Time the reading was taken [s], any monotonic origin.
    xy_m : tuple of float
        Local position (x east, y north) of the sensor at ``t`` [m].
    value : float
        The reading [counts].
    """

    t: float
    xy_m: tuple[float, float]
    value: float


# What the crew's files say of a reading besides its `Measurement`: (t [s], UTC, height
# above home [m]); the runner fills it in flight, the outputs write it (path_local.csv).
PathRow = tuple[float | None, str, float | None]


@dataclass(frozen=True)
class PositionTarget:
    """Where the vehicle should go next, in the local frame [m].

    ``measure`` is True when the tracker wants a reading taken there (step
    mode: fly, settle within tolerance, dwell, then report one measurement).
    ``speed_m_s``, if given, caps the speed the vehicle flies towards it at,
    below the mission's cruise speed (continuous mode).
    """

    xy_m: tuple[float, float]
    measure: bool = True
    speed_m_s: float | None = None


class TrackerState(enum.Enum):
    """What the tracker does next."""

    ACQUIRING = "acquiring"  # looking for O_ref, a point inside the region
    TRACKING = "tracking"  # following the boundary
    CLOSED = "closed"  # the loop closed: estimate now (terminal)
    NO_REGION = "no_region"  # no point above beta found near the start (terminal)
    BUDGET_EXHAUSTED = "budget_exhausted"  # the step budget ran out first (terminal)
    LOST = "lost"  # the readings stopped crossing beta: the boundary is behind (terminal)
    SUSPECT = "suspect"  # it closed, but the loop failed its checks every time (terminal)

    @property
    def terminal(self) -> bool:
        return self in (
            TrackerState.CLOSED,
            TrackerState.NO_REGION,
            TrackerState.BUDGET_EXHAUSTED,
            TrackerState.LOST,
            TrackerState.SUSPECT,
        )


@dataclass(frozen=True)
class TrackerStatus:
    """The tracker's answer to one measurement.

    Attributes
    ----------
    state : TrackerState
    target : PositionTarget or None
        Next place to go; None once the state is terminal.
    beta : float or None
        The threshold [counts], once known.
    reference_m : tuple of float or None
        O_ref [m], once found.
    swept_fraction : float
        Fraction of the full turn 2 pi swept so far, in [0, 1].
    delta_theta_rad : float
        The angular increment in force [rad].
    samples : int
        Measurements consumed so far, acquisition included.
    message : str
        Why a terminal state was reached, empty otherwise.
    """

    state: TrackerState
    target: PositionTarget | None
    beta: float | None
    reference_m: tuple[float, float] | None
    swept_fraction: float
    delta_theta_rad: float
    samples: int
    message: str = ""
