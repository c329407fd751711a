"""``boundary.plan``: the boundary as QGroundControl opens it, a geofence inclusion polygon.

QGroundControl's plan file (docs.qgroundcontrol.com, "Plan File Format") is
JSON: ``fileType`` "Plan", its ``version`` 1, the ``groundStation`` that wrote
it, a ``mission`` (its ``version`` 2, ``firmwareType`` and ``vehicleType`` as
MAV_AUTOPILOT and MAV_TYPE, ``cruiseSpeed`` and ``hoverSpeed`` [m/s],
``items`` and ``plannedHomePosition`` [lat, lon, alt]), a ``geoFence`` (its
``version`` 2, ``circles`` and ``polygons``: each ``{inclusion, polygon,
version 1}`` with ``polygon`` its vertices as [lat, lon], not closed) and
``rallyPoints`` (its ``version`` 2 and ``points``). Isoline writes the
boundary as the fence's one inclusion polygon and no mission items, for the
crew to see in QGroundControl: it never uploads it to the vehicle.

Pure: rings in, a dict out.

>>> import numpy as np
>>> ring = np.array([[136.0, 36.0], [136.001, 36.0], [136.001, 36.001], [136.0, 36.0]])
>>> plan = qgc_plan(ring, home_lat_lon_alt=(36.0, 136.0, 10.0), cruise_speed_m_s=2.0)
>>> plan["fileType"], plan["geoFence"]["polygons"][0]["polygon"]
('Plan', [[36.0, 136.0], [36.0, 136.001], [36.001, 136.001]])
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["MAV_AUTOPILOT_GENERIC", "MAV_TYPE_QUADROTOR", "qgc_plan"]

MAV_AUTOPILOT_GENERIC = 0  # the plan is for any autopilot: it has no mission items
MAV_TYPE_QUADROTOR = 2
_PLAN_VERSION = 1
_MISSION_VERSION = 2
_GEOFENCE_VERSION = 2
_POLYGON_VERSION = 1
_RALLY_VERSION = 2
_DECIMALS = 9


def qgc_plan(
    ring_lonlat: NDArray[np.float64],
    *,
    home_lat_lon_alt: tuple[float, float, float],
    cruise_speed_m_s: float,
    hover_speed_m_s: float | None = None,
    firmware_type: int = MAV_AUTOPILOT_GENERIC,
    vehicle_type: int = MAV_TYPE_QUADROTOR,
) -> dict[str, Any]:
    """The plan file's JSON for a closed boundary ``ring_lonlat`` (N, 2) [deg, lon then lat].

    ``home_lat_lon_alt`` is the planned home [deg, deg, m]; the speeds are
    the mission's (``hover_speed_m_s``: the cruise speed if not given).
    """
    ring = np.asarray(ring_lonlat, dtype=float)
    if len(ring) > 1 and np.array_equal(ring[0], ring[-1]):
        ring = ring[:-1]  # QGroundControl's polygons are not closed
    # to 1e-9 deg (0.1 mm), as the GeoJSON's
    polygon = [[round(float(lat), _DECIMALS), round(float(lon), _DECIMALS)] for lon, lat in ring]
    lat, lon, alt = home_lat_lon_alt
    return {
        "fileType": "Plan",
        "version": _PLAN_VERSION,
        "groundStation": "Isoline",
        "mission": {
            "version": _MISSION_VERSION,
            "firmwareType": int(firmware_type),
            "vehicleType": int(vehicle_type),
            "cruiseSpeed": float(cruise_speed_m_s),
            "hoverSpeed": float(cruise_speed_m_s if hover_speed_m_s is None else hover_speed_m_s),
            "items": [],
            "plannedHomePosition": [
                round(float(lat), _DECIMALS),
                round(float(lon), _DECIMALS),
                float(alt),
            ],
        },
        "geoFence": {
            "version": _GEOFENCE_VERSION,
            "circles": [],
            "polygons": [{"inclusion": True, "polygon": polygon, "version": _POLYGON_VERSION}],
        },
        "rallyPoints": {"version": _RALLY_VERSION, "points": []},
    }
