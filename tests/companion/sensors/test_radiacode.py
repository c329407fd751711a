"""The ``radiacode`` source: the library's own decoding, fed at its transport seam.

`RadiacodeReplay` answers the library's requests with the device's protocol
bytes (the records built as the library's ``decode_VS_DATA_BUF`` reads them),
so what runs between the bytes and the reading is ``radiacode.RadiaCode``:
its opening handshake, its firmware check, its data-buffer decoder and its
timestamps, not a mock of them.
"""

from __future__ import annotations

import asyncio

import pytest

from companion.config import RadiacodeSource
from companion.errors import SensorLost
from companion.sensors import SourceReading
from companion.sensors.radiacode_device import RadiacodeSensor
from companion.sensors.radiacode_replay import RadiacodeReplay

_WAIT_S = 10.0  # a bound on the test, never a measurement


async def _next(it):  # type: ignore[no-untyped-def]
    async with asyncio.timeout(_WAIT_S):
        return await anext(it)


async def test_the_library_opens_the_replay_and_its_readings_keep_the_devices_own_times() -> None:
    replay = RadiacodeReplay()
    now = {"ms": 60_250}
    source = RadiacodeSource(kind="radiacode", poll_s=0.001)
    sensor = RadiacodeSensor(source, sensor_units="cps", now_ms=lambda: now["ms"], transport=replay)
    # three records measured 0.5 s apart (at 59.0, 59.5, 60.0 s), read out at 60.25 s
    for i, cps in enumerate([40.0, 55.5, 61.25]):
        replay.measure(59_000 + 500 * i, count_rate=cps, dose_rate=1e-5 * cps)
    it = sensor.readings()
    got = [await _next(it) for _ in range(3)]
    # each at its own measurement's time on the device, 0.5 s apart, not all at the
    # read-out's; shifted by the read-out's delay, which the first read-out cannot know
    assert got == [
        SourceReading(59_250, 40.0),
        SourceReading(59_750, 55.5),
        SourceReading(60_250, 61.25),
    ]
    # a later read-out 10 ms after its record was measured: the offset moves down to it
    now["ms"] = 60_510
    replay.measure(60_500, count_rate=70.0, dose_rate=7e-4)
    assert await _next(it) == SourceReading(60_510, 70.0)
    assert sensor.timeline.offset_ms == 60_510 - 1_500  # the device's clock began at 59.0 s
    # what the library sent when it opened the device: its own handshake
    assert replay.requests[0x0007] == 1 and replay.requests[0x000A] == 1  # SET_EXCHANGE, VERSION
    await it.aclose()


async def test_the_dose_rate_is_read_in_the_sensors_units() -> None:
    replay = RadiacodeReplay()
    source = RadiacodeSource(kind="radiacode", reading="dose_rate", poll_s=0.001)
    sensor = RadiacodeSensor(source, sensor_units="nSv/h", now_ms=lambda: 1_000, transport=replay)
    replay.measure(900, count_rate=31.0, dose_rate=2.3e-5)  # 0.23 uSv/h in the library's unit
    it = sensor.readings()
    reading = await _next(it)
    assert reading.value == pytest.approx(230.0, rel=1e-6)  # float32 on the wire
    await it.aclose()


async def test_an_unplugged_device_raises_sensor_lost_after_what_it_had_measured() -> None:
    replay = RadiacodeReplay()
    source = RadiacodeSource(kind="radiacode", poll_s=0.001)
    sensor = RadiacodeSensor(source, sensor_units="cps", now_ms=lambda: 2_000, transport=replay)
    replay.measure(1_990, count_rate=12.0, dose_rate=0.0)
    it = sensor.readings()
    assert (await _next(it)).value == 12.0
    replay.unplug()
    with pytest.raises(SensorLost, match="No such device"):
        await _next(it)
    assert not sensor.is_open


async def test_a_device_that_will_not_open_raises_sensor_lost() -> None:
    replay = RadiacodeReplay()
    replay.unplug()
    source = RadiacodeSource(kind="radiacode")
    sensor = RadiacodeSensor(source, sensor_units="cps", now_ms=lambda: 0, transport=replay)
    with pytest.raises(SensorLost, match="cannot open"):
        await _next(sensor.readings())
