"""The crew's live map: the flight record's events pushed to a web page as they happen.

The page is one more subscriber to what the flight record writes
(:class:`LiveFeed` is a listener of ``FlightRecord``): it can show nothing
the record lacks, and ``companion view OUTDIR`` serves the same page from a
finished flight's ``flight.jsonl``. :func:`serve` is a small read-only HTTP
server on asyncio: ``GET /`` the page, ``GET /static/NAME`` its assets
(Leaflet, shipped in the package: the drone has no internet), ``GET
/events`` the records as server-sent events (the whole flight so far, then
each new one); every other method is refused (405) and nothing on it
commands the vehicle. It binds to loopback unless told another address.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
from collections.abc import Iterable
from importlib import resources
from typing import Any

__all__ = ["DEFAULT_HOST", "LiveFeed", "parse_live", "serve"]

logger = logging.getLogger(__name__)

DEFAULT_HOST = "127.0.0.1"
_KEEPALIVE_S = 10.0  # an SSE comment this often keeps proxies and the page's timer content
_STATIC = {
    "index.html": "text/html; charset=utf-8",
    "live.js": "text/javascript; charset=utf-8",
    "live.css": "text/css; charset=utf-8",
    # Leaflet 1.9.4, npm's dist/ (BSD-2-Clause: its LICENSE beside it)
    "vendor/leaflet.js": "text/javascript; charset=utf-8",
    "vendor/leaflet.css": "text/css; charset=utf-8",
    "vendor/LEAFLET_LICENSE": "text/plain; charset=utf-8",
}
_MAX_REQUEST_BYTES = 8192


def parse_live(text: str) -> tuple[str, int]:
    """``HOST:PORT`` or ``PORT`` (on loopback) as (host, port); ValueError if neither.

    >>> parse_live("8765"), parse_live("0.0.0.0:8080"), parse_live(":9000")
    (('127.0.0.1', 8765), ('0.0.0.0', 8080), ('127.0.0.1', 9000))
    """
    host, _, port = text.rpartition(":")
    if not port.isdigit() or not 0 <= int(port) < 65536:
        raise ValueError(f"--live takes HOST:PORT or PORT, got {text!r}")
    return host or DEFAULT_HOST, int(port)


class LiveFeed:
    """Every record of the flight so far, and a queue for each page listening.

    Call it with each record (``FlightRecord.listeners``); :meth:`listen`
    gives a page the records so far and then each new one.
    """

    def __init__(self, records: Iterable[dict[str, Any]] = ()) -> None:
        self.records: list[dict[str, Any]] = list(records)
        self._queues: set[asyncio.Queue[dict[str, Any]]] = set()

    def __call__(self, record: dict[str, Any]) -> None:
        self.records.append(record)
        for queue in self._queues:
            queue.put_nowait(record)

    @contextlib.contextmanager
    def listen(self) -> Any:
        """``(records so far, queue of the next ones)`` while the page is connected."""
        queue: asyncio.Queue[dict[str, Any]] = asyncio.Queue()
        self._queues.add(queue)
        try:
            yield list(self.records), queue
        finally:
            self._queues.discard(queue)

    @property
    def pages(self) -> int:
        """Pages connected now."""
        return len(self._queues)


async def serve(feed: LiveFeed, host: str, port: int) -> asyncio.Server:
    """Start the page's server on ``host:port`` (0: any free port); the caller closes it."""

    async def handle(reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        try:
            await _answer(feed, reader, writer)
        except (ConnectionError, asyncio.IncompleteReadError, asyncio.LimitOverrunError):
            pass  # the page went away
        finally:
            writer.close()
            with contextlib.suppress(ConnectionError):
                await writer.wait_closed()

    return await asyncio.start_server(handle, host, port, limit=_MAX_REQUEST_BYTES)


async def _answer(
    feed: LiveFeed, reader: asyncio.StreamReader, writer: asyncio.StreamWriter
) -> None:
    head = await reader.readuntil(b"\r\n\r\n")
    method, _, rest = head.decode("latin-1").partition(" ")
    path = rest.partition(" ")[0].partition("?")[0]
    if method != "GET":
        _respond(writer, 405, "text/plain", b"read-only: GET only\n", allow="GET")
        return
    if path == "/events":
        await _events(feed, writer)
        return
    name = "index.html" if path == "/" else path.removeprefix("/static/")
    if name not in _STATIC or (path != "/" and not path.startswith("/static/")):
        _respond(writer, 404, "text/plain", b"not found\n")
        return
    body = resources.files("companion.live").joinpath("static", name).read_bytes()
    _respond(writer, 200, _STATIC[name], body)
    await writer.drain()


def _respond(
    writer: asyncio.StreamWriter, status: int, kind: str, body: bytes, **headers: str
) -> None:
    reason = {200: "OK", 404: "Not Found", 405: "Method Not Allowed"}[status]
    extra = "".join(f"{k.title()}: {v}\r\n" for k, v in headers.items())
    writer.write(
        f"HTTP/1.1 {status} {reason}\r\nContent-Type: {kind}\r\nContent-Length: {len(body)}\r\n"
        f"Cache-Control: no-store\r\nConnection: close\r\n{extra}\r\n".encode()
        + body
    )


async def _events(feed: LiveFeed, writer: asyncio.StreamWriter) -> None:
    """The records as server-sent events: ``reset``, the flight so far, then each new one."""
    writer.write(
        b"HTTP/1.1 200 OK\r\nContent-Type: text/event-stream\r\nCache-Control: no-store\r\n"
        b"Connection: keep-alive\r\n\r\nretry: 1000\n\nevent: reset\ndata: {}\n\n"
    )
    with feed.listen() as (history, queue):
        for record in history:
            writer.write(_event(record))
        await writer.drain()
        while True:
            try:
                async with asyncio.timeout(_KEEPALIVE_S):
                    record = await queue.get()
            except TimeoutError:
                writer.write(b": keepalive\n\n")
            else:
                writer.write(_event(record))
            await writer.drain()


def _event(record: dict[str, Any]) -> bytes:
    return b"data: " + json.dumps(record, separators=(",", ":")).encode() + b"\n\n"
