"""MAVLink 2 signing of one link: sign what we send, check what arrives, count what is dropped.

Pure: no I/O, no clock; the initial timestamp is passed in. Sending uses
pymavlink's own signer (``MAVLink.signing``: ``secret_key``, ``link_id``,
``timestamp``, ``sign_outgoing``), so our frames are signed exactly as
pymavlink, MAVProxy and QGroundControl sign theirs. Checking is done here,
not by pymavlink, for two reasons:

- pymavlink records a stream's timestamp *before* it compares the
  signature (``MAVLink.check_signature``), so one frame with a wrong
  signature and a timestamp far ahead poisons the stream, and every good
  frame after it is then rejected as old. The C library PX4 and ArduPilot
  use checks the signature first; so does this.
- pymavlink counts a replayed frame as a bad signature; here each drop has
  its reason.

The signature block, after the CRC (MAVLink 2 spec, "Message signing")::

    link_id (1) | timestamp (6, little-endian, 10 us units since 2015-01-01) | signature (6)
    signature = SHA-256(secret_key + header + payload + CRC + link_id + timestamp)[:6]

A frame is accepted when its signature matches and its timestamp is newer
than the last one accepted on its stream ``(link_id, system, component)``;
a stream not seen before must not be more than a minute behind our own
timestamp (which follows the newest accepted). Drop reasons:

``unsigned``       no signature (a MAVLink 1 frame, or no signed flag), when required
``bad_signature``  the signature does not match our key
``replayed``       signed with our key, but not newer than its stream's last
                   frame, or a new stream a minute or more stale

Examples
--------
>>> from pymavlink.dialects.v20 import ardupilotmega as mavlink
>>> key = bytes(range(32))
>>> sender = mavlink.MAVLink(None, 1, 1)
>>> LinkSigning(key, timestamp=1000).sign_with(sender)
>>> frame = sender.heartbeat_encode(2, 12, 0, 0, 4).pack(sender)
>>> receiver = LinkSigning(key, timestamp=500)
>>> receiver.check(frame), receiver.check(frame)   # the second time, a replay
(None, 'replayed')
>>> LinkSigning(bytes(32), timestamp=500).check(frame)
'bad_signature'
>>> receiver.dropped
Counter({'replayed': 1})
"""

from __future__ import annotations

import hashlib
import hmac
from collections import Counter
from collections.abc import Iterable

from pymavlink.dialects.v20 import ardupilotmega as mavlink

__all__ = [
    "ACCEPTED_UNSIGNED",
    "DROP_REASONS",
    "SIGNING_EPOCH_UNIX_S",
    "LinkSigning",
    "signing_timestamp",
]

SIGNING_EPOCH_UNIX_S = 1420070400  # 2015-01-01T00:00:00Z, the signing timestamp's zero
_TICKS_PER_S = 100_000  # the timestamp's unit is 10 us
_NEW_STREAM_SLACK = 60 * _TICKS_PER_S  # a new stream may be this far behind us [10 us]
_SIGNATURE_LEN = mavlink.MAVLINK_SIGNATURE_BLOCK_LEN  # 13 [bytes]

DROP_REASONS = ("unsigned", "bad_signature", "replayed")

ACCEPTED_UNSIGNED = frozenset({mavlink.MAVLINK_MSG_ID_RADIO_STATUS})
"""Taken unsigned even when signing is required: a SiK radio's own RADIO_STATUS
(it cannot sign), as PX4 and ArduPilot take it. Nothing the mission acts on."""


def signing_timestamp(unix_s: float) -> int:
    """The signing timestamp of a Unix time [10 us since 2015-01-01], as mavutil makes it.

    >>> signing_timestamp(SIGNING_EPOCH_UNIX_S + 1.5)
    150000
    """
    return max(0, int((unix_s - SIGNING_EPOCH_UNIX_S) * _TICKS_PER_S))


