"""MAVLink 2 bytes in, messages out: a codec with no I/O.

`Codec` wraps pymavlink's generated ``MAVLink`` class from the
``ardupilotmega`` dialect (a superset of ``common``). Like h11, it owns no
socket: the caller feeds it whatever bytes arrived (`Codec.receive_data`) and
gets whole, checked messages back; `Codec.encode` turns a message into one
frame with our system and component ids and the next sequence number.

Framing is done here, not with pymavlink's ``parse_buffer``, for one reason:
when ``parse_buffer`` meets a frame whose CRC fails it drops the whole length
the bad header claimed, so one stray ``0xFD`` in line noise can swallow the
good frames behind it. This codec steps one byte past a bad start marker and
looks again, so every intact frame in the stream comes out. The frame itself
is still checked and decoded by pymavlink (``MAVLink.decode``). The price:
a false start marker is only known to be false once the length it claims
has arrived, so it can hold back the frames behind it by up to 280 bytes of
stream; none is lost.

Frame layout [bytes]::

    v2: 0xFD len incompat compat seq sysid compid msgid(3) payload(len) crc(2) [signature(13)]
    v1: 0xFE len seq sysid compid msgid payload(len) crc(2)

Examples
--------
>>> vehicle = Codec(system_id=1, component_id=1)
>>> frame = vehicle.encode(vehicle.mav.heartbeat_encode(2, 12, 0, 0, 4))
>>> companion = Codec()
>>> [m.get_type() for m in companion.receive_data(b"noise" + frame[:5])]
[]
>>> [m.get_type() for m in companion.receive_data(frame[5:] + frame)]
['HEARTBEAT', 'HEARTBEAT']
>>> companion.stats.skipped_bytes, companion.stats.messages
(5, 2)
"""

from __future__ import annotations

import re
import struct
from collections import Counter
from dataclasses import dataclass, field
from typing import TypeAlias

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.mavlink.signing import LinkSigning

__all__ = ["DEFAULT_COMPONENT_ID", "DEFAULT_SYSTEM_ID", "Codec", "CodecStats", "Message"]

Message: TypeAlias = mavlink.MAVLink_message
"""A decoded MAVLink message (pymavlink's generated message class)."""

DEFAULT_SYSTEM_ID = 1
"""An onboard computer shares its vehicle's system id; 1 is the autopilots' default."""

DEFAULT_COMPONENT_ID = mavlink.MAV_COMP_ID_ONBOARD_COMPUTER  # 191

_MARKER = re.compile(b"[\xfd\xfe]")
_V2_HEADER_LEN = 10  # [bytes], including the 0xFD marker
_V1_HEADER_LEN = 6  # [bytes], including the 0xFE marker
_CRC_LEN = 2  # [bytes]
_SIGNATURE_LEN = mavlink.MAVLINK_SIGNATURE_BLOCK_LEN  # 13 [bytes]
_KNOWN_INCOMPAT_FLAGS = mavlink.MAVLINK_IFLAG_SIGNED
_MAX_BUFFER = 1 << 16  # [bytes]; far above the longest frame (280 bytes)


@dataclass
class CodecStats:
    """Counters of what the codec has seen since it was made.

    Attributes
    ----------
    messages
        Good messages returned.
    bad_frames
        Candidate frames rejected (CRC, length or header check failed).
    unknown_messages
        Frames whose message id the dialect does not know (their CRC cannot
        be checked, so they are skipped like bad frames).
    skipped_bytes
        Bytes that were not part of a returned message.
    sent
        Frames encoded.
    dropped
        Good frames dropped by the link's signing, by reason (``unsigned``,
        ``bad_signature``, ``replayed``; see `companion.mavlink.signing`).
    """

    messages: int = 0
    bad_frames: int = 0
    unknown_messages: int = 0
    skipped_bytes: int = 0
    sent: int = 0
    dropped: Counter[str] = field(default_factory=Counter)


