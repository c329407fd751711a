"""The sensor sources' tests' kit: a line-writing probe on a TCP socket on 127.0.0.1."""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import AsyncIterator, Callable
from typing import Any

import pytest


@contextlib.asynccontextmanager
async def _tcp_probe(*writes: bytes) -> AsyncIterator[tuple[int, list[int]]]:
    """A probe on 127.0.0.1: ``(its port, [connections so far])``.

    Its n-th connection is sent ``writes[n]``; each but the last of them is
    closed at once (the probe restarted), the last is held open until the
    block ends.
    """
    connections = [0]
    finished = asyncio.Event()

    async def probe(_reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        n = connections[0]
        connections[0] += 1
        try:
            writer.write(writes[min(n, len(writes) - 1)])
            await writer.drain()
            if n >= len(writes) - 1:
                await finished.wait()
        finally:
            writer.close()
            await writer.wait_closed()

    server = await asyncio.start_server(probe, "127.0.0.1", 0)
    async with server:
        try:
            yield server.sockets[0].getsockname()[1], connections
        finally:
            finished.set()
            await asyncio.sleep(0.01)  # the handlers close their ends


@pytest.fixture
def tcp_probe() -> Callable[..., Any]:
    """`_tcp_probe`: ``async with tcp_probe(b"line\\n", ...) as (port, connections)``."""
    return _tcp_probe
