"""COMMAND_LONG and its COMMAND_ACK: the pure transaction, and the async `Commander`.

`CommandTransaction` is the MAVLink command protocol for one command, with
no I/O and no clock: the caller passes time `t` in, hands it every
COMMAND_ACK (`receive`), asks it at its `deadline` what to do (`poll`), and
sends what it returns. Its phases, as one transition table
(`COMMAND_TRANSITIONS`)::

    UNSENT --start--> AWAITING_ACK --ack IN_PROGRESS--> IN_PROGRESS
    AWAITING_ACK --deadline, attempts left--> AWAITING_ACK (resend, confirmation + 1)
    AWAITING_ACK / IN_PROGRESS --ack ACCEPTED--> ACCEPTED
    AWAITING_ACK / IN_PROGRESS --ack other result--> DENIED
    AWAITING_ACK --deadline, no attempts left--> TIMED_OUT
    IN_PROGRESS --no progress for in_progress_timeout_s--> TIMED_OUT

ACCEPTED, DENIED and TIMED_OUT are terminal: later acks are ignored (a
vehicle answering each of our retransmissions sends several). An ack
matches when it is for our command id, comes from the target, and is
addressed to us (or to nobody: MAVLink 1 acks have no target fields).

Examples
--------
>>> from companion.mavlink.codec import Codec
>>> tx = CommandTransaction(CommandRequest(400, (1.0,), 1, 1), own_system=1, own_component=191)
>>> tx.start(t=0.0).confirmation, tx.deadline
(0, 1.0)
>>> tx.poll(t=1.0).confirmation  # no ack in time: resend, confirmation + 1
1
>>> vehicle = Codec(system_id=1, component_id=1)
>>> frame = vehicle.encode(vehicle.mav.command_ack_encode(400, 0, 0, 0, 1, 191))
>>> [ack] = Codec().receive_data(frame)
>>> tx.receive(ack, t=1.2), tx.phase
(True, <CommandPhase.ACCEPTED: 'accepted'>)
>>> tx.receive(ack, t=1.3)  # a second ack for the same command is ignored
False
"""

from __future__ import annotations

import asyncio
import enum
import logging
from collections.abc import Callable
from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.errors import CommandDenied, CommandError, CommandTimeout
from companion.mavlink.codec import Message
from companion.mavlink.connection import MavLink

__all__ = [
    "COMMAND_TRANSITIONS",
    "CommandAck",
    "CommandPhase",
    "CommandRequest",
    "CommandTransaction",
    "Commander",
]

logger = logging.getLogger(__name__)


class CommandPhase(enum.Enum):
    """Where one command is in the MAVLink command protocol."""

    UNSENT = "unsent"
    AWAITING_ACK = "awaiting_ack"
    IN_PROGRESS = "in_progress"
    ACCEPTED = "accepted"
    DENIED = "denied"
    TIMED_OUT = "timed_out"


COMMAND_TRANSITIONS: dict[CommandPhase, frozenset[CommandPhase]] = {
    CommandPhase.UNSENT: frozenset({CommandPhase.AWAITING_ACK}),
    CommandPhase.AWAITING_ACK: frozenset(
        {
            CommandPhase.AWAITING_ACK,
            CommandPhase.IN_PROGRESS,
            CommandPhase.ACCEPTED,
            CommandPhase.DENIED,
            CommandPhase.TIMED_OUT,
        }
    ),
    CommandPhase.IN_PROGRESS: frozenset(
        {
            CommandPhase.IN_PROGRESS,
            CommandPhase.ACCEPTED,
            CommandPhase.DENIED,
            CommandPhase.TIMED_OUT,
        }
    ),
    CommandPhase.ACCEPTED: frozenset(),
    CommandPhase.DENIED: frozenset(),
    CommandPhase.TIMED_OUT: frozenset(),
}
"""Allowed phase changes; the transaction checks every change against this table."""


@dataclass(frozen=True)
class CommandRequest:
    """A COMMAND_LONG to send.

    Attributes
    ----------
    command
        MAV_CMD number.
    params
        param1..param7, in the command's units; missing ones are 0.
    target_system, target_component
        Who should execute it (the autopilot's ids).
    """

    command: int
    params: tuple[float, ...]
    target_system: int
    target_component: int

    def __post_init__(self) -> None:
        if len(self.params) > 7:
            raise ValueError(f"COMMAND_LONG has 7 params, got {len(self.params)}")

    @property
    def target_system_component(self) -> tuple[int, int]:
        """``(target_system, target_component)``."""
        return self.target_system, self.target_component

    def message(self, confirmation: int) -> Message:
        """The COMMAND_LONG message with `confirmation` (0 first, +1 per resend)."""
        p = tuple(float(x) for x in self.params) + (0.0,) * (7 - len(self.params))
        return mavlink.MAVLink_command_long_message(
            self.target_system, self.target_component, self.command, confirmation, *p
        )


