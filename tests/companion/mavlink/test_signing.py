"""MAVLink 2 signing of the companion's link: keys, checks by reason, and the codec's drops."""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.config import passphrase_key, read_signing_key
from companion.mavlink.codec import Codec
from companion.mavlink.signing import LinkSigning, signing_timestamp

KEY = bytes(range(32))
T0 = signing_timestamp(1.8e9)


def _signed(key: bytes = KEY, timestamp: int = T0, system: int = 1, component: int = 1) -> bytes:
    mav = mavlink.MAVLink(None, system, component)
    LinkSigning(key, timestamp=timestamp).sign_with(mav)
    return bytes(mav.heartbeat_encode(2, 12, 0, 0, 4).pack(mav))


def _unsigned(system: int = 1, component: int = 1) -> bytes:
    mav = mavlink.MAVLink(None, system, component)
    return bytes(mav.heartbeat_encode(2, 12, 0, 0, 4).pack(mav))


def test_a_key_file_is_32_bytes_or_a_passphrase_hashed_as_mavproxy_does(tmp_path: Path) -> None:
    raw = tmp_path / "raw.key"
    raw.write_bytes(bytes(range(200, 232)))
    assert read_signing_key(raw) == bytes(range(200, 232))
    text = tmp_path / "pass.txt"
    text.write_text("  correct horse battery staple\n")
    # MAVProxy's signing module: hashlib.sha256(passphrase.encode('ascii')).digest()
    expected = hashlib.sha256(b"correct horse battery staple").digest()
    assert read_signing_key(text) == passphrase_key("correct horse battery staple") == expected


@pytest.mark.parametrize(
    ("content", "why"),
    [(b"", "empty"), (b"\xff\xfe\x00" * 5, "15 bytes of binary"), (None, "cannot read")],
)
def test_a_file_that_is_no_key_is_refused_by_name(
    tmp_path: Path, content: bytes | None, why: str
) -> None:
    path = tmp_path / "k.key"
    if content is not None:
        path.write_bytes(content)
    with pytest.raises(ValueError, match=why) as info:
        read_signing_key(path)
    assert str(path) in str(info.value)


def test_each_bad_frame_is_dropped_with_its_reason() -> None:
    receiver = LinkSigning(KEY, timestamp=T0)
    assert receiver.check(_signed(timestamp=T0 + 10)) is None
    assert receiver.check(_signed(timestamp=T0 + 10)) == "replayed"  # the same one again
    assert receiver.check(_signed(timestamp=T0 + 5)) == "replayed"  # older
    assert receiver.check(_signed(bytes(32), timestamp=T0 + 20)) == "bad_signature"
    assert receiver.check(_unsigned()) == "unsigned"
    assert receiver.check(_signed(timestamp=T0 + 11)) is None
    assert dict(receiver.dropped) == {"replayed": 2, "bad_signature": 1, "unsigned": 1}
    assert receiver.accepted_signed == 2


def test_a_new_stream_a_minute_stale_is_a_replay_and_each_stream_has_its_own_clock() -> None:
    receiver = LinkSigning(KEY, timestamp=T0)
    assert receiver.check(_signed(timestamp=T0 - 61 * 100_000)) == "replayed"
    assert receiver.check(_signed(timestamp=T0 - 59 * 100_000)) is None
    # another component is another stream: its own (older) timestamps are fine
    assert receiver.check(_signed(timestamp=T0 - 30 * 100_000, component=158)) is None


def test_a_bad_signature_from_the_future_does_not_poison_the_stream() -> None:
    """pymavlink's own check stores the timestamp before the signature; ours does not."""
    future = T0 + 10**9
    forged, good = _signed(bytes(32), timestamp=future), _signed(timestamp=T0 + 1)
    ours = LinkSigning(KEY, timestamp=T0)
    assert ours.check(forged) == "bad_signature"
    assert ours.check(good) is None
    theirs = mavlink.MAVLink(None)
    theirs.signing.secret_key, theirs.signing.timestamp = KEY, T0
    for frame in (forged, good):  # the forged frame is rejected, and then so is the good one
        with pytest.raises(mavlink.MAVError, match="Invalid signature"):
            theirs.decode(bytearray(frame))
    assert theirs.signing.badsig_count == 2  # the bug we avoid


def test_optional_signing_takes_unsigned_frames_but_never_bad_ones() -> None:
    receiver = LinkSigning(KEY, timestamp=T0, required=False)
    assert receiver.check(_unsigned()) is None
    assert receiver.check(_signed(bytes(32))) == "bad_signature"
    assert receiver.accepted_unsigned == 1


def test_a_radio_status_is_taken_unsigned_as_the_autopilots_take_it() -> None:
    mav = mavlink.MAVLink(None, 51, 68)  # a SiK radio
    frame = bytes(mav.radio_status_encode(200, 190, 50, 20, 30, 0, 0).pack(mav))
    assert LinkSigning(KEY, timestamp=T0).check(frame) is None


def test_the_codec_drops_and_counts_bad_frames_and_keeps_the_good_ones_around_them() -> None:
    vehicle, forger = mavlink.MAVLink(None, 1, 1), mavlink.MAVLink(None, 1, 1)
    LinkSigning(KEY, timestamp=T0).sign_with(vehicle)
    good = [bytes(vehicle.heartbeat_encode(2, 12, 0, 0, 4).pack(vehicle)) for _ in range(3)]
    stream = good[0] + _unsigned() + good[1] + _signed(bytes(32)) + good[0] + good[2]
    codec = Codec(signing=LinkSigning(KEY, timestamp=T0))
    received = []
    for k in range(0, len(stream), 7):  # a byte stream cut anywhere
        received += codec.receive_data(stream[k : k + 7])
    assert len(received) == 3
    assert dict(codec.stats.dropped) == {"unsigned": 1, "bad_signature": 1, "replayed": 1}
    assert codec.stats.bad_frames == 0
    del forger


def test_what_the_codec_sends_is_signed_and_checks_at_the_other_end() -> None:
    companion = Codec(signing=LinkSigning(KEY, timestamp=T0, link_id=3))
    frames = [companion.encode(companion.mav.heartbeat_encode(18, 8, 0, 0, 4)) for _ in range(5)]
    vehicle = Codec(system_id=1, component_id=1, signing=LinkSigning(KEY, timestamp=T0))
    assert len(vehicle.receive_data(b"".join(frames))) == 5
    assert frames[0][-13] == 3  # our link id
    assert not vehicle.stats.dropped


def test_a_companion_whose_clock_is_behind_is_heard_once_it_has_heard_the_autopilot() -> None:
    """Refused as a stale new stream at first; then it takes the autopilot's timestamp."""
    autopilot, companion = (
        LinkSigning(KEY, timestamp=T0 + 120 * 100_000),
        LinkSigning(KEY, timestamp=T0),
    )
    ours, theirs = mavlink.MAVLink(None, 1, 191), mavlink.MAVLink(None, 1, 1)
    companion.sign_with(ours)
    autopilot.sign_with(theirs)
    assert autopilot.check(bytes(ours.heartbeat_encode(18, 8, 0, 0, 4).pack(ours))) == "replayed"
    assert companion.check(bytes(theirs.heartbeat_encode(2, 12, 0, 0, 4).pack(theirs))) is None
    assert autopilot.check(bytes(ours.heartbeat_encode(18, 8, 0, 0, 4).pack(ours))) is None
