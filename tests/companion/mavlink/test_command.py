"""COMMAND_LONG/COMMAND_ACK: the pure transaction, then the Commander over a memory link."""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from contextlib import AbstractAsyncContextManager
from typing import Any

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.errors import CommandDenied, CommandError, CommandTimeout
from companion.mavlink.clock import FakeClock
from companion.mavlink.codec import Message
from companion.mavlink.command import (
    COMMAND_TRANSITIONS,
    CommandAck,
    Commander,
    CommandPhase,
    CommandRequest,
    CommandTransaction,
)
from companion.mavlink.connection import MavLink

Wired = Callable[..., AbstractAsyncContextManager[tuple[MavLink, MavLink]]]
ARM = mavlink.MAV_CMD_COMPONENT_ARM_DISARM
SET_MODE = mavlink.MAV_CMD_DO_SET_MODE
ACCEPTED = mavlink.MAV_RESULT_ACCEPTED
IN_PROGRESS = mavlink.MAV_RESULT_IN_PROGRESS
REJECTED = mavlink.MAV_RESULT_TEMPORARILY_REJECTED


def arm_tx(**kwargs: Any) -> CommandTransaction:
    return CommandTransaction(
        CommandRequest(ARM, (1.0,), 1, 1), own_system=1, own_component=191, **kwargs
    )


def ack(
    source: Any,
    command: int = ARM,
    result: int = ACCEPTED,
    *,
    progress: int = 0,
    target: tuple[int, int] = (1, 191),
) -> Message:
    return source(source.mav.command_ack_encode(command, result, progress, 0, *target))


# -- the pure transaction ---------------------------------------------------------


def test_first_send_then_resends_with_confirmation_incremented() -> None:
    tx = arm_tx(ack_timeout_s=0.5, max_attempts=3)
    first = tx.start(t=10.0)
    assert (first.command, first.confirmation, first.param1) == (ARM, 0, 1.0)
    assert (first.target_system, first.target_component) == (1, 1)
    assert tx.poll(t=10.4) is None  # before the deadline: nothing
    assert tx.poll(t=10.5).confirmation == 1
    assert tx.poll(t=11.0).confirmation == 2
    assert tx.poll(t=11.5) is None
    assert tx.phase is CommandPhase.TIMED_OUT
    err = tx.error()
    assert isinstance(err, CommandTimeout)
    assert err.attempts == 3 and err.command == ARM


def test_accepted_ack_completes(autopilot_source: Any) -> None:
    tx = arm_tx()
    tx.start(t=0.0)
    assert tx.receive(ack(autopilot_source), t=0.2)
    assert tx.phase is CommandPhase.ACCEPTED and tx.done
    assert tx.last_ack == CommandAck(ARM, ACCEPTED, 0, 0, 1, 0.2)
    assert tx.error() is None
    assert tx.poll(t=100.0) is None and tx.phase is CommandPhase.ACCEPTED


def test_in_progress_stops_resending_then_accepted(autopilot_source: Any) -> None:
    tx = arm_tx(ack_timeout_s=1.0, in_progress_timeout_s=5.0)
    tx.start(t=0.0)
    assert tx.receive(ack(autopilot_source, result=IN_PROGRESS, progress=40), t=0.5)
    assert tx.phase is CommandPhase.IN_PROGRESS
    assert tx.last_ack is not None and tx.last_ack.progress == 40
    assert tx.deadline == 5.5
    assert tx.poll(t=2.0) is None  # no resend while in progress
    assert tx.attempts == 1
    assert tx.receive(ack(autopilot_source, result=IN_PROGRESS, progress=255), t=3.0)
    assert tx.last_ack is not None and tx.last_ack.progress is None  # 255: unknown
    assert tx.receive(ack(autopilot_source), t=4.0)
    assert tx.phase is CommandPhase.ACCEPTED


def test_in_progress_then_silence_times_out(autopilot_source: Any) -> None:
    tx = arm_tx(in_progress_timeout_s=5.0)
    tx.start(t=0.0)
    tx.receive(ack(autopilot_source, result=IN_PROGRESS, progress=10), t=0.5)
    tx.poll(t=5.5)
    assert tx.phase is CommandPhase.TIMED_OUT


