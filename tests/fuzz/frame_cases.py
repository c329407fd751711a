"""Fuzz target: MAVLink bytes in, through the codec, the vehicle state and the sensor intake.

A case is a byte stream cut into chunks, as a radio delivers it: whole
frames of the messages the companion reads, their fields drawn anywhere in
their wire type (NaN, inf, out-of-range ids and times); frames whose
payload is random bytes of any length, under a valid CRC (truncated, or a
payload read as the wrong types: the codec must decode and the state take
whatever it says); frames signed, unsigned and badly signed; flipped bytes
and garbage between. `run` feeds it to a `Codec` (with signing or not) and
every message on to `VehicleStateTracker.apply` and
`ReadingIntake.accept`/``place``, as the runner does. It must never raise,
and what it lets through must be sane: every reading finite and within
``valid_range``, every placed reading at a finite point.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from typing import Any

from hypothesis import strategies as st
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.config import Origin, SensorConfig
from companion.mavlink.autopilot import Autopilot, AutopilotInfo
from companion.mavlink.codec import Codec
from companion.mavlink.signing import LinkSigning
from companion.mavlink.state import VehicleStateTracker
from companion.mission.frame import MissionFrame
from companion.mission.intake import Reading, ReadingIntake

KEY = bytes(range(32))
T0 = 5_800_000_000_000  # a signing timestamp [10 us since 2015], late 2033
MESSAGES = (
    "HEARTBEAT",
    "GLOBAL_POSITION_INT",
    "LOCAL_POSITION_NED",
    "ATTITUDE",
    "SYS_STATUS",
    "EXTENDED_SYS_STATE",
    "GPS_RAW_INT",
    "BATTERY_STATUS",
    "HOME_POSITION",
    "EKF_STATUS_REPORT",
    "NAMED_VALUE_FLOAT",
    "COMMAND_ACK",
    "SYSTEM_TIME",
    "PARAM_VALUE",
)
SOURCES = ((1, 1), (1, 158), (1, 159), (2, 1), (255, 190))
_INT_RANGES = {
    "int8_t": (-(2**7), 2**7 - 1),
    "uint8_t": (0, 2**8 - 1),
    "int16_t": (-(2**15), 2**15 - 1),
    "uint16_t": (0, 2**16 - 1),
    "int32_t": (-(2**31), 2**31 - 1),
    "uint32_t": (0, 2**32 - 1),
    "int64_t": (-(2**63), 2**63 - 1),
    "uint64_t": (0, 2**64 - 1),
    "char": (0, 255),
    "uint8_t_mavlink_version": (0, 255),
}


def _field_value(wire_type: str, length: int) -> st.SearchStrategy[Any]:
    if wire_type == "char":
        return st.binary(max_size=length)
    if wire_type in ("float", "double"):
        one: st.SearchStrategy[Any] = st.floats(width=32 if wire_type == "float" else 64)
    else:
        low, high = _INT_RANGES[wire_type]
        one = st.one_of(st.sampled_from([low, high, 0, 1]), st.integers(low, high))
    return st.lists(one, min_size=length, max_size=length) if length > 1 else one


@st.composite
def _message(draw: st.DrawFn) -> mavlink.MAVLink_message:
    kind = draw(st.sampled_from(MESSAGES))
    cls = mavlink.mavlink_map[getattr(mavlink, f"MAVLINK_MSG_ID_{kind}")]
    values = []
    for name in cls.fieldnames:
        i = cls.fieldnames.index(name)
        wire, length = cls.fieldtypes[i], cls.array_lengths[cls.ordered_fieldnames.index(name)]
        if kind == "NAMED_VALUE_FLOAT" and name == "name":
            values.append(draw(st.sampled_from([b"RAD_CPS", b"RAD", b"\xff\xfe", b""])))
        else:
            values.append(draw(_field_value(wire, length)))
    return cls(*values)


def _frame(msg_id: int, payload: bytes, source: tuple[int, int], seq: int) -> bytes:
    """A MAVLink 2 frame of any payload under a valid CRC (the message's CRC extra)."""
    crc_extra = mavlink.mavlink_map[msg_id].crc_extra
    header = struct.pack(
        "<BBBBBBBHB", 0xFD, len(payload), 0, 0, seq, *source, msg_id & 0xFFFF, msg_id >> 16
    )
    crc = mavlink.x25crc(header[1:] + payload)
    crc.accumulate(bytes([crc_extra]))
    return header + payload + struct.pack("<H", crc.crc)


@st.composite
def _piece(draw: st.DrawFn) -> bytes:
    how = draw(st.sampled_from(["message", "message", "random_payload", "garbage", "flipped"]))
    source = draw(st.sampled_from(SOURCES))
    if how == "garbage":
        return draw(st.binary(max_size=40))
    if how == "random_payload":
        kind = draw(st.sampled_from(MESSAGES))
        msg_id = getattr(mavlink, f"MAVLINK_MSG_ID_{kind}")
        return _frame(msg_id, draw(st.binary(max_size=255)), source, draw(st.integers(0, 255)))
    msg = draw(_message())
    mav = mavlink.MAVLink(None, *source)
    signing = draw(st.sampled_from(["none", "good", "bad"]))
    if signing != "none":
        key = KEY if signing == "good" else bytes(32)
        LinkSigning(key, timestamp=T0 + draw(st.integers(-(10**9), 10**9))).sign_with(mav)
    try:
        frame = bytes(msg.pack(mav))
    except (struct.error, OverflowError):  # a value the wire cannot carry: no such frame
        return b""
    if how == "flipped" and frame:
        at = draw(st.integers(0, len(frame) - 1))
        frame = frame[:at] + bytes([frame[at] ^ draw(st.integers(1, 255))]) + frame[at + 1 :]
    return frame


def seed_streams() -> list[bytes]:
    """A few real streams (telemetry, readings, from the right and wrong ids, signed with
    the case's key and not): the start of a coverage-guided fuzzer's corpus."""
    streams = []
    for signed in (False, True):
        frames = []
        for source in SOURCES:
            mav = mavlink.MAVLink(None, *source)
            if signed:
                LinkSigning(KEY, timestamp=T0 + 1).sign_with(mav)
            for msg in (
                mavlink.MAVLink_heartbeat_message(2, 12, 0x81, 6 << 16, 4, 3),
                mavlink.MAVLink_global_position_int_message(
                    1000, 364440000, 1365930000, 3000, 3000, 0, 0, 0, 0
                ),
                mavlink.MAVLink_named_value_float_message(1000, b"RAD_CPS", 812.0),
                mavlink.MAVLink_gps_raw_int_message(
                    10**6, 3, 364440000, 1365930000, 3000, 100, 100, 0, 0, 12
                ),
            ):
                frames.append(bytes(msg.pack(mav)))
        streams.append(b"".join(frames))
    return streams


@dataclass(frozen=True)
class FrameCase:
    """One stream: its chunks as delivered, and the link's signing."""

    chunks: tuple[bytes, ...]
    signing: str  # "off", "required" or "optional"
    autopilot: Autopilot


@st.composite
def frame_cases(draw: st.DrawFn) -> FrameCase:
    """A `FrameCase`: 1-40 pieces, joined, cut at 0-8 random places."""
    stream = b"".join(draw(st.lists(_piece(), min_size=1, max_size=40)))
    cuts = sorted(draw(st.lists(st.integers(0, len(stream)), max_size=8)))
    chunks = [stream[a:b] for a, b in zip([0, *cuts], [*cuts, len(stream)], strict=True)]
    signing = draw(st.sampled_from(["off", "required", "optional"]))
    autopilot = draw(st.sampled_from([Autopilot.PX4, Autopilot.ARDUPILOT]))
    return FrameCase(tuple(chunks), signing, autopilot)


def run(case: FrameCase) -> dict[str, int]:
    """Feed `case` through codec, state and intake; AssertionError if anything is insane."""
    signing = None
    if case.signing != "off":
        signing = LinkSigning(KEY, timestamp=T0, required=case.signing == "required")
    codec = Codec(signing=signing)
    sensor = SensorConfig()
    tracker = VehicleStateTracker(AutopilotInfo(1, 1, case.autopilot, 2))
    intake = ReadingIntake(sensor, autopilot_system_id=1)
    frame = MissionFrame(Origin(lat_deg=36.444, lon_deg=136.593, alt_m=0.0))

    def position_at(time_boot_ms: int) -> tuple[float, float] | None:
        p = tracker.global_position_at(time_boot_ms)
        return None if p is None else frame.to_local(p.lat_deg, p.lon_deg)

    placed = 0
    for k, chunk in enumerate(case.chunks):
        for msg in codec.receive_data(chunk):
            state = tracker.apply(msg, t=0.1 * k)
            raw = intake.accept(msg, msg.get_srcSystem(), msg.get_srcComponent())
            if raw is None:
                continue
            low, high = sensor.valid_range
            assert low <= raw.value <= high, raw
            latest = state.global_position
            latest_ms = None if latest is None else latest.time_boot_ms
            reading = intake.place(raw, position_at, latest_ms)
            if isinstance(reading, Reading):
                placed += 1
                assert all(abs(v) < float("inf") for v in reading.xy_m), reading
    return {"messages": codec.stats.messages, "placed": placed}
