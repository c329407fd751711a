"""The live map's server: read-only, its assets shipped, the record's events pushed in order."""

from __future__ import annotations

import asyncio

from companion.live import LiveFeed, serve

_WAIT_S = 10.0  # a bound on the test, never a measurement


async def _get(
    port: int, request: bytes
) -> tuple[bytes, asyncio.StreamReader, asyncio.StreamWriter]:
    reader, writer = await asyncio.open_connection("127.0.0.1", port)
    writer.write(request)
    await writer.drain()
    head = await reader.readuntil(b"\r\n\r\n")
    return head, reader, writer


async def test_the_page_and_leaflet_are_served_and_nothing_but_get() -> None:
    server = await serve(LiveFeed(), "127.0.0.1", 0)
    port = server.sockets[0].getsockname()[1]
    async with server, asyncio.timeout(_WAIT_S):
        for path, status in [
            (b"/", b"200"), (b"/static/vendor/leaflet.js", b"200"), (b"/static/live.js", b"200"),
            (b"/static/../__init__.py", b"404"), (b"/flight.jsonl", b"404"),
        ]:  # fmt: skip
            head, reader, writer = await _get(port, b"GET " + path + b" HTTP/1.1\r\n\r\n")
            assert head.split()[1] == status, path
            body = await reader.read()
            writer.close()
            if path == b"/":
                assert b"/static/vendor/leaflet.js" in body
        head, _, writer = await _get(port, b"POST /events HTTP/1.1\r\nContent-Length: 0\r\n\r\n")
        writer.close()
        assert head.split()[1] == b"405"


async def test_a_page_gets_the_flight_so_far_then_each_new_record() -> None:
    feed = LiveFeed([{"kind": "mission", "t": 0.0}])
    server = await serve(feed, "127.0.0.1", 0)
    port = server.sockets[0].getsockname()[1]
    async with server, asyncio.timeout(_WAIT_S):
        head, reader, writer = await _get(port, b"GET /events HTTP/1.1\r\n\r\n")
        assert b"text/event-stream" in head
        while feed.pages == 0:
            await asyncio.sleep(0.001)
        feed({"kind": "phase", "t": 1.0, "phase": "arm"})
        lines: list[str] = []
        while '"phase"' not in "".join(lines):
            block = (await reader.readuntil(b"\n\n")).decode()
            lines += [line for line in block.splitlines() if line.startswith(("event:", "data:"))]
        writer.close()
    assert lines == [
        "event: reset",
        "data: {}",
        'data: {"kind":"mission","t":0.0}',
        'data: {"kind":"phase","t":1.0,"phase":"arm"}',
    ]