def test_denied_is_a_typed_error_with_public_attributes(autopilot_source: Any) -> None:
    tx = arm_tx()
    tx.start(t=0.0)
    assert tx.receive(ack(autopilot_source, result=REJECTED), t=0.1)
    assert tx.phase is CommandPhase.DENIED
    err = tx.error()
    assert isinstance(err, CommandDenied)
    assert (err.command, err.result) == (ARM, REJECTED)
    assert str(err) == "MAV_CMD_COMPONENT_ARM_DISARM denied: MAV_RESULT_TEMPORARILY_REJECTED"
    assert err.result_name == "MAV_RESULT_TEMPORARILY_REJECTED"
    assert err.command_name == "MAV_CMD_COMPONENT_ARM_DISARM"


def test_acks_not_for_this_transaction_are_ignored(autopilot_source: Any, make_source: Any) -> None:
    tx = arm_tx()
    assert not tx.receive(ack(autopilot_source), t=0.0)  # not sent yet
    tx.start(t=0.0)
    others = [
        ack(autopilot_source, command=SET_MODE),  # another command
        ack(autopilot_source, target=(255, 190)),  # addressed to the ground station
        ack(autopilot_source, target=(1, 100)),  # to another component of ours
        ack(make_source(2, 1)),  # from another vehicle
        ack(make_source(1, 154)),  # from another component (a gimbal)
        autopilot_source(autopilot_source.mav.ping_encode(0, 0, 0, 0)),
    ]
    for msg in others:
        assert not tx.receive(msg, t=0.1)
    assert tx.phase is CommandPhase.AWAITING_ACK
    assert tx.receive(ack(autopilot_source, target=(0, 0)), t=0.2)  # unaddressed: MAVLink 1
    # a duplicated ack (the vehicle answers each retransmission) changes nothing
    assert not tx.receive(ack(autopilot_source, result=REJECTED), t=0.3)
    assert tx.phase is CommandPhase.ACCEPTED


def test_broadcast_target_accepts_any_component_of_the_system(make_source: Any) -> None:
    tx = CommandTransaction(CommandRequest(ARM, (), 1, 0), own_system=1, own_component=191)
    tx.start(0.0)
    assert tx.receive(ack(make_source(1, 5)), t=0.1)


def test_transition_table_guards_every_change() -> None:
    tx = arm_tx()
    with pytest.raises(RuntimeError, match="UNSENT -> TIMED_OUT"):
        tx._move(CommandPhase.TIMED_OUT)
    for terminal in (CommandPhase.ACCEPTED, CommandPhase.DENIED, CommandPhase.TIMED_OUT):
        assert COMMAND_TRANSITIONS[terminal] == frozenset()
    assert set(COMMAND_TRANSITIONS) == set(CommandPhase)


@pytest.mark.parametrize(
    "kwargs", [{"max_attempts": 0}, {"ack_timeout_s": 0.0}, {"in_progress_timeout_s": -1.0}]
)
def test_bad_settings_are_refused(kwargs: dict[str, float]) -> None:
    with pytest.raises(ValueError):
        arm_tx(**kwargs)


def test_more_than_seven_params_are_refused() -> None:
    with pytest.raises(ValueError, match="7 params"):
        CommandRequest(ARM, (0.0,) * 8, 1, 1)


# -- the async Commander against a scripted vehicle ---------------------------------

Script = Callable[[Message], list[tuple[int, int]]]


async def respond(vehicle: MavLink, script: Script, seen: list[Message]) -> None:
    """Answer each COMMAND_LONG with the (result, progress) acks the script returns."""
    with vehicle.subscribe("COMMAND_LONG") as commands:
        async for cmd in commands:
            seen.append(cmd)
            for result, progress in script(cmd):
                vehicle.send(
                    vehicle.codec.mav.command_ack_encode(
                        cmd.command,
                        result,
                        progress,
                        0,
                        cmd.get_srcSystem(),
                        cmd.get_srcComponent(),
                    )
                )


