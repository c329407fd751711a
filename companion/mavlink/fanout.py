"""Subscriptions: one bounded queue per subscriber, fed by the link's single reader.

The reader pushes every message to every subscription whose `MessageFilter`
matches. Pushing never blocks: a subscription that is full drops its
*oldest* message and counts it, so a slow subscriber loses its own backlog
and nobody else's, and can never stall the reader or starve another
subscriber (the failure MAVSDK-Python's issues #268 and #60/#380 describe).

Examples
--------
>>> f = MessageFilter.of("HEARTBEAT", "SYS_STATUS", system_id=1)
>>> sorted(f.types), f.system_id, f.component_id
(['HEARTBEAT', 'SYS_STATUS'], 1, None)
>>> MessageFilter.of().types is None
True
"""

from __future__ import annotations

import asyncio
import collections
from dataclasses import dataclass
from types import TracebackType

from companion.errors import LinkClosed, LinkError
from companion.mavlink.codec import Message

__all__ = ["DEFAULT_QUEUE_SIZE", "MessageFilter", "Subscription"]

DEFAULT_QUEUE_SIZE = 256
"""Messages a subscription holds before it drops its oldest."""


@dataclass(frozen=True)
class MessageFilter:
    """Which messages a subscriber wants; ``None`` in a field means any.

    Attributes
    ----------
    types
        Message type names (``"HEARTBEAT"``...), or None for all.
    system_id, component_id
        Source ids the message must come from, or None for any.
    """

    types: frozenset[str] | None = None
    system_id: int | None = None
    component_id: int | None = None

    @classmethod
    def of(
        cls, *types: str, system_id: int | None = None, component_id: int | None = None
    ) -> MessageFilter:
        """Filter for `types` (none given: every type) from the given source."""
        return cls(frozenset(types) if types else None, system_id, component_id)

    def matches(self, msg: Message) -> bool:
        """Whether `msg` passes the filter."""
        if self.types is not None and msg.get_type() not in self.types:
            return False
        if self.system_id is not None and msg.get_srcSystem() != self.system_id:
            return False
        return self.component_id is None or msg.get_srcComponent() == self.component_id


class Subscription:
    """A subscriber's bounded queue of messages; iterate it with ``async for``.

    Made by `MavLink.subscribe`; use it as a context manager so it is
    removed from the link when you are done::

        with link.subscribe("HEARTBEAT") as heartbeats:
            async for msg in heartbeats:
                ...

    Iteration ends when the link is closed; it raises `LinkLost` if the
    transport failed.

    Parameters
    ----------
    message_filter
        What this subscriber receives.
    maxlen
        Messages held before the oldest is dropped, >= 1.

    Attributes
    ----------
    dropped
        Messages dropped because this subscriber fell behind.
    delivered
        Messages pushed to this subscription (dropped ones included).
    """

    def __init__(self, message_filter: MessageFilter, maxlen: int = DEFAULT_QUEUE_SIZE) -> None:
        if maxlen < 1:
            raise ValueError(f"maxlen must be >= 1, got {maxlen}")
        self.filter = message_filter
        self.dropped = 0
        self.delivered = 0
        self._queue: collections.deque[Message] = collections.deque()
        self._maxlen = maxlen
        self._ready = asyncio.Event()
        self._end: tuple[type[LinkError], str] | None = None
        self._detach: list[Subscription] | None = None

    def push(self, msg: Message) -> None:
        """Queue `msg` if it matches (the reader's side); never blocks."""
        if self._end is not None or not self.filter.matches(msg):
            return
        if len(self._queue) >= self._maxlen:
            self._queue.popleft()
            self.dropped += 1
        self._queue.append(msg)
        self.delivered += 1
        self._ready.set()

    def end(self, error: type[LinkError], message: str) -> None:
        """No more messages: after the queued ones, `get` raises ``error(message)``."""
        if self._end is None:
            self._end = (error, message)
        self._ready.set()

    def __len__(self) -> int:
        return len(self._queue)

    async def get(self) -> Message:
        """Wait for the next message.

        Raises
        ------
        LinkClosed
            The link was closed, or this subscription was.
        LinkLost
            The transport failed.
        """
        while not self._queue:
            if self._end is not None:
                error, message = self._end
                raise error(message)
            self._ready.clear()
            await self._ready.wait()
        return self._queue.popleft()

    def get_nowait(self) -> Message | None:
        """The next queued message, or None if there is none."""
        return self._queue.popleft() if self._queue else None

    def __aiter__(self) -> Subscription:
        return self

    async def __anext__(self) -> Message:
        try:
            return await self.get()
        except LinkClosed:
            raise StopAsyncIteration from None

    def attach(self, registry: list[Subscription]) -> None:
        """Register with the link's list of subscriptions (the link calls this)."""
        registry.append(self)
        self._detach = registry

    def close(self) -> None:
        """Stop receiving and leave the link; idempotent."""
        self.end(LinkClosed, "subscription closed")
        if self._detach is not None and self in self._detach:
            self._detach.remove(self)
        self._detach = None

    def __enter__(self) -> Subscription:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
