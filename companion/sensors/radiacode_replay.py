"""A RadiaCode as the ``radiacode`` library's transport sees it, answering from memory.

The library sends each command as ``<I length`` + ``<HBB command, 0, 0x80 +
sequence`` + arguments, and takes back the same four-byte header followed by
the answer (``RadiaCode.execute``; its USB transport strips the length
first). :class:`RadiacodeReplay` answers the commands the library sends
when it opens a device (SET_EXCHANGE, SET_TIME, DEVICE_TIME, GET_VERSION,
the CONFIGURATION string) and its data buffer (``VS.DATA_BUF``): the records
measured since the last read, each ``<BBBi`` (sequence, group 0:0, its time
in 10 ms since the device's time was set) and a RealTimeData body ``<ffHHHB``
(count rate [cps], dose rate [library unit], their errors [0.1 %], flags),
as the library's ``decode_VS_DATA_BUF`` reads them. So the library's own
parsing runs on it, not a mock of it: the bytes are the protocol's.

``unplug()`` makes every later request fail as pyusb does when the device is
gone (``USBError`` "No such device").

>>> replay = RadiacodeReplay()
>>> replay.measure(1_000, count_rate=42.0, dose_rate=3.5e-5)
>>> from companion.sensors.radiacode_device import radiacode_on
>>> device = radiacode_on(replay)
>>> [(r.count_rate, round(r.dose_rate * 1e4, 3)) for r in device.data_buf()]
[(42.0, 0.35)]
>>> device.data_buf()  # read: the buffer is empty until the next measurement
[]
"""

from __future__ import annotations

import struct
from collections import Counter

__all__ = ["FIRMWARE", "RadiacodeReplay"]

FIRMWARE = (4, 14)  # (major, minor): the library needs 4.8 or later
_COMMAND_SET_EXCHANGE = 0x0007
_COMMAND_GET_VERSION = 0x000A
_COMMAND_WR_VIRT_SFR = 0x0825
_COMMAND_RD_VIRT_STRING = 0x0826
_COMMAND_SET_TIME = 0x0A04
_VS_CONFIGURATION = 0x002
_VS_DATA_BUF = 0x100
_CONFIGURATION = "DeviceName=RadiaCode-102 (replay)\nSpecFormatVersion=1\n"


def _string(text: str) -> bytes:
    data = text.encode("ascii")
    return struct.pack("<B", len(data)) + data


class RadiacodeReplay:
    """The device's side of the protocol, its measurements given by :meth:`measure`.

    Attributes
    ----------
    requests
        Requests answered, by command id.
    """

    def __init__(self) -> None:
        self.requests: Counter[int] = Counter()
        self.unplugged = False
        self._records = bytearray()
        self._seq = 0
        self._epoch_ms: int | None = None  # the device's time 0, on the measurements' clock

    def measure(
        self, t_ms: int, *, count_rate: float, dose_rate: float, error_percent: float = 5.0
    ) -> None:
        """A real-time record measured at ``t_ms`` [ms, any clock; the device's from its first]."""
        if self._epoch_ms is None:  # its time was set on a tick of its 10 ms clock
            self._epoch_ms = t_ms - t_ms % 10
        ts_10ms = round((t_ms - self._epoch_ms) / 10)
        error = min(round(error_percent * 10), 0xFFFF)
        self._records += struct.pack("<BBBi", self._seq, 0, 0, ts_10ms)
        self._records += struct.pack("<ffHHHB", count_rate, dose_rate, error, error, 0, 0)
        self._seq = (self._seq + 1) % 256

    def unplug(self) -> None:
        """The cable pulled: every request from now on fails as pyusb's does."""
        self.unplugged = True

    def execute(self, request: bytes) -> object:
        """Answer one request (the library's ``Usb.execute``): a ``BytesBuffer``."""
        from radiacode.bytes_buffer import BytesBuffer

        if self.unplugged:
            import usb.core

            raise usb.core.USBError("No such device (it may have been disconnected)", None, 19)
        (length,) = struct.unpack_from("<I", request)
        header, args = request[4:8], request[8 : 4 + length]
        command = struct.unpack_from("<H", header)[0]
        self.requests[command] += 1
        return BytesBuffer(header + self._answer(command, args))

    def _answer(self, command: int, args: bytes) -> bytes:
        if command in (_COMMAND_SET_EXCHANGE, _COMMAND_SET_TIME):
            return b""
        if command == _COMMAND_WR_VIRT_SFR:
            return struct.pack("<I", 1)
        if command == _COMMAND_GET_VERSION:
            major, minor = FIRMWARE
            return (
                struct.pack("<HH", minor, major) + _string("Jan  1 2024")
                + struct.pack("<HH", minor, major) + _string("Jan  1 2024\x00")
            )  # fmt: skip
        if command == _COMMAND_RD_VIRT_STRING:
            (which,) = struct.unpack_from("<I", args)
            if which == _VS_CONFIGURATION:
                data = _CONFIGURATION.encode("cp1251")
            elif which == _VS_DATA_BUF:
                data, self._records = bytes(self._records), bytearray()
            else:
                return struct.pack("<II", 0, 0)  # not a string this replay has
            return struct.pack("<II", 1, len(data)) + data
        raise ValueError(f"the replay does not answer command 0x{command:04x}")

    def close(self) -> None:
        """The library's ``close``: nothing to release."""
