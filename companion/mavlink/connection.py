"""The MAVLink link: one transport, one reader that fans out, our own heartbeat.

`MavLink` is the thin asyncio shell around the pure `Codec`. Its lifetime is
an async context manager with a state enum, like httpx's ``ClientState``::

    UNOPENED --__aenter__--> OPENED --__aexit__--> CLOSED   (no reuse)

While open, two long-lived tasks run in one ``asyncio.TaskGroup``:

- the reader: ``transport.recv()`` -> ``codec.receive_data()`` -> every
  matching `Subscription` (bounded, drop-oldest) and the latest-message
  snapshot;
- the heartbeat: HEARTBEAT (MAV_TYPE_ONBOARD_CONTROLLER, MAV_AUTOPILOT_INVALID)
  at `heartbeat_rate_hz` in clock time.

If the transport fails, the reader ends every subscription with `LinkLost`
(and `MavLink.failure` says why) rather than tearing down the caller's task.

On a ``udpin`` transport, which anyone who reaches its port can send to, the
reader takes and answers one peer: it judges each datagram's sender with the
transport's `~companion.mavlink.peer.PeerPin` before anything of it is
dispatched (the autopilot's first valid heartbeat pins it).
"""

from __future__ import annotations

import asyncio
import enum
import logging
from collections import Counter
from collections.abc import Awaitable, Callable
from types import TracebackType

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.errors import LinkClosed, LinkError, LinkLost
from companion.mavlink.clock import AutopilotClock, Clock, ScaledClock
from companion.mavlink.codec import DEFAULT_COMPONENT_ID, DEFAULT_SYSTEM_ID, Codec, Message
from companion.mavlink.fanout import DEFAULT_QUEUE_SIZE, MessageFilter, Subscription
from companion.mavlink.peer import PeerPin, is_autopilot_heartbeat
from companion.mavlink.signing import LinkSigning
from companion.mavlink.signing_store import TimestampStore
from companion.mavlink.transport import Transport, open_transport
from companion.mavlink.udp import UdpInTransport
from companion.mavlink.url import LinkUrl

__all__ = ["LinkState", "MavLink", "Received"]

logger = logging.getLogger(__name__)

Received = tuple[Message, float]
"""A message and the clock time it arrived [s]."""


class LinkState(enum.Enum):
    """Where a `MavLink` is in its one-way life."""

    UNOPENED = "unopened"
    OPENED = "opened"
    CLOSED = "closed"


