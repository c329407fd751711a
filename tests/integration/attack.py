"""Frames an attacker puts on the autopilot's link, for the in-memory flights.

`Attacker` is a ``mangle`` for ``fly_in_memory``: every chunk the fake
autopilot sends to the companion passes through it, and from ``start_s``
of sim time on it appends bad frames to that same chunk (one chunk, so the
companion's reader wakes no more often than in a clean flight). Its clock is
the harness's ``during`` hook (`Attacker.tick`).

Kinds of frame, each made in turn as a GLOBAL_POSITION_INT 100 m away, a
HEARTBEAT of another mode (LAND) and a RAD_CPS reading 10x the field's:

``unsigned``       from the autopilot's and the sensor's own ids, not signed
``bad_signature``  the same, signed with another key and a timestamp a day
                   ahead (with pymavlink's own check, that alone would make
                   every good frame after it "old")
``replayed``       the autopilot's and the sensor's own signed frames,
                   captured in the first seconds of the flight and sent
                   again later, unchanged
``spoofed``        readings 10x the sensor's last from another component (a
                   second sensor), unsigned
``other_vehicle``  another autopilot, system 2: its HEARTBEAT (LAND), its
                   positions and its sensor's readings, unsigned
"""

from __future__ import annotations

import itertools
from collections import Counter
from collections.abc import Iterator

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.mavlink.signing import signing_timestamp
from fakeautopilot.modes import Flavour, FlightMode, encode_custom_mode

ORIGIN_E7 = (364440000, 1365930000)  # the paper scenes' origin [degE7]
_DAY = 86400 * 100_000  # [10 us]
_CAPTURE = ("GLOBAL_POSITION_INT", "HEARTBEAT", "NAMED_VALUE_FLOAT")


class Attacker:
    """Appends ``count`` frames of each of ``kinds`` to the downlink, from ``start_s`` on.

    Parameters
    ----------
    kinds
        Frame kinds (see the module docstring), ``count`` of each.
    flavour
        The autopilot's (for the HEARTBEAT's mode).
    per_chunk
        Frames of each kind added to one chunk.
    sensor_value
        What the forged readings say [counts].
    spoof_component
        The component id ``spoofed`` readings come from.
    """

    def __init__(
        self,
        kinds: tuple[str, ...],
        *,
        flavour: Flavour,
        count: int = 1000,
        start_s: float = 20.0,
        per_chunk: int = 1,
        sensor_value: float = 1.0e4,
        spoof_component: int = 159,
        sensor_component: int = 158,
    ) -> None:
        self.kinds = kinds
        self.count = count
        self.start_s = start_s
        self.per_chunk = per_chunk
        self.sent: Counter[str] = Counter()
        self.t = 0.0
        self.sensor_value = sensor_value
        self.sensor_component = sensor_component
        self.spoof_component = spoof_component
        self.land = encode_custom_mode(flavour, FlightMode.LAND)
        self.autopilot = (
            mavlink.MAV_AUTOPILOT_PX4
            if flavour is Flavour.PX4
            else mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
        )
        self.captured: dict[str, bytes] = {}
        self._parser = mavlink.MAVLink(None)
        self._parser.robust_parsing = True
        self._encoders: dict[tuple[str, int, int], mavlink.MAVLink] = {}
        self._turn = {kind: itertools.cycle(_CAPTURE) for kind in kinds}
        self._turn["spoofed"] = itertools.cycle(["NAMED_VALUE_FLOAT"])
        self._boot_ms = 0
        self.last_reading = 0.0  # the real sensor's last value [counts]

    def tick(self, fake: object, t: float) -> None:
        """The harness's ``during`` hook: the sim time now [s]."""
        self.t = t

    def __call__(self, data: bytes) -> list[bytes]:
        self._capture(data)
        if self.t < self.start_s:
            return [data]
        extra = b"".join(self._frames())
        return [data + extra]

    def done(self) -> bool:
        return all(self.sent[kind] >= self.count for kind in self.kinds)

    def _capture(self, data: bytes) -> None:
        for msg in self._parser.parse_buffer(data) or []:
            kind = msg.get_type()
            if kind == "BAD_DATA":
                continue
            boot_ms = getattr(msg, "time_boot_ms", None)
            if isinstance(boot_ms, int):
                self._boot_ms = boot_ms
            if kind == "NAMED_VALUE_FLOAT" and msg.get_srcComponent() == self.sensor_component:
                self.last_reading = float(msg.value)
            own = msg.get_srcComponent() == (1 if kind != "NAMED_VALUE_FLOAT" else 158)
            if self.t < 10.0 and own and kind in _CAPTURE and kind not in self.captured:
                self.captured[kind] = bytes(msg.get_msgbuf())

    def _frames(self) -> Iterator[bytes]:
        for kind in self.kinds:
            for _ in range(self.per_chunk):
                if self.sent[kind] >= self.count:
                    break
                which = next(self._turn[kind])
                frame = self._frame(kind, which)
                if frame is None:
                    continue
                self.sent[kind] += 1
                yield frame

    def _frame(self, kind: str, which: str) -> bytes | None:
        if kind == "replayed":
            return self.captured.get(which)
        system, component = 1, 1 if which != "NAMED_VALUE_FLOAT" else self.sensor_component
        message = self._message(which)
        if kind == "spoofed":
            message.value = 10.0 * self.last_reading
            component = self.spoof_component
        elif kind == "other_vehicle":
            system = 2
        encoder = self._encoder(kind, system, component)
        frame = bytes(message.pack(encoder))
        encoder.seq = (encoder.seq + 1) % 256
        return frame

    def _message(self, which: str) -> mavlink.MAVLink_message:
        if which == "HEARTBEAT":
            return mavlink.MAVLink_heartbeat_message(
                mavlink.MAV_TYPE_QUADROTOR, self.autopilot, 0x81, self.land, 4, 3
            )
        if which == "GLOBAL_POSITION_INT":
            lat, lon = ORIGIN_E7
            return mavlink.MAVLink_global_position_int_message(
                self._boot_ms, lat + 9000, lon, 100_000, 100_000, 0, 0, 0, 0
            )
        return mavlink.MAVLink_named_value_float_message(
            self._boot_ms, b"RAD_CPS", self.sensor_value
        )

    def _encoder(self, kind: str, system: int, component: int) -> mavlink.MAVLink:
        encoder = self._encoders.get((kind, system, component))
        if encoder is None:
            encoder = mavlink.MAVLink(None, system, component)
            if kind == "bad_signature":
                encoder.signing.secret_key = bytes(range(100, 132))
                encoder.signing.sign_outgoing = True
                encoder.signing.timestamp = signing_timestamp(1.9e9) + _DAY
            self._encoders[(kind, system, component)] = encoder
        return encoder
