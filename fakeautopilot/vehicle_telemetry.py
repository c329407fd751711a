"""What the fake vehicle reports: its telemetry snapshot and the streams that carry it.

:meth:`VehicleTelemetry._snapshot` turns the vehicle's state into the
:class:`~fakeautopilot.telemetry.Snapshot` every message is built from
(mode flags, the reported position, which freezes while GPS is lost, the
attitude its acceleration implies, the battery); :meth:`VehicleTelemetry._streams`
sends each link what falls due on it (a HEARTBEAT a second, the streams at
their rates, a NAMED_VALUE_FLOAT once per new value). A part of
:class:`~fakeautopilot.vehicle.FakeVehicle`, which owns the state it reads.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.config import VehicleConfig
from fakeautopilot.dynamics import Kinematics
from fakeautopilot.geodesy import LocalFrame
from fakeautopilot.modes import Flavour, encode_custom_mode
from fakeautopilot.telemetry import Snapshot, build
from fakeautopilot.vehicle_state import (
    _AUTO_MODES,
    _POSITION_MODES,
    LandedState,
    LinkId,
    Outgoing,
    _Battery,
    _Link,
    _NamedValue,
    _State,
)

__all__ = ["VehicleTelemetry"]


class VehicleTelemetry:
    """The snapshot and the telemetry streams (a part of the vehicle)."""

    # the vehicle's state this reads (FakeVehicle.__init__ sets it)
    flavour: Flavour
    config: VehicleConfig
    system_id: int
    epoch_unix_s: float
    ekf_frame: LocalFrame
    home_geodetic: tuple[float, float, float]
    home_ned_m: tuple[float, float, float]
    kinematics: Kinematics
    battery: _Battery
    _links: dict[LinkId, _Link]
    _named_value: _NamedValue | None
    _gps_ok: bool
    _frozen: Kinematics | None
    _current_a: float
    _state: _State

    if TYPE_CHECKING:  # the vehicle's own, which the snapshot reports

        def time_boot_ms(self, now: float) -> int: ...

        def landed_state(self) -> LandedState: ...

        def _estimator_ready(self, now: float) -> bool: ...

        def _prearm_ok(self, now: float) -> bool: ...

        def _battery_fraction(self) -> float: ...

    def _snapshot(self, now: float) -> Snapshot:
        s = self._state
        kin = self.kinematics
        reported = self._frozen if self._frozen is not None else kin
        n, e, d = reported.position_ned_m
        lat, lon, alt = self.ekf_frame.to_geodetic(e, n, -d)
        velocity = (0.0, 0.0, 0.0) if self._frozen is not None else kin.velocity_ned_m_s
        an, ae, _ = kin.accel_ned_m_s2
        c, sn = math.cos(kin.yaw_rad), math.sin(kin.yaw_rad)
        forward, right = an * c + ae * sn, -an * sn + ae * c
        base_mode = (
            mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mavlink.MAV_MODE_FLAG_STABILIZE_ENABLED
        )
        if s.armed:
            base_mode |= mavlink.MAV_MODE_FLAG_SAFETY_ARMED
        if s.mode in _AUTO_MODES:
            base_mode |= mavlink.MAV_MODE_FLAG_AUTO_ENABLED
        if s.mode in _POSITION_MODES:
            base_mode |= mavlink.MAV_MODE_FLAG_GUIDED_ENABLED
        if s.critical or not self._gps_ok:
            system_status = mavlink.MAV_STATE_CRITICAL
        elif s.armed:
            system_status = mavlink.MAV_STATE_ACTIVE
        else:
            system_status = mavlink.MAV_STATE_STANDBY
        flying = s.armed and not kin.on_ground
        hover = 50 if flying else (10 if s.armed else 0)
        fraction = self._battery_fraction()
        return Snapshot(
            flavour=self.flavour,
            system_id=self.system_id,
            time_boot_ms=self.time_boot_ms(now),
            time_unix_usec=round((self.epoch_unix_s + now) * 1e6),
            base_mode=int(base_mode),
            custom_mode=encode_custom_mode(self.flavour, s.mode),
            system_status=int(system_status),
            lat_deg=lat,
            lon_deg=lon,
            alt_amsl_m=alt,
            height_above_home_m=alt - self.home_geodetic[2],
            position_ned_m=(n, e, d),
            velocity_ned_m_s=velocity,
            roll_rad=math.atan2(right, 9.81),
            pitch_rad=-math.atan2(forward, 9.81),
            yaw_rad=kin.yaw_rad,
            yaw_rate_rad_s=kin.yaw_rate_rad_s,
            gps_ok=self._gps_ok,
            estimator_ready=self._estimator_ready(now),
            prearm_ok=self._prearm_ok(now),
            landed_state=int(self.landed_state()),
            throttle_percent=hover,
            battery_remaining_fraction=fraction,
            battery_voltage_v=self.config.battery_empty_v
            + (self.config.battery_full_v - self.config.battery_empty_v) * fraction,
            battery_current_a=self._current_a,
            battery_consumed_mah=self.battery.used_mah,
            home_lat_deg=self.home_geodetic[0],
            home_lon_deg=self.home_geodetic[1],
            home_alt_m=self.home_geodetic[2],
            home_ned_m=self.home_ned_m,
            origin_lat_deg=self.ekf_frame.lat_deg,
            origin_lon_deg=self.ekf_frame.lon_deg,
            origin_alt_m=self.ekf_frame.alt_m,
            gps_accuracy_m=self.config.gps_accuracy_m,
        )

    def _build(self, name: str, snap: Snapshot, link: LinkId) -> mavlink.MAVLink_message | None:
        if name == "NAMED_VALUE_FLOAT":
            nv = self._named_value
            if self.flavour is not Flavour.PX4 or nv is None:
                return None
            return mavlink.MAVLink_named_value_float_message(
                nv.time_boot_ms, nv.name.encode("ascii"), nv.value
            )
        return build(name, snap)

    def heartbeat(self, now: float) -> mavlink.MAVLink_message:
        """The HEARTBEAT it would send at ``now``, outside the streams (a sim held at its start)."""
        message = build("HEARTBEAT", self._snapshot(now))
        assert message is not None
        return message

    def _streams(self, now: float) -> list[Outgoing]:
        out: list[Outgoing] = []
        snap: Snapshot | None = None
        cache: dict[str, mavlink.MAVLink_message | None] = {}
        for link_id, link in self._links.items():
            due = link.streams.due(now)
            next_t = link.heartbeat_next_t
            if next_t is None or now >= next_t - 1e-9:
                next_t = now + 1.0 if next_t is None or next_t + 1.0 <= now else next_t + 1.0
                link.heartbeat_next_t = next_t
                due.insert(0, "HEARTBEAT")
            for name in due:
                if name == "NAMED_VALUE_FLOAT":
                    nv = self._named_value
                    if (
                        nv is None
                        or nv.count == link.named_value_sent
                        or self.flavour is not Flavour.PX4
                    ):
                        continue
                    link.named_value_sent = nv.count
                if name not in cache:
                    if snap is None:
                        snap = self._snapshot(now)
                    cache[name] = self._build(name, snap, link_id)
                message = cache[name]
                if message is not None:
                    out.append(Outgoing(message, link_id))
        return out