class MavLink:
    """One MAVLink 2 link over one transport.

    Parameters
    ----------
    transport
        A `Transport`, e.g. from `open_transport` or `memory_pair`.
    system_id
        Our system id; an onboard computer shares the vehicle's (default 1).
    component_id
        Our component id (default 191, MAV_COMP_ID_ONBOARD_COMPUTER).
    clock
        Time source for the heartbeat rate and arrival times; real time by
        default. Use ``ScaledClock(N)`` for a simulator at N x real time.
    heartbeat_rate_hz
        Our HEARTBEAT rate [Hz, clock time]; 0 sends none.
    signing
        MAVLink 2 signing of everything sent and checked on everything
        received (`LinkSigning`); None: none.
    peer
        On a ``udpin`` transport, the HEARTBEAT that pins the one peer taken
        and answered (default: an autopilot's; `companion.mavlink.peer`).
    signing_store
        Where the signing timestamp is kept across restarts (saved with each
        heartbeat, at most once a wall second, and when the link closes).

    Attributes
    ----------
    codec
        The `Codec`; ``codec.mav`` builds messages, ``codec.stats`` counts.
    transport
        The transport.
    clock
        The clock.
    failure
        The `LinkLost` that ended the reader, or None.
    sources
        Messages received from each ``(system_id, component_id)`` (ours excluded).

    Examples
    --------
    ::

        async with MavLink.from_url("udpin:10.41.1.2:14540") as link:
            with link.subscribe("HEARTBEAT") as heartbeats:
                msg = await heartbeats.get()
    """

    def __init__(
        self,
        transport: Transport,
        *,
        system_id: int = DEFAULT_SYSTEM_ID,
        component_id: int = DEFAULT_COMPONENT_ID,
        clock: Clock | None = None,
        heartbeat_rate_hz: float = 1.0,
        signing: LinkSigning | None = None,
        peer: Callable[[Message], bool] = is_autopilot_heartbeat,
        signing_store: TimestampStore | None = None,
    ) -> None:
        if heartbeat_rate_hz < 0:
            raise ValueError(f"heartbeat_rate_hz must be >= 0, got {heartbeat_rate_hz}")
        self.transport = transport
        self.codec = Codec(system_id, component_id, signing=signing)
        self.signing_store = signing_store if signing is not None else None
        self.pin: PeerPin | None = None
        if isinstance(transport, UdpInTransport):
            self.pin = PeerPin(
                signed=signing is not None, is_peer=peer, where=transport.description
            )
            transport.pin = self.pin
        self.clock: Clock = clock or ScaledClock()
        self._observe = self.clock.observe if isinstance(self.clock, AutopilotClock) else None
        self.heartbeat_rate_hz = heartbeat_rate_hz
        self.failure: LinkLost | None = None
        self.sources: Counter[tuple[int, int]] = Counter()
        self._state = LinkState.UNOPENED
        self._subscriptions: list[Subscription] = []
        self._latest: dict[tuple[str, int, int], Received] = {}
        self._task_group: asyncio.TaskGroup | None = None
        self._tasks: list[asyncio.Task[None]] = []
        # lockstep (`companion.mavlink.lockstep`): awaited before a message of a later
        # autopilot time is taken in, so that each time is handled before the next
        self.gate: Callable[[], Awaitable[None]] | None = None
        self._listeners: list[tuple[MessageFilter, Callable[[Message, float], None]]] = []
        self._step: list[Message] = []  # lockstep: the messages of the latest time, held ...
        self._step_s: float | None = None  # ... and that time [s, the autopilot's boot time]

    @classmethod
    def from_url(
        cls,
        url: str | LinkUrl,
        *,
        system_id: int = DEFAULT_SYSTEM_ID,
        component_id: int = DEFAULT_COMPONENT_ID,
        clock: Clock | None = None,
        heartbeat_rate_hz: float = 1.0,
        signing: LinkSigning | None = None,
        peer: Callable[[Message], bool] = is_autopilot_heartbeat,
        signing_store: TimestampStore | None = None,
    ) -> MavLink:
        """A link over the transport `url` names (see `companion.mavlink.url`).

        Raises
        ------
        LinkUrlError
            If `url` does not parse; nothing is opened until ``__aenter__``.
        """
        return cls(
            open_transport(url, clock=clock),
            system_id=system_id,
            component_id=component_id,
            clock=clock,
            heartbeat_rate_hz=heartbeat_rate_hz,
            signing=signing,
            peer=peer,
            signing_store=signing_store,
        )

    @property
    def state(self) -> LinkState:
        """`LinkState` of this link."""
        return self._state

    @property
    def system_id(self) -> int:
        """Our system id."""
        return self.codec.system_id

    @property
    def component_id(self) -> int:
        """Our component id."""
        return self.codec.component_id

    @property
    def time_boot_ms(self) -> int:
        """The ``time_boot_ms`` of messages we send [ms] (wraps at 2**32).

        On an `AutopilotClock` that has heard the autopilot, the autopilot's
        own boot time: a setpoint says when on the vehicle's clock it was
        sent. Otherwise our clock's time.
        """
        if isinstance(self.clock, AutopilotClock):
            ms = self.clock.autopilot_ms()
            if ms is not None:
                return ms & 0xFFFFFFFF
        return int(self.clock.now() * 1000.0) & 0xFFFFFFFF

    async def __aenter__(self) -> MavLink:
        if self._state is not LinkState.UNOPENED:
            raise LinkClosed(f"{self.transport.description}: a link cannot be opened twice")
        await self.transport.open()
        self._task_group = asyncio.TaskGroup()
        await self._task_group.__aenter__()
        self._state = LinkState.OPENED
        self._tasks.append(self._task_group.create_task(self._read_forever(), name="mav-reader"))
        if self.heartbeat_rate_hz > 0:
            self._tasks.append(
                self._task_group.create_task(self._heartbeat_forever(), name="mav-heartbeat")
            )
        logger.info(
            "%s: open as %d/%d", self.transport.description, self.system_id, self.component_id
        )
        return self

    async def __aexit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if self._state is not LinkState.OPENED:
            return
        self._state = LinkState.CLOSED
        for task in self._tasks:
            task.cancel()
        try:
            assert self._task_group is not None
            await self._task_group.__aexit__(exc_type, exc, tb)
        finally:
            self._keep_timestamp(flush=True)
            await self.transport.close()
            for subscription in tuple(self._subscriptions):
                subscription.end(LinkClosed, f"{self.transport.description}: closed")
            self._subscriptions.clear()
            logger.info("%s: closed", self.transport.description)

    def send(self, msg: Message) -> None:
        """Encode `msg` from our ids and hand it to the transport; never blocks.

        Raises
        ------
        LinkClosed
            If the link is not open.
        """
        if self._state is not LinkState.OPENED:
            raise LinkClosed(f"{self.transport.description}: link is {self._state.value}")
        self.transport.send(self.codec.encode(msg))

    def subscribe(
        self,
        *types: str,
        system_id: int | None = None,
        component_id: int | None = None,
        maxlen: int = DEFAULT_QUEUE_SIZE,
    ) -> Subscription:
        """Start receiving messages of `types` (none: all) from the given source.

        Parameters
        ----------
        *types
            Message type names, e.g. ``"HEARTBEAT"``.
        system_id, component_id
            Source ids to accept; None for any.
        maxlen
            Queue length; when full, the oldest message is dropped.

        Returns
        -------
        Subscription
            Use as a context manager; iterate with ``async for``.
        """
        subscription = Subscription(
            MessageFilter.of(*types, system_id=system_id, component_id=component_id), maxlen
        )
        if self._state is LinkState.CLOSED:
            subscription.end(LinkClosed, f"{self.transport.description}: closed")
        elif self.failure is not None:
            subscription.end(LinkLost, str(self.failure))
        else:
            subscription.attach(self._subscriptions)
        return subscription

    def listen(
        self,
        callback: Callable[[Message, float], None],
        *,
        system_id: int | None = None,
        component_id: int | None = None,
    ) -> Callable[[], None]:
        """Call ``callback(msg, arrival_t)`` on each message from the source, as it is taken in.

        Before any subscriber sees the message: what a listener keeps (a
        vehicle's state) is then never behind the messages a task is handed,
        however many came in at once. It must not block; what it raises is
        logged, not the reader's end. Returns the call that stops it.
        """
        entry = (MessageFilter.of(system_id=system_id, component_id=component_id), callback)
        self._listeners.append(entry)
        return lambda: self._listeners.remove(entry) if entry in self._listeners else None

    def latest(
        self, msg_type: str, *, system_id: int | None = None, component_id: int | None = None
    ) -> Received | None:
        """The most recent message of `msg_type` from the given source, and when it arrived.

        Returns
        -------
        tuple of (Message, float) or None
            ``(msg, t)`` with `t` the arrival time [s, clock], or None if
            none has arrived.
        """
        best: Received | None = None
        for (kind, sysid, compid), received in self._latest.items():
            if kind != msg_type:
                continue
            if system_id is not None and sysid != system_id:
                continue
            if component_id is not None and compid != component_id:
                continue
            if best is None or received[1] >= best[1]:
                best = received
        return best

    def latest_by_source(self, msg_type: str) -> dict[tuple[int, int], Received]:
        """The latest message of `msg_type` from each ``(system_id, component_id)``."""
        return {
            (sysid, compid): received
            for (kind, sysid, compid), received in self._latest.items()
            if kind == msg_type
        }

    async def wait_for(
        self,
        *types: str,
        timeout_s: float | None,
        system_id: int | None = None,
        component_id: int | None = None,
    ) -> Message:
        """Wait for the next message of `types` from the given source.

        Raises
        ------
        TimeoutError
            If none arrives within `timeout_s` [s, clock].
        LinkClosed, LinkLost
            If the link ends first.
        """
        with self.subscribe(*types, system_id=system_id, component_id=component_id) as sub:
            async with self.clock.timeout(timeout_s):
                return await sub.get()

    def _dispatch(self, msg: Message, t: float) -> None:
        source = (msg.get_srcSystem(), msg.get_srcComponent())
        if source == (self.system_id, self.component_id):
            return  # our own message looped back by a router
        self.sources[source] += 1
        self._latest[(msg.get_type(), *source)] = (msg, t)
        for wanted, callback in tuple(self._listeners):
            if wanted.matches(msg):
                try:
                    callback(msg, t)
                except Exception:
                    logger.exception("%s: a listener failed on %s", self.transport.description, msg)
        for subscription in tuple(self._subscriptions):
            subscription.push(msg)

    async def _read_forever(self) -> None:
        try:
            while True:
                messages = await self._receive()
                if self.gate is not None:
                    await self._take_in_steps(messages)
                    continue
                if self._step:  # the gate was taken off: what it held goes first
                    self._take_in_step()
                if self._observe is not None:  # the clock follows the autopilot's time
                    for msg in messages:
                        self._observe(msg)
                t = self.clock.now()
                for msg in messages:
                    self._dispatch(msg, t)
        except LinkClosed:
            return
        except LinkLost as exc:
            logger.error("%s: %s", self.transport.description, exc)
            self.failure = exc
            for subscription in tuple(self._subscriptions):
                subscription.end(LinkLost, str(exc))

    async def _receive(self) -> list[Message]:
        """The next chunk's messages: on ``udpin``, only what the peer's address sent."""
        pin = self.pin
        if pin is None:
            return self.codec.receive_data(await self.transport.recv())
        assert isinstance(self.transport, UdpInTransport)
        data, sender = await self.transport.recv_from()
        if pin.address is not None and sender == pin.address:
            return self.codec.receive_data(data)
        messages = self.codec.receive_datagram(data)  # a stranger's: apart from the stream
        return messages if pin.admit(sender, messages) else []

    async def _take_in_steps(self, messages: list[Message]) -> None:
        """Lockstep: each of the autopilot's times taken in whole, and handled, before the next.

        The messages of one time are held until the first of a later time
        comes, then dispatched together, however the host's socket delivered
        them (one by one at 5x, in bursts at 200x); then the gate lets what
        they set off run to its end. The tasks they wake then run in the
        same order on every host.
        """
        clock = self.clock
        assert self.gate is not None and isinstance(clock, AutopilotClock)
        for msg in messages:
            boot_s = clock.boot_s_of(msg)
            if boot_s is not None:
                if self._step_s is None:
                    self._step_s = clock.latest_boot_ms and clock.latest_boot_ms / 1000.0
                if clock.later(boot_s, self._step_s):
                    if self._step:
                        self._take_in_step()
                        await self.gate()
                    self._step_s = boot_s
            self._step.append(msg)

    def _take_in_step(self) -> None:
        """Dispatch the held messages of one time, in the order they came."""
        step, self._step, self._step_s = self._step, [], None
        for msg in step:
            if self._observe is not None:
                self._observe(msg)
            self._dispatch(msg, self.clock.now())

    async def _heartbeat_forever(self) -> None:
        heartbeat = self.codec.mav.heartbeat_encode(
            mavlink.MAV_TYPE_ONBOARD_CONTROLLER,
            mavlink.MAV_AUTOPILOT_INVALID,
            0,
            0,
            mavlink.MAV_STATE_ACTIVE,
        )
        period_s = 1.0 / self.heartbeat_rate_hz
        while True:
            try:
                self.send(heartbeat)
            except LinkError as exc:
                logger.warning("%s: heartbeat stopped: %s", self.transport.description, exc)
                return
            self._keep_timestamp()
            await self.clock.sleep(period_s)

    def _keep_timestamp(self, *, flush: bool = False) -> None:
        """Keep the signing timestamp on disk (throttled, unless `flush`), if there is a store."""
        store, signing = self.signing_store, self.codec.signing
        if store is None or signing is None:
            return
        if flush:
            store.flush(signing.state.timestamp)
        else:
            store.save(signing.state.timestamp)