async def run_command(
    wired: Wired, clock: FakeClock, script: Script, *, advance_s: float = 0.0, **kwargs: Any
) -> tuple[CommandAck | CommandError, list[Message], list[CommandAck]]:
    seen: list[Message] = []
    progress: list[CommandAck] = []
    async with wired(heartbeat_rate_hz=0) as (companion, vehicle):
        responder = asyncio.create_task(respond(vehicle, script, seen))
        await clock.settle()
        commander = Commander(companion, ack_timeout_s=1.0, max_attempts=3)
        task = asyncio.create_task(
            commander.command_long((1, 1), ARM, 1.0, progress=progress.append, **kwargs)
        )
        await clock.advance(advance_s)
        try:
            outcome: CommandAck | CommandError = await task
        except CommandError as exc:
            outcome = exc
        responder.cancel()
    return outcome, seen, progress


async def test_commander_accepted(wired: Wired, clock: FakeClock) -> None:
    outcome, seen, _ = await run_command(wired, clock, lambda cmd: [(ACCEPTED, 0)])
    assert isinstance(outcome, CommandAck) and outcome.result == ACCEPTED
    assert [(c.command, c.confirmation, c.param1) for c in seen] == [(ARM, 0, 1.0)]


async def test_commander_retransmits_with_confirmation_incremented(
    wired: Wired, clock: FakeClock
) -> None:
    def third_time_lucky(cmd: Message) -> list[tuple[int, int]]:
        return [(ACCEPTED, 0)] if cmd.confirmation == 2 else []

    outcome, seen, _ = await run_command(wired, clock, third_time_lucky, advance_s=2.5)
    assert isinstance(outcome, CommandAck) and outcome.attempts == 3
    assert [c.confirmation for c in seen] == [0, 1, 2]
    assert clock.now() == 2.5


async def test_commander_in_progress_reports_progress(wired: Wired, clock: FakeClock) -> None:
    def slow(cmd: Message) -> list[tuple[int, int]]:
        return [(IN_PROGRESS, 10), (IN_PROGRESS, 60), (ACCEPTED, 0)]

    outcome, seen, progress = await run_command(wired, clock, slow)
    assert isinstance(outcome, CommandAck) and outcome.result == ACCEPTED
    assert [p.progress for p in progress] == [10, 60]
    assert len(seen) == 1


async def test_commander_denied_raises_command_denied(wired: Wired, clock: FakeClock) -> None:
    outcome, _, _ = await run_command(wired, clock, lambda cmd: [(REJECTED, 0)])
    assert isinstance(outcome, CommandDenied)
    assert outcome.command == ARM and outcome.result == REJECTED


async def test_commander_times_out_after_every_attempt(wired: Wired, clock: FakeClock) -> None:
    outcome, seen, _ = await run_command(wired, clock, lambda cmd: [], advance_s=3.0)
    assert isinstance(outcome, CommandTimeout)
    assert outcome.attempts == 3
    assert [c.confirmation for c in seen] == [0, 1, 2]


async def test_commander_ignores_acks_for_other_commands(wired: Wired, clock: FakeClock) -> None:
    def confusing(cmd: Message) -> list[tuple[int, int]]:
        return [] if cmd.confirmation == 0 else [(ACCEPTED, 0)]

    seen: list[Message] = []
    async with wired(heartbeat_rate_hz=0) as (companion, vehicle):
        responder = asyncio.create_task(respond(vehicle, confusing, seen))
        await clock.settle()
        task = asyncio.create_task(Commander(companion).command_long((1, 1), ARM, 1.0))
        await clock.settle()
        mav = vehicle.codec.mav
        vehicle.send(mav.command_ack_encode(SET_MODE, ACCEPTED, 0, 0, 1, 191))
        vehicle.send(mav.command_ack_encode(ARM, REJECTED, 0, 0, 255, 190))
        await clock.settle()
        assert not task.done()
        await clock.advance(1.0)
        outcome = await task
        responder.cancel()
    assert outcome.result == ACCEPTED and outcome.attempts == 2
