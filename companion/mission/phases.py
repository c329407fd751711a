"""The mission's phases and the one table of transitions between them.

Like h11's state table, every allowed move is listed here and nowhere else;
the runner asks :class:`PhaseMachine` to move and an illegal move is a bug
that raises, never a silent jump. ``docs/architecture.md`` draws this table.

>>> machine = PhaseMachine()
>>> machine.advance(MissionPhase.PREFLIGHT)
>>> machine.phase.value
'preflight'
>>> machine.advance(MissionPhase.DONE)
Traceback (most recent call last):
...
companion.mission.phases.PhaseError: preflight -> done is not a mission transition
"""

from __future__ import annotations

import enum

__all__ = ["TRANSITIONS", "MissionPhase", "PhaseError", "PhaseMachine", "transition_table"]


class MissionPhase(enum.Enum):
    """What the mission does next."""

    CONNECT = "connect"  # find the autopilot, ask for telemetry
    PREFLIGHT = "preflight"  # wait until armable, home set
    ARM = "arm"  # arm (retrying), or wait for the pilot's hand-over
    TAKEOFF = "takeoff"  # climb to the mission altitude
    TRANSIT = "transit"  # fly to the start x0
    ACQUIRE = "acquire"  # read beta, find O_ref / the boundary
    TRACK = "track"  # follow the tracker's targets
    ESTIMATE = "estimate"  # fit the boundary, write the outputs
    RETURN = "return"  # RTL or land, as the mission says
    DONE = "done"  # landed (terminal)
    ABORTED = "aborted"  # a failsafe ended the mission (terminal)

    @property
    def terminal(self) -> bool:
        return self in (MissionPhase.DONE, MissionPhase.ABORTED)


P = MissionPhase
TRANSITIONS: dict[MissionPhase, frozenset[MissionPhase]] = {
    P.CONNECT: frozenset({P.PREFLIGHT}),
    P.PREFLIGHT: frozenset({P.ARM}),
    P.ARM: frozenset({P.TAKEOFF, P.TRANSIT}),  # TRANSIT: the pilot took off (manual)
    P.TAKEOFF: frozenset({P.TRANSIT}),
    P.TRANSIT: frozenset({P.ACQUIRE}),
    P.ACQUIRE: frozenset({P.TRACK, P.ESTIMATE}),  # ESTIMATE: no region, or a budget
    P.TRACK: frozenset({P.ESTIMATE}),
    P.ESTIMATE: frozenset({P.RETURN}),
    P.RETURN: frozenset({P.DONE}),
    P.DONE: frozenset(),
    P.ABORTED: frozenset(),
}
"""Allowed moves. Every non-terminal phase may also move to ABORTED."""


class PhaseError(RuntimeError):
    """A transition the table does not allow: a bug in the runner."""


class PhaseMachine:
    """The current phase, moved only along :data:`TRANSITIONS`."""

    def __init__(self) -> None:
        self.phase = MissionPhase.CONNECT
        self.history: list[MissionPhase] = [self.phase]

    def advance(self, to: MissionPhase) -> None:
        """Move to ``to``; raise :class:`PhaseError` if the table forbids it."""
        allowed = TRANSITIONS[self.phase]
        if to is MissionPhase.ABORTED and not self.phase.terminal:
            allowed = allowed | {MissionPhase.ABORTED}
        if to not in allowed:
            raise PhaseError(f"{self.phase.value} -> {to.value} is not a mission transition")
        self.phase = to
        self.history.append(to)


def transition_table() -> str:
    """:data:`TRANSITIONS` as a Markdown table (docs/architecture.md holds this text)."""
    lines = ["| phase | may move to |", "|---|---|"]
    for phase, targets in TRANSITIONS.items():
        moves = [t.value for t in MissionPhase if t in targets]
        if not phase.terminal:
            moves.append(MissionPhase.ABORTED.value)
        lines.append(f"| {phase.value} | {', '.join(moves) or '(terminal)'} |")
    return "\n".join(lines)
