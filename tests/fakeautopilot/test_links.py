"""The codec edge: feed it badly (h11's habit), endpoints, per-component sequences."""

from __future__ import annotations

import random

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from fakeautopilot.links import Link, parse_endpoint
from fakeautopilot.vehicle import LinkKind


def frames() -> list[bytes]:
    packer = mavlink.MAVLink(None, 255, 190)
    out = []
    for k in range(20):
        msg = mavlink.MAVLink_command_long_message(1, 1, 400, 0, k, 0, 0, 0, 0, 0, 0)
        out.append(msg.pack(packer))
        packer.seq += 1
    return out


def test_whole_frames_one_byte_at_a_time_and_garbage_between() -> None:
    data = frames()
    rng = random.Random(4)
    garbage = [
        bytes(rng.randrange(256) for _ in range(rng.randrange(1, 9))).replace(b"\xfd", b"")
        for _ in data
    ]
    for chunking in ("whole", "bytes", "garbage"):
        link = Link("test", LinkKind.GCS)
        got = []
        if chunking == "whole":
            got = link.feed(b"".join(data))
        elif chunking == "bytes":
            for byte in b"".join(data):
                got += link.feed(bytes([byte]))
        else:
            for frame, junk in zip(data, garbage, strict=True):
                got += link.feed(junk + frame)
        assert [m.param1 for m in got] == [float(k) for k in range(20)], chunking


def test_a_corrupted_frame_is_dropped_and_the_next_decoded() -> None:
    a, b = frames()[:2]
    bad = bytearray(a)
    bad[12] ^= 0xFF
    got = Link("t", LinkKind.GCS).feed(bytes(bad) + b)
    assert [m.param1 for m in got] == [1.0]


def test_encode_keeps_a_sequence_per_component() -> None:
    link = Link("t", LinkKind.GCS)
    hb = mavlink.MAVLink_heartbeat_message(2, 12, 0, 0, 3, 3)
    seqs = [link.encode(hb, 1, 1)[4] for _ in range(3)] + [link.encode(hb, 1, 158)[4]]
    assert seqs == [0, 1, 2, 0]
    decoded = Link("peer", LinkKind.GCS).feed(link.encode(hb, 1, 158))
    assert (decoded[0].get_srcSystem(), decoded[0].get_srcComponent()) == (1, 158)


def test_parse_endpoint() -> None:
    assert str(parse_endpoint("udpin:127.0.0.1:14550")) == "udpin:127.0.0.1:14550"
    assert parse_endpoint("tcpin:127.0.0.1:5760").scheme == "tcpin"
    assert parse_endpoint("udp://:14540").host == "127.0.0.1"
    assert parse_endpoint("udpout:127.0.0.1:14540?mode=onboard").kind is LinkKind.ONBOARD
    for bad in ("udpin:127.0.0.1", "udpin:h:99999", "udpin:h:1?mode=fast", "serial:/dev/x:1"):
        with pytest.raises(ValueError, match=bad.split("?")[0][:5]):
            parse_endpoint(bad)