class LinkSigning:
    """Signing state of one link: the key, our timestamp, each stream's last timestamp.

    Parameters
    ----------
    key
        The 32-byte secret key.
    timestamp
        Our initial timestamp [10 us since 2015-01-01] (`signing_timestamp`
        of the wall clock); it then follows every frame sent and the newest
        accepted.
    required
        Drop unsigned frames (except `ACCEPTED_UNSIGNED`). False: take them
        (counted in ``accepted_unsigned``); badly signed and replayed frames
        are dropped either way.
    link_id
        Our link id in the signature block, 0..255.
    accepted_unsigned
        Message ids taken unsigned; default `ACCEPTED_UNSIGNED`.

    Attributes
    ----------
    state
        pymavlink's ``MAVLinkSigning`` that signs our frames (`sign_with`
        puts it on an encoder); ``state.timestamp`` is our timestamp.
    dropped
        Frames dropped, by reason (`DROP_REASONS`).
    accepted_signed, accepted_unsigned
        Frames taken with a good signature, and without one.
    """

    def __init__(
        self,
        key: bytes,
        *,
        timestamp: int,
        required: bool = True,
        link_id: int = 0,
        accepted_unsigned: Iterable[int] = ACCEPTED_UNSIGNED,
    ) -> None:
        if len(key) != 32:
            raise ValueError(f"a signing key is 32 bytes, got {len(key)}")
        if not 0 <= link_id <= 255:
            raise ValueError(f"link_id must be in 0..255, got {link_id}")
        self.key = bytes(key)
        self.required = required
        self.state = mavlink.MAVLinkSigning()
        self.state.secret_key = self.key
        self.state.link_id = link_id
        self.state.timestamp = max(0, int(timestamp))
        self.state.sign_outgoing = True
        self.accepted_unsigned_ids = frozenset(accepted_unsigned)
        self.dropped: Counter[str] = Counter()
        self.accepted_signed = 0
        self.accepted_unsigned = 0
        self._streams: dict[tuple[int, int, int], int] = {}

    def sign_with(self, mav: mavlink.MAVLink) -> None:
        """Make pymavlink encoder `mav` sign every frame it packs with this link's key."""
        mav.signing = self.state

    def check(self, frame: bytes | bytearray) -> str | None:
        """Whether to take a received frame whose CRC is good: None, or why it is dropped.

        Parameters
        ----------
        frame
            One whole MAVLink 1 or 2 frame, signature block included.

        Returns
        -------
        str or None
            None: take it. Else its drop reason (counted in `dropped`).
        """
        reason = self._reason(frame)
        if reason is not None:
            self.dropped[reason] += 1
        return reason

    def _reason(self, frame: bytes | bytearray) -> str | None:
        signed = (
            frame[0] == mavlink.PROTOCOL_MARKER_V2
            and frame[2] & mavlink.MAVLINK_IFLAG_SIGNED
            and len(frame) > _SIGNATURE_LEN
        )
        if not signed:
            msg_id = frame[5] if frame[0] == mavlink.PROTOCOL_MARKER_V1 else _v2_msg_id(frame)
            if self.required and msg_id not in self.accepted_unsigned_ids:
                return "unsigned"
            self.accepted_unsigned += 1
            return None
        block = frame[-_SIGNATURE_LEN:]
        # signature = SHA-256(key + frame up to and with link_id and timestamp)[:6]
        expected = hashlib.sha256(self.key + bytes(frame[:-6])).digest()[:6]
        if not hmac.compare_digest(expected, bytes(block[7:])):
            return "bad_signature"
        link_id, timestamp = block[0], int.from_bytes(block[1:7], "little")
        stream = (link_id, frame[5], frame[6])
        last = self._streams.get(stream)
        if last is not None and timestamp <= last:
            return "replayed"
        if last is None and timestamp + _NEW_STREAM_SLACK < self.state.timestamp:
            return "replayed"  # a stream we never heard, a minute or more behind us
        self._streams[stream] = timestamp
        self.state.timestamp = max(self.state.timestamp, timestamp)
        self.accepted_signed += 1
        return None


def _v2_msg_id(frame: bytes | bytearray) -> int:
    return int.from_bytes(frame[7:10], "little") if len(frame) >= 10 else -1
