"""MAVLink 2 signing in the fake autopilot, as PX4 and ArduPilot do it.

One key and one signing state for the whole autopilot, shared by every
link's parser and encoder (as ArduPilot shares one ``mavlink_signing_t``
across its channels): when signing is active every frame sent is signed,
and a frame received unsigned, wrongly signed or replayed is dropped before
routing (so it is neither handled nor forwarded), counted by reason in
`AutopilotSigning.dropped`.

When it is active:

- **PX4** (its signing with the ``MAV_SIGN_CFG`` parameter): a key is on the
  SD card (``/mavlink/mavlink-signing-key.bin``; here `key` or
  ``fakeautopilot --signing-key``) and ``MAV_SIGN_CFG`` is 1 (every link but
  USB) or 2 (every link). The fake has no USB link, so 1 and 2 both require
  signing everywhere. ``MAV_SIGN_CFG`` 0, or no key: no signing at all.
  ``SETUP_SIGNING`` is only taken on USB, so on the fake's links it is
  ignored. Taken unsigned: HEARTBEAT, RADIO_STATUS, ADSB_VEHICLE, COLLISION.
- **ArduPilot**: as soon as it holds a key, on every link: ``--signing-key``
  (a key already in its storage), or a ``SETUP_SIGNING`` addressed to it while
  disarmed (once a key is active, that message must itself be signed with it,
  like any other; an all-zero key and timestamp turns signing off). Taken
  unsigned: RADIO_STATUS and RADIO (a SiK radio's).

The check is pymavlink's (``MAVLink.decode`` calls ``check_signature`` and
then ``allow_unsigned_callback``), with its ``check_signature`` replaced by
the C library's order: the signature first, then the stream's timestamp
(pymavlink records the timestamp before it checks the signature, so one bad
frame from the future would make every good frame after it "old").

>>> from companion.config import VehicleConfig
>>> from fakeautopilot.params import ParamTable
>>> key = bytes(range(32))
>>> px4 = AutopilotSigning(Flavour.PX4, ParamTable(Flavour.PX4, VehicleConfig()), key=key)
>>> px4.active  # a key, but MAV_SIGN_CFG 0
False
>>> px4.params.set("MAV_SIGN_CFG", 2), px4.refresh(), px4.active
(True, None, True)
"""

from __future__ import annotations

import hashlib
import hmac
import logging
import time
from collections import Counter
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from fakeautopilot.modes import Flavour
from fakeautopilot.params import ParamTable

__all__ = ["AutopilotSigning", "timestamp_now"]

logger = logging.getLogger(__name__)

_EPOCH_2015_UNIX_S = 1420070400
_NEW_STREAM_SLACK = 6000 * 1000  # [10 us]: a new stream may be a minute behind (the C library)

_UNSIGNED_OK: dict[Flavour | None, frozenset[int]] = {
    None: frozenset({mavlink.MAVLINK_MSG_ID_RADIO_STATUS}),  # a plain component: the sensor
    Flavour.PX4: frozenset(
        {
            mavlink.MAVLINK_MSG_ID_HEARTBEAT,
            mavlink.MAVLINK_MSG_ID_RADIO_STATUS,
            mavlink.MAVLINK_MSG_ID_ADSB_VEHICLE,
            mavlink.MAVLINK_MSG_ID_COLLISION,
        }
    ),
    Flavour.ARDUPILOT: frozenset(
        {mavlink.MAVLINK_MSG_ID_RADIO_STATUS, mavlink.MAVLINK_MSG_ID_RADIO}
    ),
}


def timestamp_now() -> int:
    """The signing timestamp of the wall clock now [10 us since 2015-01-01]."""
    return int((time.time() - _EPOCH_2015_UNIX_S) * 100_000)


