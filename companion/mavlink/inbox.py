"""A bounded queue of received chunks, shared by the transports.

Examples
--------
>>> import asyncio
>>> from companion.errors import LinkClosed
>>> async def demo():
...     inbox = Inbox(max_chunks=2)
...     for chunk in (b"a", b"b", b"c"):
...         inbox.put(chunk)
...     inbox.fail(LinkClosed, "closed")
...     got = [await inbox.get(), await inbox.get()]
...     try:
...         await inbox.get()
...     except LinkClosed as exc:
...         got.append(str(exc))
...     return got, inbox.dropped
>>> asyncio.run(demo())
([b'b', b'c', 'closed'], 1)
"""

from __future__ import annotations

import asyncio
import collections
from typing import Generic, TypeVar

from companion.errors import LinkError

__all__ = ["DEFAULT_INBOX_CHUNKS", "Inbox"]

T = TypeVar("T")

DEFAULT_INBOX_CHUNKS = 4096
"""Received chunks a transport keeps before dropping the oldest."""


class Inbox(Generic[T]):
    """Received chunks waiting for `recv`, bounded: when full the oldest is dropped.

    A chunk is bytes, or what a transport keeps with them (a datagram and its
    sender); an empty chunk is not queued.

    Parameters
    ----------
    max_chunks
        Chunks kept before the oldest is dropped.

    Attributes
    ----------
    dropped
        Chunks dropped because nobody read them in time.
    """

    def __init__(self, max_chunks: int = DEFAULT_INBOX_CHUNKS) -> None:
        self._chunks: collections.deque[T] = collections.deque()
        self._max_chunks = max_chunks
        self._ready = asyncio.Event()
        self._failure: tuple[type[LinkError], str] | None = None
        self.dropped = 0

    def put(self, data: T) -> None:
        """Queue one received chunk (ignored once the inbox has failed)."""
        if self._failure is not None or not data:
            return
        if len(self._chunks) >= self._max_chunks:
            self._chunks.popleft()
            self.dropped += 1
        self._chunks.append(data)
        self._ready.set()

    def fail(self, error: type[LinkError], message: str) -> None:
        """End the inbox: once the queued chunks are read, `get` raises ``error(message)``."""
        if self._failure is None:
            self._failure = (error, message)
        self._ready.set()

    @property
    def failed(self) -> bool:
        """Whether `fail` was called."""
        return self._failure is not None

    async def get(self) -> T:
        """Wait for the next chunk, or raise the failure given to `fail`."""
        while not self._chunks:
            if self._failure is not None:
                error, message = self._failure
                raise error(message)
            self._ready.clear()
            await self._ready.wait()
        return self._chunks.popleft()