@dataclass(frozen=True)
class CommandAck:
    """The final or latest answer to a command.

    Attributes
    ----------
    command
        MAV_CMD number.
    result
        MAV_RESULT number.
    progress
        Percent done 0..100 for IN_PROGRESS, else None (255 on the wire).
    result_param2
        The command-specific extra result.
    attempts
        How many times the command was sent by then.
    t
        When the ack was received [s, clock].
    """

    command: int
    result: int
    progress: int | None
    result_param2: int
    attempts: int
    t: float


class CommandTransaction:
    """One command through the MAVLink command protocol; pure (time passed in).

    Parameters
    ----------
    request
        The command.
    own_system, own_component
        Our ids: acks addressed to anyone else are ignored.
    ack_timeout_s
        Wait for an ack before resending [s].
    max_attempts
        Sends in all, >= 1.
    in_progress_timeout_s
        Longest silence allowed after an IN_PROGRESS ack [s].

    Attributes
    ----------
    phase
        The `CommandPhase`.
    attempts
        Sends so far.
    last_ack
        The latest matching `CommandAck`, or None.
    """

    def __init__(
        self,
        request: CommandRequest,
        *,
        own_system: int,
        own_component: int,
        ack_timeout_s: float = 1.0,
        max_attempts: int = 3,
        in_progress_timeout_s: float = 30.0,
    ) -> None:
        if max_attempts < 1:
            raise ValueError(f"max_attempts must be >= 1, got {max_attempts}")
        if not ack_timeout_s > 0 or not in_progress_timeout_s > 0:
            raise ValueError("timeouts must be > 0")
        self.request = request
        self.own_system = own_system
        self.own_component = own_component
        self.ack_timeout_s = ack_timeout_s
        self.max_attempts = max_attempts
        self.in_progress_timeout_s = in_progress_timeout_s
        self.phase = CommandPhase.UNSENT
        self.attempts = 0
        self.last_ack: CommandAck | None = None
        self._deadline = float("inf")

    def _move(self, phase: CommandPhase) -> None:
        if phase not in COMMAND_TRANSITIONS[self.phase]:
            raise RuntimeError(f"command transaction cannot go {self.phase.name} -> {phase.name}")
        self.phase = phase

    @property
    def done(self) -> bool:
        """Whether the phase is terminal."""
        return not COMMAND_TRANSITIONS[self.phase]

    @property
    def deadline(self) -> float:
        """When to call `poll` next [s]; infinite once done."""
        return self._deadline if not self.done else float("inf")

    def _send(self, t: float) -> Message:
        self._move(CommandPhase.AWAITING_ACK)
        self.attempts += 1
        self._deadline = t + self.ack_timeout_s
        return self.request.message(confirmation=self.attempts - 1)

    def start(self, t: float) -> Message:
        """First send at time `t` [s]; returns the COMMAND_LONG to transmit."""
        return self._send(t)

    def matches(self, msg: Message) -> bool:
        """Whether `msg` is an ack for this command, from the target, to us."""
        if msg.get_type() != "COMMAND_ACK" or msg.command != self.request.command:
            return False
        if self.request.target_system and msg.get_srcSystem() != self.request.target_system:
            return False
        if self.request.target_component and (
            msg.get_srcComponent() != self.request.target_component
        ):
            return False
        # Zero target fields: a MAVLink 1 ack, or an autopilot that does not fill them.
        return msg.target_system in (0, self.own_system) and msg.target_component in (
            0,
            self.own_component,
        )

    def receive(self, msg: Message, t: float) -> bool:
        """Hand over a received message at time `t` [s]; True if it was our ack and counted."""
        if self.done or self.phase is CommandPhase.UNSENT or not self.matches(msg):
            return False
        progress = None if msg.progress in (None, 255) else int(msg.progress)
        self.last_ack = CommandAck(
            self.request.command,
            int(msg.result),
            progress,
            int(msg.result_param2 or 0),
            self.attempts,
            t,
        )
        if msg.result == mavlink.MAV_RESULT_IN_PROGRESS:
            self._move(CommandPhase.IN_PROGRESS)
            self._deadline = t + self.in_progress_timeout_s
        elif msg.result == mavlink.MAV_RESULT_ACCEPTED:
            self._move(CommandPhase.ACCEPTED)
        else:
            self._move(CommandPhase.DENIED)
        return True

    def poll(self, t: float) -> Message | None:
        """Called at or after `deadline`: the COMMAND_LONG to resend, or None.

        Before the deadline, or once done, it does nothing and returns None.
        """
        if self.done or t < self._deadline:
            return None
        if self.phase is CommandPhase.AWAITING_ACK and self.attempts < self.max_attempts:
            return self._send(t)
        self._move(CommandPhase.TIMED_OUT)
        return None

    def error(self) -> CommandError | None:
        """The error to raise for a DENIED or TIMED_OUT command, else None."""
        if self.phase is CommandPhase.DENIED:
            assert self.last_ack is not None
            return CommandDenied(self.request.command, self.last_ack.result)
        if self.phase is CommandPhase.TIMED_OUT:
            return CommandTimeout(self.request.command, self.attempts)
        return None


