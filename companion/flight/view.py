"""``companion view OUTDIR``: the live map's page for a finished flight, from its record.

The same page as ``--live`` serves during a flight (``companion.live``), fed
the records of ``OUTDIR/flight.jsonl`` at once: the track coloured by
reading, the boundary and its band, the phases and the outcome.
"""

from __future__ import annotations

import asyncio
import contextlib
from pathlib import Path

from companion.live import LiveFeed, serve
from companion.mission.record import read_records

__all__ = ["view"]


def view(out_dir: Path, host: str, port: int) -> None:
    """Serve the page for the flight recorded in ``out_dir`` until Ctrl-C.

    Raises `OSError` for a record that cannot be read or a port that cannot be bound.
    """
    feed = LiveFeed(read_records(out_dir / "flight.jsonl"))

    async def go() -> None:
        server = await serve(feed, host, port)
        bound = server.sockets[0].getsockname()
        print(f"{out_dir}: {len(feed.records)} records; map at http://{bound[0]}:{bound[1]}/")
        async with server:
            await server.serve_forever()

    with contextlib.suppress(KeyboardInterrupt):
        asyncio.run(go())
