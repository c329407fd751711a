"""The autopilot at the other end of the link: its state, and commands to it.

`Vehicle` is what the mission runner holds. It ties together discovery
(`Vehicle.connect`), the pure `VehicleStateTracker` fed by one subscription,
and the `Commander`::

    async with MavLink.from_url(url, clock=clock) as link:
        async with await Vehicle.connect(link, timeout_s=30) as vehicle:
            await vehicle.request_telemetry()
            await vehicle.wait_until(lambda s: s.is_armable and s.home, what="armable",
                                     timeout_s=120)
            await vehicle.set_mode("GUIDED")
            await vehicle.arm()
            link.send(global_position_target(..., target=vehicle.target,
                                             time_boot_ms=link.time_boot_ms))

Like `MavLink`, its lifetime is an async context manager (UNOPENED ->
OPENED -> CLOSED, no reuse); its one task, which applies the autopilot's
messages to the tracker, runs in an ``asyncio.TaskGroup``.
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import Callable, Mapping
from types import TracebackType

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.errors import CommandError, LinkClosed, LinkLost, StateTimeout
from companion.mavlink.autopilot import Autopilot, AutopilotInfo, decode_mode, encode_mode
from companion.mavlink.codec import Message
from companion.mavlink.command import CommandAck, Commander
from companion.mavlink.connection import LinkState, MavLink
from companion.mavlink.discovery import discover_autopilot, request_telemetry
from companion.mavlink.fanout import Subscription
from companion.mavlink.state import GlobalPosition, LocalPosition, VehicleState, VehicleStateTracker

__all__ = ["Vehicle"]

logger = logging.getLogger(__name__)

_STATE_QUEUE = 4096  # messages; the tracker is fast, so this only absorbs bursts
_FORCE_ARM_MAGIC = 21196.0  # MAV_CMD_COMPONENT_ARM_DISARM param2: skip pre-arm checks


class Vehicle:
    """The autopilot found on a link.

    Parameters
    ----------
    link
        An open `MavLink`.
    autopilot
        Who the autopilot is (from `discover_autopilot`).
    commander
        Sends its commands; a default `Commander` on `link` if None.

    Attributes
    ----------
    link, autopilot, commander
        As given.
    tracker
        The `VehicleStateTracker`, for its histories and counters.
    failure
        The `LinkLost` that stopped the state updates, or None.
    """

    def __init__(
        self, link: MavLink, autopilot: AutopilotInfo, *, commander: Commander | None = None
    ) -> None:
        self.link = link
        self.autopilot = autopilot
        self.commander = commander or Commander(link)
        self.tracker = VehicleStateTracker(autopilot)
        self.failure: LinkLost | None = None
        self._lifetime = LinkState.UNOPENED
        self._changed = asyncio.Event()
        self._task_group: asyncio.TaskGroup | None = None
        self._task: asyncio.Task[None] | None = None
        self._unlisten: Callable[[], None] = lambda: None

    @classmethod
    async def connect(
        cls, link: MavLink, *, timeout_s: float, system_id: int | None = None
    ) -> Vehicle:
        """Discover the autopilot on `link` and make its `Vehicle` (not yet entered).

        Raises
        ------
        AutopilotNotFound
            If no autopilot heartbeat arrives within `timeout_s` [s, clock].
        """
        return cls(link, await discover_autopilot(link, timeout_s=timeout_s, system_id=system_id))

    @property
    def target(self) -> tuple[int, int]:
        """The autopilot's ``(system_id, component_id)``."""
        return self.autopilot.target

    @property
    def state(self) -> VehicleState:
        """The latest `VehicleState` snapshot."""
        return self.tracker.state

    def position_at(self, time_boot_ms: int) -> LocalPosition | None:
        """Local NED position at autopilot time `time_boot_ms` [ms]; None if not known."""
        return self.tracker.position_at(time_boot_ms)

    def global_position_at(self, time_boot_ms: int) -> GlobalPosition | None:
        """Global position at autopilot time `time_boot_ms` [ms]; None if not known."""
        return self.tracker.global_position_at(time_boot_ms)

    async def __aenter__(self) -> Vehicle:
        if self._lifetime is not LinkState.UNOPENED:
            raise LinkClosed("a Vehicle cannot be entered twice")
        # the state follows each message as the link takes it in; the subscription
        # (heartbeats only) is there to hear the link end
        subscription = self.link.subscribe(
            "HEARTBEAT",
            system_id=self.autopilot.system_id,
            component_id=self.autopilot.component_id,
            maxlen=_STATE_QUEUE,
        )
        known = [
            received
            for kind in ("HEARTBEAT", "SYS_STATUS", "EXTENDED_SYS_STATE", "HOME_POSITION")
            if (
                received := self.link.latest(
                    kind,
                    system_id=self.autopilot.system_id,
                    component_id=self.autopilot.component_id,
                )
            )
        ]
        for msg, t in sorted(known, key=lambda r: r[1]):
            self.tracker.apply(msg, t)
        self._unlisten = self.link.listen(
            self._apply,
            system_id=self.autopilot.system_id,
            component_id=self.autopilot.component_id,
        )
        self._task_group = asyncio.TaskGroup()
        await self._task_group.__aenter__()
        self._lifetime = LinkState.OPENED
        self._task = self._task_group.create_task(self._follow(subscription), name="vehicle-state")
        return self

    async def __aexit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if self._lifetime is not LinkState.OPENED:
            return
        self._lifetime = LinkState.CLOSED
        self._unlisten()
        assert self._task is not None and self._task_group is not None
        self._task.cancel()
        await self._task_group.__aexit__(exc_type, exc, tb)
        self._signal()

    async def _follow(self, subscription: Subscription) -> None:
        with subscription:
            try:
                async for _ in subscription:
                    pass
            except LinkLost as exc:
                self.failure = exc
        self._signal()

    def _apply(self, msg: Message, t: float) -> None:
        before = self.tracker.state
        if self.tracker.apply(msg, t) is not before:
            self._signal()

    def _signal(self) -> None:
        changed, self._changed = self._changed, asyncio.Event()
        changed.set()

    async def next_state(self) -> VehicleState:
        """Wait for the next change of the state and return it.

        Raises
        ------
        LinkClosed, LinkLost
            If updates have stopped.
        """
        if self.failure is not None:
            raise LinkLost(str(self.failure))
        if self._lifetime is not LinkState.OPENED:
            raise LinkClosed(f"vehicle is {self._lifetime.value}")
        await self._changed.wait()
        return self.state

    async def wait_until(
        self, condition: Callable[[VehicleState], object], *, what: str, timeout_s: float
    ) -> VehicleState:
        """Wait until ``condition(state)`` is true; return that state.

        Parameters
        ----------
        condition
            Test on a `VehicleState`.
        what
            What is awaited, for the error message (``"armable"``).
        timeout_s
            How long to wait [s, clock].

        Raises
        ------
        StateTimeout
            If the condition is not met in time.
        LinkClosed, LinkLost
            If updates stop first.
        """
        try:
            async with self.link.clock.timeout(timeout_s):
                state = self.state
                while not condition(state):
                    state = await self.next_state()
                return state
        except TimeoutError:
            raise StateTimeout(what, timeout_s) from None

    async def command(
        self, command: int, *params: float, progress: Callable[[CommandAck], None] | None = None
    ) -> CommandAck:
        """Send a COMMAND_LONG to the autopilot; see `Commander.command_long`.

        Raises
        ------
        CommandDenied, CommandTimeout
        """
        return await self.commander.command_long(self.target, command, *params, progress=progress)

    def mode_name(self, name: str) -> str:
        """The name the heartbeat will report for mode `name` (``HOLD`` -> ``AUTO.LOITER``)."""
        _, main, sub = encode_mode(self.autopilot.autopilot, name)
        if self.autopilot.autopilot is Autopilot.PX4:
            return decode_mode(Autopilot.PX4, (main << 16) | (sub << 24))
        return decode_mode(self.autopilot.autopilot, main)

    async def set_mode(self, name: str, *, confirm_timeout_s: float | None = 5.0) -> VehicleState:
        """Switch flight mode with MAV_CMD_DO_SET_MODE and wait for the heartbeat to show it.

        Parameters
        ----------
        name
            A mode name of the autopilot (``"OFFBOARD"``, ``"HOLD"``, ``"GUIDED"``...).
        confirm_timeout_s
            How long to wait for a HEARTBEAT in the new mode after the ack
            [s, clock]; None does not wait.

        Raises
        ------
        UnsupportedMode
            The autopilot has no such mode (nothing is sent).
        CommandDenied, CommandTimeout
            The command failed.
        StateTimeout
            Accepted, but no heartbeat showed the mode in time.
        """
        wanted = self.mode_name(name)
        params = encode_mode(self.autopilot.autopilot, name)
        await self.command(mavlink.MAV_CMD_DO_SET_MODE, *(float(p) for p in params))
        if confirm_timeout_s is None:
            return self.state
        return await self.wait_until(
            lambda s: s.mode == wanted, what=f"mode {wanted}", timeout_s=confirm_timeout_s
        )

    async def arm(self, *, force: bool = False) -> CommandAck:
        """MAV_CMD_COMPONENT_ARM_DISARM(1); `force` skips the pre-arm checks (bench only)."""
        return await self.command(
            mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1.0, _FORCE_ARM_MAGIC if force else 0.0
        )

    async def disarm(self, *, force: bool = False) -> CommandAck:
        """MAV_CMD_COMPONENT_ARM_DISARM(0); `force` disarms even in the air (kills motors)."""
        return await self.command(
            mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0.0, _FORCE_ARM_MAGIC if force else 0.0
        )

    async def read_param(
        self, name: str, *, timeout_s: float = 1.0, attempts: int = 3
    ) -> float | None:
        """The autopilot's parameter ``name`` (PARAM_REQUEST_READ), or None if it never says.

        Each attempt waits ``timeout_s`` [s, clock] for the PARAM_VALUE of that
        name from the autopilot; a lost request or answer is asked again.
        """
        system_id, component_id = self.target
        wanted = name.encode()
        with self.link.subscribe(
            "PARAM_VALUE", system_id=system_id, component_id=component_id
        ) as replies:
            for _ in range(attempts):
                self.link.send(
                    mavlink.MAVLink_param_request_read_message(system_id, component_id, wanted, -1)
                )
                try:
                    async with self.link.clock.timeout(timeout_s):
                        while True:
                            msg = await replies.get()
                            param_id = msg.param_id
                            if isinstance(param_id, bytes):
                                param_id = param_id.decode(errors="replace")
                            if param_id.rstrip("\x00") == name:
                                return float(msg.param_value)
                except TimeoutError:
                    continue
        return None

    async def speed_limit_m_s(self) -> tuple[float | None, str]:
        """The autopilot's horizontal speed limit [m/s] and the parameter it is read from.

        PX4 ``MPC_XY_VEL_MAX`` [m/s]; ArduPilot ``WPNAV_SPEED`` [cm/s] (its
        GUIDED mode's position targets are flown at it).
        """
        if self.autopilot.autopilot is Autopilot.PX4:
            return await self.read_param("MPC_XY_VEL_MAX"), "MPC_XY_VEL_MAX"
        cm_s = await self.read_param("WPNAV_SPEED")
        return (None if cm_s is None else cm_s / 100.0), "WPNAV_SPEED"

    async def request_telemetry(
        self, rates_hz: Mapping[str, float] | None = None
    ) -> dict[str, CommandAck | CommandError]:
        """Ask for the telemetry the state needs; see `discovery.request_telemetry`."""
        return await request_telemetry(self.commander, self.autopilot, rates_hz)
