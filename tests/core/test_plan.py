"""``boundary.plan`` is QGroundControl's plan file: its documented keys, of their types.

The format is QGroundControl's "Plan File Format" (docs.qgroundcontrol.com):
the top level, the mission, the geofence and its polygons, the rally points.
The boundary is the fence's one inclusion polygon, its vertices [lat, lon]
the GeoJSON ring's, not closed.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from companion.config import Origin
from companion.outputs import write_outputs

# key: its type, from QGroundControl's Plan File Format page
PLAN = {"fileType": str, "version": int, "groundStation": str, "mission": dict,
        "geoFence": dict, "rallyPoints": dict}  # fmt: skip
MISSION = {"version": int, "firmwareType": int, "vehicleType": int, "cruiseSpeed": float,
           "hoverSpeed": float, "items": list, "plannedHomePosition": list}  # fmt: skip
GEOFENCE = {"version": int, "circles": list, "polygons": list}
POLYGON = {"inclusion": bool, "polygon": list, "version": int}
RALLY = {"version": int, "points": list}


def _keys_and_types(record: dict, spec: dict[str, type]) -> None:
    assert set(record) == set(spec), sorted(set(record) ^ set(spec))
    for key, kind in spec.items():
        assert type(record[key]) is kind, (key, type(record[key]))


def test_a_closed_boundary_is_written_as_a_plan_with_its_ring_as_the_inclusion_fence(
    tmp_path: Path,
) -> None:
    origin = Origin(lat_deg=36.444, lon_deg=136.593, alt_m=12.0)
    theta = np.linspace(0.0, 2.0 * np.pi, 41)
    ring = np.c_[3.0 * np.cos(theta), 2.0 * np.sin(theta)]
    ring[-1] = ring[0]
    written = write_outputs(
        tmp_path, origin=origin, summary={"outcome": "done"}, path=[(0.0, 0.0, 1.0)],
        estimate_m=ring, home_m=(-6.0, -6.0), cruise_speed_m_s=2.5,
    )  # fmt: skip
    assert tmp_path / "boundary.plan" in written
    plan = json.loads((tmp_path / "boundary.plan").read_text())
    _keys_and_types(plan, PLAN)
    assert (plan["fileType"], plan["version"]) == ("Plan", 1)
    _keys_and_types(plan["mission"], MISSION)
    assert plan["mission"]["version"] == 2 and plan["mission"]["items"] == []
    assert plan["mission"]["cruiseSpeed"] == 2.5
    home = plan["mission"]["plannedHomePosition"]
    assert len(home) == 3 and all(type(v) is float for v in home)
    assert home[2] == 12.0 and home[0] < origin.lat_deg and home[1] < origin.lon_deg  # SW
    _keys_and_types(plan["geoFence"], GEOFENCE)
    assert plan["geoFence"]["version"] == 2 and plan["geoFence"]["circles"] == []
    (polygon,) = plan["geoFence"]["polygons"]
    _keys_and_types(polygon, POLYGON)
    assert polygon["inclusion"] is True and polygon["version"] == 1
    _keys_and_types(plan["rallyPoints"], RALLY)
    # the vertices are the GeoJSON's ring, [lat, lon], without its closing repeat
    geo = json.loads((tmp_path / "boundary.geojson").read_text())
    lonlat = geo["features"][0]["geometry"]["coordinates"][0]
    assert polygon["polygon"] == [[lat, lon] for lon, lat in lonlat[:-1]]
    assert len(polygon["polygon"]) == 40


def test_no_plan_without_a_closed_boundary(tmp_path: Path) -> None:
    origin = Origin(lat_deg=36.444, lon_deg=136.593)
    path = [(0.0, 0.0, 1.0), (1.0, 0.0, 2.0), (1.0, 1.0, 3.0)]
    write_outputs(
        tmp_path, origin=origin, summary={}, path=path, estimate_m=None, start_m=(0.0, 0.0)
    )
    assert not (tmp_path / "boundary.plan").exists()
