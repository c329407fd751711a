"""The codec fed badly: whole frames, one byte at a time, garbage in between (h11's ``tr()``)."""

from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.mavlink.codec import Codec, Message


def vehicle_frames() -> list[bytes]:
    """Three different frames from a vehicle at 1/1, as an autopilot would send them."""
    vehicle = Codec(system_id=1, component_id=1)
    return [
        vehicle.encode(vehicle.mav.heartbeat_encode(2, 12, 129, 6 << 16, 4)),
        vehicle.encode(
            vehicle.mav.global_position_int_encode(
                1234, 473977420, 85455940, 488000, 12000, 10, -20, 30, 9000
            )
        ),
        vehicle.encode(vehicle.mav.statustext_encode(6, b"hello from the vehicle")),
    ]


def summary(msgs: list[Message]) -> list[tuple[str, int, int, int]]:
    return [(m.get_type(), m.get_srcSystem(), m.get_srcComponent(), m.get_seq()) for m in msgs]


def tr(data: bytes) -> list[list[tuple[str, int, int, int]]]:
    """Feed `data` whole, byte by byte, and in 7-byte pieces; return what each way gave."""
    results = []
    for step in (len(data) or 1, 1, 7):
        codec = Codec()
        out: list[Message] = []
        for i in range(0, len(data), step):
            out += codec.receive_data(data[i : i + step])
        results.append(summary(out))
    return results


EXPECTED = [("HEARTBEAT", 1, 1, 0), ("GLOBAL_POSITION_INT", 1, 1, 1), ("STATUSTEXT", 1, 1, 2)]


def test_whole_and_split_frames_give_the_same_messages() -> None:
    data = b"".join(vehicle_frames())
    assert tr(data) == [EXPECTED] * 3


@pytest.mark.parametrize(
    "garbage",
    [
        b"\x00\x01\x02",
        b"\xfd",  # a lone start marker
        b"\xfd\x40\x00\x00",  # a start marker claiming 64 payload bytes
        b"\xfe\xff",  # a MAVLink 1 marker claiming 255 payload bytes
        b"\xfd\x05\x80",  # unknown incompat flag: not a frame start
        bytes(range(256)),
    ],
)
def test_garbage_between_frames_is_skipped_and_no_good_frame_lost(garbage: bytes) -> None:
    frames = vehicle_frames()
    # A false start marker is only known false once the length it claims has
    # arrived (<= 280 bytes), so the stream goes on for that long after it.
    tail = Codec(system_id=2, component_id=1)
    more = b"".join(tail.encode(tail.mav.heartbeat_encode(2, 3, 0, 0, 4)) for _ in range(15))
    data = garbage + frames[0] + garbage + frames[1] + garbage + frames[2] + more
    for result in tr(data):
        assert result[:3] == EXPECTED
        assert result[3:] == [("HEARTBEAT", 2, 1, seq) for seq in range(15)][-len(result[3:]) :]
        assert len(result) >= 3 + 15 - 2


def test_a_false_start_delays_the_frames_behind_it_until_its_length_arrives() -> None:
    good = vehicle_frames()[0]
    codec = Codec()
    assert codec.receive_data(b"\xfd\xff\x00" + good) == []  # claims 267 bytes
    padding = b"\x00" * 300
    assert summary(codec.receive_data(padding)) == [("HEARTBEAT", 1, 1, 0)]
    assert codec.stats.bad_frames + codec.stats.unknown_messages == 1


def test_pymavlink_parse_buffer_would_have_lost_these_frames() -> None:
    # Why the codec frames by itself: parse_buffer drops what a bad header claims.
    frames = vehicle_frames()
    data = b"\xfd\x40\x00\x00" + b"".join(frames)
    parser = mavlink.MAVLink(None, 1, 191)
    parser.robust_parsing = True
    legacy = [m.get_type() for m in parser.parse_buffer(data) or []]
    assert "HEARTBEAT" not in legacy
    assert [m.get_type() for m in Codec().receive_data(data)] == [t for t, *_ in EXPECTED]


def test_bad_crc_is_counted_and_skipped_never_raised() -> None:
    good, position, text = vehicle_frames()
    bad = bytearray(position)
    bad[-1] ^= 0xFF  # corrupt the CRC
    codec = Codec()
    out = codec.receive_data(good + bytes(bad) + text)
    assert [m.get_type() for m in out] == ["HEARTBEAT", "STATUSTEXT"]
    assert codec.stats.bad_frames >= 1
    assert codec.stats.messages == 2
    assert codec.stats.skipped_bytes == len(bad)


def test_corrupted_payload_is_rejected() -> None:
    good, position, _ = vehicle_frames()
    bad = bytearray(position)
    bad[12] ^= 0x01  # flip one payload bit: the CRC no longer matches
    codec = Codec()
    assert summary(codec.receive_data(bytes(bad) + good)) == [("HEARTBEAT", 1, 1, 0)]


def test_unknown_message_id_is_counted_and_skipped() -> None:
    good = vehicle_frames()[0]
    unknown = bytearray(good)
    unknown[7:10] = (0xFF, 0xFF, 0x00)  # message id 65535, not in the dialect
    codec = Codec()
    assert summary(codec.receive_data(bytes(unknown) + good)) == [("HEARTBEAT", 1, 1, 0)]
    assert codec.stats.unknown_messages == 1


def test_partial_frame_waits_for_its_end() -> None:
    frame = vehicle_frames()[0]
    codec = Codec()
    assert codec.receive_data(frame[:-1]) == []
    assert summary(codec.receive_data(frame[-1:])) == [("HEARTBEAT", 1, 1, 0)]
    assert codec.stats.skipped_bytes == 0


def test_mavlink1_frames_are_accepted() -> None:
    vehicle = mavlink.MAVLink(None, 3, 1)
    frame = vehicle.heartbeat_encode(2, 3, 0, 0, 4).pack(vehicle, force_mavlink1=True)
    assert frame[0] == 0xFE
    assert summary(Codec().receive_data(b"\x00" + frame)) == [("HEARTBEAT", 3, 1, 0)]


def test_encode_uses_our_ids_and_counts_sequence() -> None:
    companion = Codec(system_id=7, component_id=191)
    hb = companion.mav.heartbeat_encode(18, 8, 0, 0, 4)
    data = b"".join(companion.encode(hb) for _ in range(258))
    out = Codec(system_id=1, component_id=1).receive_data(data)
    assert len(out) == 258
    assert {(m.get_srcSystem(), m.get_srcComponent()) for m in out} == {(7, 191)}
    assert [m.get_seq() for m in out[254:]] == [254, 255, 0, 1]
    assert companion.stats.sent == 258


@pytest.mark.parametrize(("sysid", "compid"), [(0, 191), (256, 191), (1, 0), (1, 300)])
def test_ids_out_of_range_are_refused(sysid: int, compid: int) -> None:
    with pytest.raises(ValueError, match=r"must be in 1\.\.255"):
        Codec(system_id=sysid, component_id=compid)


def test_field_values_survive_the_round_trip() -> None:
    out = Codec().receive_data(vehicle_frames()[1])
    (msg,) = out
    assert (msg.lat, msg.lon, msg.alt, msg.relative_alt, msg.hdg) == (
        473977420,
        85455940,
        488000,
        12000,
        9000,
    )