class AutopilotSigning:
    """The autopilot's signing: its key, the shared state, the checks and their counts.

    Parameters
    ----------
    flavour
        PX4 or ArduPilot (see the module docstring); None for a component
        that is not an autopilot (the standalone sensor): signing is on
        whenever it has a key.
    params
        The vehicle's parameters (PX4 reads ``MAV_SIGN_CFG`` from them).
    key
        The key the autopilot holds at boot (32 bytes), or None.
    timestamp
        Its initial signing timestamp [10 us since 2015]; the wall clock's by default.

    Attributes
    ----------
    state
        pymavlink's ``MAVLinkSigning``, shared by every parser and encoder.
    dropped
        Frames dropped, by reason: ``unsigned``, ``bad_signature``, ``replayed``.
    accepted_unsigned
        Unsigned frames taken while signing is active (the flavour's list).
    """

    def __init__(
        self,
        flavour: Flavour | None,
        params: ParamTable | None = None,
        *,
        key: bytes | None = None,
        timestamp: int | None = None,
    ) -> None:
        if key is not None and len(key) != 32:
            raise ValueError(f"a signing key is 32 bytes, got {len(key)}")
        self.flavour = flavour
        self.params = params
        self.key = key
        self.state = mavlink.MAVLinkSigning()
        self.state.timestamp = timestamp_now() if timestamp is None else timestamp
        self.state.link_id = 0
        self.dropped: Counter[str] = Counter()
        self.accepted_unsigned = 0
        self.refresh()

    @property
    def active(self) -> bool:
        """Whether frames are signed and checked now."""
        if self.key is None or self.key == bytes(32):
            return False
        if self.flavour is not Flavour.PX4 or self.params is None:
            return True
        return int(self.params.get("MAV_SIGN_CFG")) >= 1

    def refresh(self) -> None:
        """Follow the key and ``MAV_SIGN_CFG`` (called every tick, and after a change)."""
        on = self.active
        self.state.secret_key = self.key if on else None
        self.state.sign_outgoing = on
        self.state.allow_unsigned_callback = self._allow_unsigned if on else None

    def parser(self) -> mavlink.MAVLink:
        """A robust parser for one link that checks against this signing state."""
        parser = _CheckingParser(self)
        parser.robust_parsing = True
        return parser

    def encoder(self, system_id: int, component_id: int) -> mavlink.MAVLink:
        """An encoder from these ids that signs while signing is active."""
        encoder = mavlink.MAVLink(None, system_id, component_id)
        encoder.signing = self.state
        return encoder

    def setup(self, msg: Any, *, armed: bool, system_id: int) -> str | None:
        """Handle a SETUP_SIGNING for us; the STATUSTEXT to send, if any."""
        if msg.target_system not in (0, system_id):
            return None
        if self.flavour is not Flavour.ARDUPILOT:
            return None  # PX4 takes SETUP_SIGNING on USB only; the fake has none
        if armed:
            return "Signing: refused while armed"
        key = bytes(msg.secret_key)
        if key == bytes(32) and msg.initial_timestamp == 0:
            self.key = None
            self.refresh()
            return "Signing: disabled"
        self.key = key.ljust(32, b"\x00")  # pymavlink strips trailing zero bytes
        self.state.timestamp = max(self.state.timestamp, int(msg.initial_timestamp))
        self.refresh()
        return "Signing: key set"

    def _allow_unsigned(self, parser: Any, msg_id: int) -> bool:
        reason = getattr(parser, "failure", None) or "unsigned"
        parser.failure = None
        if msg_id in _UNSIGNED_OK[self.flavour]:
            self.accepted_unsigned += 1
            return True
        self.dropped[reason] += 1
        return False


class _CheckingParser(mavlink.MAVLink):
    """pymavlink's parser with the C library's signature check: signature, then timestamp."""

    def __init__(self, owner: AutopilotSigning) -> None:
        super().__init__(None)
        self.signing = owner.state
        self.failure: str | None = None

    def check_signature(self, msgbuf: bytearray, srcSystem: int, srcComponent: int) -> bool:
        signing = self.signing
        assert signing.secret_key is not None
        digest = hashlib.sha256(signing.secret_key + bytes(msgbuf[:-6])).digest()[:6]
        if not hmac.compare_digest(digest, bytes(msgbuf[-6:])):
            self.failure = "bad_signature"
            return False
        link_id = msgbuf[-13]
        timestamp = int.from_bytes(msgbuf[-12:-6], "little")
        stream = (link_id, srcSystem, srcComponent)
        last = signing.stream_timestamps.get(stream)
        if (last is not None and timestamp <= last) or (
            last is None and timestamp + _NEW_STREAM_SLACK < signing.timestamp
        ):
            self.failure = "replayed"
            return False
        signing.stream_timestamps[stream] = timestamp
        signing.timestamp = max(signing.timestamp, timestamp)
        self.failure = None
        return True