class Codec:
    """MAVLink 2 framing, checking and encoding, without I/O.

    Parameters
    ----------
    system_id
        Our MAVLink system id, 1..255. An onboard computer normally shares
        the vehicle's system id.
    component_id
        Our MAVLink component id, 1..255; 191 is MAV_COMP_ID_ONBOARD_COMPUTER.
    signing
        MAVLink 2 signing: every frame encoded is signed with its key, and
        every frame received is checked (and dropped, counted in
        ``stats.dropped``, if it fails). None: no signing.

    Attributes
    ----------
    mav
        The pymavlink ``MAVLink`` object, for its ``*_encode`` message
        constructors (``codec.mav.heartbeat_encode(...)``). Never call its
        ``send``: it has no file.
    stats
        `CodecStats` counters.
    """

    def __init__(
        self,
        system_id: int = DEFAULT_SYSTEM_ID,
        component_id: int = DEFAULT_COMPONENT_ID,
        *,
        signing: LinkSigning | None = None,
    ) -> None:
        for name, value in (("system_id", system_id), ("component_id", component_id)):
            if not 1 <= value <= 255:
                raise ValueError(f"{name} must be in 1..255, got {value}")
        self.mav = mavlink.MAVLink(None, srcSystem=system_id, srcComponent=component_id)
        self.signing = signing
        if signing is not None:
            signing.sign_with(self.mav)
        self._parser = mavlink.MAVLink(None)  # no key: the signature is checked by `signing`
        self.stats = CodecStats()
        self._buffer = bytearray()

    @property
    def system_id(self) -> int:
        """Our MAVLink system id."""
        return int(self.mav.srcSystem)

    @property
    def component_id(self) -> int:
        """Our MAVLink component id."""
        return int(self.mav.srcComponent)

    def encode(self, msg: Message) -> bytes:
        """Pack `msg` into one MAVLink 2 frame from our ids, with the next sequence number.

        Parameters
        ----------
        msg
            A message, e.g. from ``codec.mav.command_long_encode(...)``.

        Returns
        -------
        bytes
            The frame, ready for any transport.
        """
        frame = bytes(msg.pack(self.mav))
        self.mav.seq = (self.mav.seq + 1) % 256
        self.stats.sent += 1
        return frame

    def receive_data(self, data: bytes) -> list[Message]:
        """Feed received bytes; return every message they complete, in order.

        Never raises on bad input: garbage, bad CRCs and unknown messages are
        counted in `stats` and skipped. A frame split across calls is kept
        until its end arrives.

        Parameters
        ----------
        data
            Any number of bytes, from any place in the stream.

        Returns
        -------
        list of Message
            The messages completed by `data` (possibly empty).
        """
        buf = self._buffer
        buf += data
        out: list[Message] = []
        pos = 0
        while True:
            found = _MARKER.search(buf, pos)
            if found is None:
                self.stats.skipped_bytes += len(buf) - pos
                pos = len(buf)
                break
            self.stats.skipped_bytes += found.start() - pos
            pos = found.start()
            frame_len = self._frame_length(buf, pos)
            if frame_len is None:
                break  # header not complete yet
            if frame_len == 0 or len(buf) - pos < frame_len:
                if frame_len == 0:  # impossible header: not a frame start
                    self.stats.bad_frames += 1
                    self.stats.skipped_bytes += 1
                    pos += 1
                    continue
                break  # frame not complete yet
            frame = bytearray(buf[pos : pos + frame_len])
            msg = self._decode(frame)
            if msg is None:
                # Not a frame after all: look for the next marker after this one.
                self.stats.skipped_bytes += 1
                pos += 1
                continue
            pos += frame_len
            if self.signing is not None:
                reason = self.signing.check(frame)
                if reason is not None:  # a real frame, but not one we trust: all of it goes
                    self.stats.dropped[reason] += 1
                    self.stats.skipped_bytes += frame_len
                    continue
                # our parser holds no key, so it cannot say; `signing` has checked it
                msg._signed = _is_signed(frame)
            self.stats.messages += 1
            out.append(msg)
        del buf[:pos]
        if len(buf) > _MAX_BUFFER:  # cannot happen with real frames; bound memory anyway
            self.stats.skipped_bytes += len(buf)
            buf.clear()
        return out

    def receive_datagram(self, data: bytes) -> list[Message]:
        """Decode one datagram on its own, apart from the stream `receive_data` reassembles.

        A UDP datagram holds whole frames: what it leaves incomplete is
        dropped (counted in ``stats.skipped_bytes``), and a partial frame held
        from the stream stays held. For a datagram from an address the link
        has not taken yet (`companion.mavlink.peer`): it can neither feed the
        peer's stream nor take bytes from it. Signing is checked as on the stream.
        """
        held, self._buffer = self._buffer, bytearray()
        try:
            out = self.receive_data(data)
            self.stats.skipped_bytes += len(self._buffer)
        finally:
            self._buffer = held
        return out

    @staticmethod
    def _frame_length(buf: bytearray, pos: int) -> int | None:
        """Length of the frame starting at `pos` [bytes]; None if unknown yet, 0 if impossible."""
        if len(buf) - pos < 3:
            return None
        marker, payload_len, incompat = buf[pos], buf[pos + 1], buf[pos + 2]
        if marker == mavlink.PROTOCOL_MARKER_V1:
            return _V1_HEADER_LEN + payload_len + _CRC_LEN
        if incompat & ~_KNOWN_INCOMPAT_FLAGS:
            return 0
        signature = _SIGNATURE_LEN if incompat & mavlink.MAVLINK_IFLAG_SIGNED else 0
        return _V2_HEADER_LEN + payload_len + _CRC_LEN + signature

    def _decode(self, frame: bytearray) -> Message | None:
        """Check and decode one candidate frame; None (and counted) if it is not good."""
        try:
            msg = self._parser.decode(frame)
        except (mavlink.MAVError, struct.error, ValueError, IndexError):
            self.stats.bad_frames += 1
            return None
        if isinstance(msg, mavlink.MAVLink_unknown):
            self.stats.unknown_messages += 1
            return None
        return msg


def _is_signed(frame: bytes | bytearray) -> bool:
    """Whether a MAVLink frame carries a signature block."""
    return bool(frame[0] == mavlink.PROTOCOL_MARKER_V2 and frame[2] & mavlink.MAVLINK_IFLAG_SIGNED)
