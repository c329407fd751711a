"""The ``lines`` source over the real parts: a pseudo-terminal pair and a TCP socket on loopback.

pyserial opens the pty's slave as it opens a USB serial port; the bytes are
written on the master, as the detector writes them, in pieces that do not
fall on line ends. Closing the master is the cable pulled: the slave's reads
fail (EIO) and the source raises `SensorLost`.
"""

from __future__ import annotations

import asyncio
import os
from collections.abc import AsyncIterator
from typing import Any

import pytest

from companion.config import LinesSource
from companion.errors import SensorLost
from companion.sensors import SourceReading
from companion.sensors.lines import LinesSensor

_WAIT_S = 10.0  # a bound on waiting for the kernel to pass the bytes on, never a measurement


async def _opened(sensor: LinesSensor, it: AsyncIterator[SourceReading]) -> asyncio.Task:
    """Start reading (which opens the port) and wait until it is open."""
    first = asyncio.ensure_future(anext(it))
    async with asyncio.timeout(_WAIT_S):
        while not sensor.is_open:
            await asyncio.sleep(0.001)
    return first


async def test_a_pty_delivers_each_line_stamped_on_the_autopilots_clock_as_it_arrives() -> None:
    master, slave = os.openpty()
    try:
        now = {"ms": 5_000}
        source = LinesSource(
            kind="lines", port=os.ttyname(slave), baud_rate=115200,
            regex=r"CPS[=:]\s*(?P<value>\S+)", latency_s=0.1,
        )  # fmt: skip
        sensor = LinesSensor(source, sensor_units="cps", now_ms=lambda: now["ms"])
        it = sensor.readings()
        first = await _opened(sensor, it)
        os.write(master, b"CPS=12.5\r\nCP")  # a line and a half
        async with asyncio.timeout(_WAIT_S):
            assert await first == SourceReading(4_900, 12.5)  # 100 ms of latency taken off
            now["ms"] = 5_200
            os.write(master, b"S: 13\n\xff\xfe garbled\nCPS=nan\n")
            assert await anext(it) == SourceReading(5_100, 13.0)
            assert await anext(it) == SourceReading(5_100, None, "unparsed")
            nan = await anext(it)  # a number, which the intake rejects as it does MAVLink's
            assert nan.value != nan.value and nan.problem == ""
        assert sensor.delivered == 4
        os.close(master)  # unplugged
        master = -1
        with pytest.raises(SensorLost, match="serial"):
            async with asyncio.timeout(_WAIT_S):
                await anext(it)
        assert not sensor.is_open
    finally:
        for fd in (master, slave):
            if fd >= 0:
                os.close(fd)


async def test_a_tcp_probe_that_drops_its_socket_is_reconnected_and_read_in_cpm(
    tcp_probe: Any,
) -> None:
    first, then = b'{"rad": {"cpm": 600}}\n', b'{"rad": {"cpm": 1200}}\n{"other": 1}\n'
    async with tcp_probe(first, then) as (port, connections):  # the first one closes at once
        source = LinesSource(
            kind="lines", tcp=f"127.0.0.1:{port}", json_field="rad.cpm", units="cpm"
        )
        sensor = LinesSensor(source, sensor_units="cps", now_ms=lambda: 7_000)
        it = sensor.readings()
        async with asyncio.timeout(_WAIT_S):
            got = [await anext(it) for _ in range(3)]
        await it.aclose()
    assert got == [
        SourceReading(7_000, 10.0),  # 600 cpm is 10 cps
        SourceReading(7_000, 20.0),  # ... after the reconnect
        SourceReading(7_000, None, "unparsed"),
    ]
    assert connections == [2] and not sensor.is_open


async def test_a_port_that_is_not_there_raises_sensor_lost_naming_it() -> None:
    source = LinesSource(kind="lines", port="/dev/isoline-no-such-tty", csv_column=2)
    sensor = LinesSensor(source, sensor_units="counts", now_ms=lambda: None)
    with pytest.raises(SensorLost, match="/dev/isoline-no-such-tty: cannot open"):
        await anext(sensor.readings())


async def test_a_reading_before_the_autopilot_is_heard_has_no_time() -> None:
    master, slave = os.openpty()
    try:
        source = LinesSource(kind="lines", port=os.ttyname(slave), csv_column="cps")
        sensor = LinesSensor(source, sensor_units="cps", now_ms=lambda: None)
        it = sensor.readings()
        first = await _opened(sensor, it)
        os.write(master, b"time,cps\n12:00:00,3.5\n")  # the header is not a reading
        async with asyncio.timeout(_WAIT_S):
            assert await first == SourceReading(None, 3.5)
        await it.aclose()
    finally:
        os.close(master)
        os.close(slave)