class Commander:
    """Sends commands over a link and waits for their final ack.

    One command with a given id to a given target is in flight at a time (the
    MAVLink command protocol cannot tell two apart); different commands run
    concurrently.

    Parameters
    ----------
    link
        An open `MavLink`.
    ack_timeout_s, max_attempts, in_progress_timeout_s
        Defaults for `command_long`, see `CommandTransaction`; in clock time.
    """

    def __init__(
        self,
        link: MavLink,
        *,
        ack_timeout_s: float = 1.0,
        max_attempts: int = 3,
        in_progress_timeout_s: float = 30.0,
    ) -> None:
        self.link = link
        self.ack_timeout_s = ack_timeout_s
        self.max_attempts = max_attempts
        self.in_progress_timeout_s = in_progress_timeout_s
        self._locks: dict[tuple[int, int, int], asyncio.Lock] = {}

    async def command_long(
        self,
        target: tuple[int, int],
        command: int,
        *params: float,
        progress: Callable[[CommandAck], None] | None = None,
        ack_timeout_s: float | None = None,
        max_attempts: int | None = None,
        in_progress_timeout_s: float | None = None,
    ) -> CommandAck:
        """Send COMMAND_LONG `command` to `target` and wait for its final ack.

        Parameters
        ----------
        target
            ``(system_id, component_id)`` of the executor (the autopilot).
        command
            MAV_CMD number.
        *params
            param1..param7 (fewer are padded with 0).
        progress
            Called with each IN_PROGRESS ack.
        ack_timeout_s, max_attempts, in_progress_timeout_s
            Override the commander's defaults for this command.

        Returns
        -------
        CommandAck
            The ACCEPTED ack.

        Raises
        ------
        CommandDenied
            The vehicle answered with any result but ACCEPTED/IN_PROGRESS.
        CommandTimeout
            No final answer after every attempt.
        LinkClosed, LinkLost
            The link ended first.
        """
        tx = CommandTransaction(
            CommandRequest(command, tuple(params), *target),
            own_system=self.link.system_id,
            own_component=self.link.component_id,
            ack_timeout_s=self.ack_timeout_s if ack_timeout_s is None else ack_timeout_s,
            max_attempts=self.max_attempts if max_attempts is None else max_attempts,
            in_progress_timeout_s=(
                self.in_progress_timeout_s
                if in_progress_timeout_s is None
                else in_progress_timeout_s
            ),
        )
        clock = self.link.clock
        lock = self._locks.setdefault((*target, command), asyncio.Lock())
        async with lock:
            with self.link.subscribe("COMMAND_ACK", system_id=target[0] or None) as acks:
                self.link.send(tx.start(clock.now()))
                while not tx.done:
                    try:
                        async with clock.timeout(max(tx.deadline - clock.now(), 0.0)):
                            msg = await acks.get()
                    except TimeoutError:
                        resend = tx.poll(clock.now())
                        if resend is not None:
                            logger.info(
                                "resending %s (attempt %d)", tx.request.command, tx.attempts
                            )
                            self.link.send(resend)
                        continue
                    counted = tx.receive(msg, clock.now())
                    if counted and tx.phase is CommandPhase.IN_PROGRESS and progress is not None:
                        assert tx.last_ack is not None
                        progress(tx.last_ack)
        error = tx.error()
        if error is not None:
            raise error
        assert tx.last_ack is not None
        return tx.last_ack
