"""The files a mission leaves for the crew.

``boundary_local.csv`` (the closed estimate, local metres), ``boundary.geojson``
(the same as a WGS84 polygon), ``boundary.kml`` (for Google Earth),
``path_local.csv`` (every visited point and its reading), ``summary.json``
and ``mission.png``. A flight with no closed boundary leaves, instead of the
three boundary files, the stretch of it measured as a line:
``boundary_partial_local.csv``, ``boundary_partial.geojson`` and
``boundary_partial.kml``. A closed boundary is also ``boundary.plan``, for
QGroundControl (:mod:`companion.qgc_plan`). Geodesy goes
through pymap3d's ENU conversions from the mission's ``origin``.
"""

from __future__ import annotations

import csv
import dataclasses
import importlib.metadata
import json
import textwrap
from collections.abc import Sequence
from pathlib import Path
from typing import Any
from xml.sax.saxutils import escape

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pymap3d
from matplotlib.patches import PathPatch
from matplotlib.path import Path as MplPath
from numpy.typing import NDArray

from companion.config import Origin
from companion.line_description import (
    LineFacts,
    band_description,
    line_description,
    threshold_given,
)
from companion.qgc_plan import qgc_plan
from companion.tracking.base import PartialBoundary
from companion.tracking.records import PathRow

__all__ = ["EVALUATION_KEYS", "PathRow", "as_written", "local_to_wgs84", "write_outputs"]

FloatArray = NDArray[np.float64]
# scores against a simulation's ground truth: summary.json's "evaluation", never the
# polygon's properties (a GIS user would take them for measurements)
EVALUATION_KEYS = (
    "hausdorff_m",
    "mean_distance_m",
    "true_area_m2",
    "true_perimeter_m",
    "perimeter_ratio",
    "band_coverage",
)


def _version() -> str:
    try:
        return importlib.metadata.version("isoline")
    except importlib.metadata.PackageNotFoundError:  # run from a source tree, not installed
        return "unknown"


def as_written(summary: dict[str, Any], origin: Origin, units: str) -> dict[str, Any]:
    """summary.json as the crew reads it: ``summary`` with what a record must say of itself.

    The software's version, the site (the mission's origin), the threshold
    with its units, and the ground-truth scores (``EVALUATION_KEYS``) moved
    into an ``evaluation`` block of their own (only a simulation has them).
    docs/outputs.md has every key.
    """
    out = {k: v for k, v in summary.items() if k not in EVALUATION_KEYS}
    evaluation = {k: summary[k] for k in EVALUATION_KEYS if k in summary}
    if evaluation:
        out["evaluation"] = {"against": "the simulation's ground truth", **evaluation}
    out["isoline_version"] = _version()
    out["site"] = {"lat_deg": origin.lat_deg, "lon_deg": origin.lon_deg, "alt_m": origin.alt_m}
    out["threshold"] = {"value": summary.get("beta"), "units": units}
    return out


def describe(summary: dict[str, Any], facts: LineFacts, units: str, band_sigmas: float) -> None:
    """Add to ``summary`` what its boundary is: the threshold as given, the line, the band.

    ``threshold_given`` (``0.23 uSv/h at 1 m (94.63 cps at 30 m)``),
    ``boundary_line`` (which line the polygon is) and ``band_description``
    (how its band was made), from ``facts`` with the summary's own
    ``estimate_from`` (:mod:`companion.line_description`).
    """
    facts = dataclasses.replace(facts, estimate_from=summary.get("estimate_from"))
    given = threshold_given(facts, summary.get("beta"), units)
    if given is not None:
        summary["threshold_given"] = given
    summary["boundary_line"] = line_description(facts)
    summary["band_description"] = band_description(
        facts.estimate_from, band_sigmas, summary.get("position_accuracy_m")
    )


def _properties(written: dict[str, Any]) -> dict[str, Any]:
    """A GeoJSON feature's properties: the record's plain values, flattened where a GIS needs."""
    props = {k: v for k, v in written.items() if isinstance(v, str | int | float | None)}
    props["threshold_value"] = written["threshold"]["value"]
    props["threshold_units"] = written["threshold"]["units"]
    props["site_lat_deg"] = written["site"]["lat_deg"]
    props["site_lon_deg"] = written["site"]["lon_deg"]
    return props


def local_to_wgs84(points_m: FloatArray, origin: Origin) -> FloatArray:
    """(N, 2) local east/north [m] to (N, 2) (lon_deg, lat_deg), GeoJSON order."""
    pts = np.asarray(points_m, dtype=np.float64).reshape(-1, 2)
    lat, lon, _ = pymap3d.enu2geodetic(
        pts[:, 0], pts[:, 1], np.zeros(len(pts)), origin.lat_deg, origin.lon_deg, origin.alt_m
    )
    return np.c_[np.asarray(lon), np.asarray(lat)]


def _write_csv(path: Path, header: Sequence[str], rows: Any) -> None:
    with path.open("w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh)
        writer.writerow(header)
        for row in rows:
            writer.writerow([f"{v:.6f}" if isinstance(v, float) else v for v in row])


def _feature(ring_lonlat: FloatArray, properties: dict[str, Any]) -> dict[str, Any]:
    return {
        "type": "Feature",
        "properties": properties,
        "geometry": {
            "type": "Polygon",
            "coordinates": [[[round(lon, 9), round(lat, 9)] for lon, lat in ring_lonlat]],
        },
    }


def _geojson(
    ring_lonlat: FloatArray,
    properties: dict[str, Any],
    band_lonlat: tuple[FloatArray | None, FloatArray] | None,
    band_sigmas: float,
) -> dict[str, Any]:
    features = [_feature(ring_lonlat, {"role": "estimate", **properties})]
    if band_lonlat is not None:
        inner, outer = band_lonlat
        k = f"{band_sigmas:g}-sigma"
        # which line the band is about, and how it was made: the estimate's words
        said = ("mission_name", "boundary_line", "band_description")
        common = {k: properties.get(k) for k in said} | {"band_sigmas": band_sigmas}
        if inner is not None:  # none where the band is wider than the region
            description = f"inner ring of the boundary's {k} band: the boundary runs outside it"
            features.append(
                _feature(inner, {"role": "band_inner", "description": description, **common})
            )
        description = f"outer ring of the boundary's {k} band: the boundary runs inside it"
        features.append(
            _feature(outer, {"role": "band_outer", "description": description, **common})
        )
    return {"type": "FeatureCollection", "features": features}


def _partial_geojson(
    line_lonlat: FloatArray, properties: dict[str, Any], *, closed: bool
) -> dict[str, Any]:
    coordinates = [[round(lon, 9), round(lat, 9)] for lon, lat in line_lonlat]
    feature = {
        "type": "Feature",
        "properties": {"role": "partial_boundary", "closed": closed, **properties},
        "geometry": {"type": "LineString", "coordinates": coordinates},
    }
    return {"type": "FeatureCollection", "features": [feature]}


def _kml(
    ring_lonlat: FloatArray,
    name: str,
    *,
    line: bool = False,
    properties: dict[str, Any] | None = None,
) -> str:
    """A KML document of one placemark: the closed region, or (``line``) an open line.

    ``properties`` (the GeoJSON's) go in the placemark's ExtendedData, and
    which line it is (``boundary_line``) in its description.
    """
    coords = " ".join(f"{lon:.9f},{lat:.9f},0" for lon, lat in ring_lonlat)
    description, data = _kml_data(properties or {})
    geometry = (
        f"<LineString><coordinates>{coords}</coordinates></LineString>"
        if line
        else "<Polygon><outerBoundaryIs><LinearRing><coordinates>"
        f"{coords}</coordinates></LinearRing></outerBoundaryIs></Polygon>"
    )
    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        '<kml xmlns="http://www.opengis.net/kml/2.2"><Document>'
        f"<name>{escape(name)}</name><Placemark><name>{escape(name)}</name>"
        f"{description}"
        "<Style><LineStyle><color>ff0000ff</color><width>2</width></LineStyle>"
        "<PolyStyle><color>400000ff</color></PolyStyle></Style>"
        f"{data}"
        f"{geometry}</Placemark></Document></kml>\n"
    )


def _kml_data(properties: dict[str, Any]) -> tuple[str, str]:
    """A placemark's description (which line it is) and ExtendedData (every property)."""
    if not properties:
        return "", ""
    said = "; threshold ".join(
        str(properties[k]) for k in ("boundary_line", "threshold_given") if properties.get(k)
    )
    data = "".join(
        f'<Data name="{escape(str(k))}"><value>{escape(str(v))}</value></Data>'
        for k, v in properties.items()
        if v is not None
    )
    return f"<description>{escape(said)}</description>", f"<ExtendedData>{data}</ExtendedData>"


def write_outputs(
    out_dir: str | Path,
    *,
    origin: Origin,
    summary: dict[str, Any],
    path: Sequence[tuple[float, float, float]],
    estimate_m: FloatArray | None,
    truth_m: FloatArray | None = None,
    field_grid: tuple[FloatArray, FloatArray, FloatArray] | None = None,
    field_label: str = "",
    reference_m: tuple[float, float] | None = None,
    start_m: tuple[float, float] | None = None,
    band_m: tuple[FloatArray | None, FloatArray] | None = None,
    partial: PartialBoundary | None = None,
    title: str = "Isoline mission",
    fence_m: FloatArray | None = None,
    home_m: tuple[float, float] | None = None,
    path_rows: Sequence[PathRow] | None = None,
    units: str = "counts",
    band_sigmas: float = 2.0,
    track_m: Sequence[tuple[float, float]] | None = None,
    visible_m: FloatArray | None = None,
    line_facts: LineFacts | None = None,
    cruise_speed_m_s: float = 1.0,
) -> list[Path]:
    """Write every output file into ``out_dir``; return the paths written.

    ``summary`` is written as :func:`as_written` makes it (version, site,
    threshold and units, ``evaluation``); the GeoJSON's properties are its
    plain values, never the evaluation. ``path_rows`` gives each reading of
    ``path`` its time [s, the autopilot's], UTC and height above home [m]
    for ``path_local.csv`` (empty where not known: offline there is no UTC).

    ``band_m`` is the estimate's uncertainty band as (inner, outer) rings,
    where the estimator gives one: written to ``boundary_band_local.csv``,
    as two more GeoJSON features (``role`` band_inner / band_outer), and
    drawn in ``mission.png``. ``partial`` is what was measured of a
    boundary where no closed estimate was made (no ``estimate_m``): written to
    ``boundary_partial_local.csv`` and, as a LineString, to
    ``boundary_partial.geojson`` and ``boundary_partial.kml`` (never the
    ``boundary.*`` files, which are always a closed region), drawn, and its
    length added to ``summary`` as
    ``partial_boundary_length_m``. ``fence_m`` (the geofence as a closed
    ring) and ``home_m`` (where the vehicle took off) are drawn where given:
    a flight that stops at the fence says why on the map. ``visible_m``, at
    field scale where the boundary is the ground's line, is the line the
    detector sees from its height: ``boundary_visible_local.csv``,
    ``boundary_visible.geojson`` and ``.kml`` (for comparison with maps drawn
    from the air, which are footprint-blurred), and drawn dashed.
    ``line_facts``
    (the mission's: its height and threshold) says in ``summary`` and the
    properties which line the boundary is (:func:`describe`).
    A closed boundary is also written as QGroundControl's ``boundary.plan``
    (:mod:`companion.qgc_plan`: a geofence inclusion polygon, home at
    ``home_m`` or the origin, the mission's ``cruise_speed_m_s``).
    """
    if line_facts is not None:
        describe(summary, line_facts, units, band_sigmas)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    p = out / "path_local.csv"
    _write_path(p, path, path_rows, origin)
    written.append(p)
    if partial is not None and estimate_m is None:
        summary["partial_boundary_length_m"] = partial.length_m
    record = as_written(summary, origin, units)
    if partial is not None and estimate_m is None:
        written.extend(_write_partial(out, partial, origin, _properties(record)))
    else:
        partial = None
    if estimate_m is not None:
        p = out / "boundary_local.csv"
        _write_csv(p, ["x_east_m", "y_north_m"], [(float(x), float(y)) for x, y in estimate_m])
        written.append(p)
        ring = local_to_wgs84(estimate_m, origin)
        props = _properties(record)
        band_lonlat = None
        if band_m is not None:
            inner, outer = band_m
            inner_lonlat = None if inner is None else local_to_wgs84(inner, origin)
            band_lonlat = (inner_lonlat, local_to_wgs84(outer, origin))
            p = out / "boundary_band_local.csv"
            _write_csv(
                p,
                ["ring", "x_east_m", "y_north_m"],
                [("inner", float(x), float(y)) for x, y in ([] if inner is None else inner)]
                + [("outer", float(x), float(y)) for x, y in outer],
            )
            written.append(p)
        p = out / "boundary.geojson"
        geo = _geojson(ring, props, band_lonlat, band_sigmas)
        p.write_text(json.dumps(geo, indent=1) + "\n", encoding="utf-8")
        written.append(p)
        p = out / "boundary.kml"
        p.write_text(_kml(ring, title, properties=props), encoding="utf-8")
        written.append(p)
        p = out / "boundary.plan"
        home = local_to_wgs84(np.array([home_m or (0.0, 0.0)]), origin)[0]
        plan = qgc_plan(
            ring,
            home_lat_lon_alt=(home[1], home[0], origin.alt_m),
            cruise_speed_m_s=cruise_speed_m_s,
        )
        p.write_text(json.dumps(plan, indent=1) + "\n", encoding="utf-8")
        written.append(p)
        if visible_m is not None:
            written.extend(_write_visible(out, visible_m, origin, record, title, line_facts))
    p = out / "summary.json"
    p.write_text(json.dumps(record, indent=2, sort_keys=True) + "\n", encoding="utf-8")
    written.append(p)
    p = out / "mission.png"
    plot_mission(
        p,
        path=path,
        track_m=track_m,
        estimate_m=estimate_m,
        truth_m=truth_m,
        field_grid=field_grid,
        field_label=field_label,
        units=units,
        reference_m=reference_m,
        start_m=start_m,
        band_m=band_m,
        partial=partial,
        title=title,
        summary=summary,
        fence_m=fence_m,
        home_m=home_m,
        visible_m=visible_m if estimate_m is not None else None,
    )
    written.append(p)
    return written


def _write_visible(
    out: Path,
    visible_m: FloatArray,
    origin: Origin,
    record: dict[str, Any],
    title: str,
    facts: LineFacts | None,
) -> list[Path]:
    """The line seen from the flight's height, beside the ground's: CSV, GeoJSON, KML."""
    p_csv = out / "boundary_visible_local.csv"
    _write_csv(p_csv, ["x_east_m", "y_north_m"], [(float(x), float(y)) for x, y in visible_m])
    ring = local_to_wgs84(visible_m, origin)
    seen = (
        "the line the detector sees from the air"
        if facts is None  # the loop's own line, named as the crew's files name it
        else line_description(dataclasses.replace(facts, estimate_from=None))
    )
    props = {
        "role": "visible",
        "mission_name": record.get("mission_name"),
        "boundary_line": seen,
        "description": f"{seen}; the boundary handed over, boundary.geojson, is the ground's line",
    }
    p_geo = out / "boundary_visible.geojson"
    collection = {"type": "FeatureCollection", "features": [_feature(ring, props)]}
    p_geo.write_text(json.dumps(collection, indent=1) + "\n", encoding="utf-8")
    p_kml = out / "boundary_visible.kml"
    p_kml.write_text(_kml(ring, f"{title}: the line seen from the air"), encoding="utf-8")
    return [p_csv, p_geo, p_kml]


def _write_path(
    p: Path,
    path: Sequence[tuple[float, float, float]],
    rows: Sequence[PathRow] | None,
    origin: Origin,
) -> None:
    """``path_local.csv``: each reading's time, UTC, place (local and WGS84), height, value."""
    xy = np.array([(x, y) for x, y, _ in path], dtype=np.float64).reshape(-1, 2)
    lonlat = local_to_wgs84(xy, origin)
    meta: Sequence[PathRow] = rows if rows is not None else [(None, "", None)] * len(path)
    _write_csv(
        p,
        ["t_s", "utc", "x_east_m", "y_north_m", "lat_deg", "lon_deg", "height_m", "reading"],
        [
            (
                "" if t is None else float(t),
                utc,
                float(x),
                float(y),
                f"{lat:.8f}",
                f"{lon:.8f}",
                "" if height is None else float(height),
                float(value),
            )
            for (x, y, value), (lon, lat), (t, utc, height) in zip(path, lonlat, meta, strict=True)
        ],
    )


def _write_partial(
    out: Path, partial: PartialBoundary, origin: Origin, props: dict[str, Any]
) -> list[Path]:
    """``boundary_partial_local.csv``, ``boundary_partial.geojson`` and ``boundary_partial.kml``."""
    half = partial.half_width_m
    p_csv = out / "boundary_partial_local.csv"
    _write_csv(
        p_csv,
        ["x_east_m", "y_north_m", "band_half_width_m"],
        [
            (float(x), float(y), "" if half is None else float(half[i]))
            for i, (x, y) in enumerate(partial.line_m)
        ],
    )
    line = partial.line_m
    closed = len(line) > 2 and float(np.hypot(*(line[-1] - line[0]))) < 1e-6  # [m]
    lonlat = local_to_wgs84(line, origin)
    p_geo = out / "boundary_partial.geojson"
    geo = _partial_geojson(lonlat, props, closed=closed)
    p_geo.write_text(json.dumps(geo, indent=1) + "\n", encoding="utf-8")
    p_kml = out / "boundary_partial.kml"
    kml = _kml(lonlat, "boundary measured (not closed)", line=True, properties=props)
    p_kml.write_text(kml, encoding="utf-8")
    return [p_csv, p_geo, p_kml]


def title_lines(title: str, summary: dict[str, Any]) -> list[str]:
    """``mission.png``'s title: the mission, its figures, and why it ended if not done.

    >>> title_lines("demo.yaml", {"samples": 21, "status": "tracking",
    ...     "outcome": "aborted", "failsafe": "autopilot_failsafe: GPS lost (now AUTO.LAND)"})
    ['demo.yaml', '21 samples, tracking', 'ABORTED: autopilot_failsafe: GPS lost (now AUTO.LAND)']
    """
    lines = [title]
    facts = []
    if "hausdorff_m" in summary:
        facts.append(f"Hausdorff {summary['hausdorff_m']:.3f} m")
    if "boundary_area_m2" in summary:
        facts.append(f"area {summary['boundary_area_m2']:.1f} m²")
    if "path_length_m" in summary:
        facts.append(f"path {summary['path_length_m']:.1f} m")
    if "samples" in summary:
        facts.append(f"{summary['samples']} samples")
    if summary.get("status") is not None:  # None: the tracker never started
        facts.append(str(summary["status"]))
    if facts:
        lines.append(", ".join(facts))
    if "partial_boundary_length_m" in summary and summary.get("estimate_note"):
        lines.extend(textwrap.wrap(f"no closed boundary: {summary['estimate_note']}", 80))
    if summary.get("position_accuracy_m") and "band_field_half_width_mean_m" in summary:
        lines.append(
            f"band includes the autopilot's position accuracy "
            f"({summary['position_accuracy_m']:.2f} m)"
        )
    outcome = summary.get("outcome")
    if outcome not in (None, "done"):
        why = summary.get("failsafe") or summary.get("message")
        ended = f"{str(outcome).upper()}: {why}" if why else str(outcome).upper()
        lines.extend(textwrap.wrap(ended, 80))
    return lines


def plot_mission(
    png: Path,
    *,
    path: Sequence[tuple[float, float, float]],
    estimate_m: FloatArray | None,
    truth_m: FloatArray | None,
    field_grid: tuple[FloatArray, FloatArray, FloatArray] | None,
    reference_m: tuple[float, float] | None,
    start_m: tuple[float, float] | None,
    title: str,
    summary: dict[str, Any],
    band_m: tuple[FloatArray | None, FloatArray] | None = None,
    partial: PartialBoundary | None = None,
    fence_m: FloatArray | None = None,
    home_m: tuple[float, float] | None = None,
    track_m: Sequence[tuple[float, float]] | None = None,
    field_label: str = "",
    units: str = "counts",
    visible_m: FloatArray | None = None,
) -> None:
    """The field's contours, the truth, the visited points by reading, the estimate, the fence.

    ``track_m``, the vehicle's own positions over the flight (a MAVLink
    flight's), is drawn under the readings: where a flight went that took
    none (a transit that never arrived) is on the map too. A row of NaN
    breaks the line (a mission flown in parts: no flight joins them).
    """
    fig, ax = plt.subplots(figsize=(7.5, 6.5), dpi=110)
    track = np.asarray(track_m if track_m is not None else [], dtype=float).reshape(-1, 2)
    if len(track) > 1:
        ax.plot(track[:, 0], track[:, 1], color="#777", lw=0.7, alpha=0.7, label="vehicle track")
    if fence_m is not None:
        ax.plot(fence_m[:, 0], fence_m[:, 1], color="#b00", lw=1.2, ls="-.", label="geofence")
    if home_m is not None:
        ax.plot(*home_m, marker="^", color="k", ms=9, ls="none", label="home")
    if field_grid is not None:
        xs, ys, z = field_grid
        cs = ax.contour(xs, ys, z, levels=10, colors="#9ab", linewidths=0.6)
        ax.clabel(cs, fontsize=6, fmt="%.3g")
        if field_label:  # what the grey lines are: the map under the flight, in its units
            ax.plot([], [], color="#9ab", lw=0.6, label=field_label)
    if truth_m is not None:
        ax.plot(truth_m[:, 0], truth_m[:, 1], color="#1f4e9c", lw=2.0, label="ground truth")
    pts = np.asarray([(x, y) for x, y, _ in path]).reshape(-1, 2)
    looks = summary.get("second_look", {}).get("stretches", [])
    looks_from = min([x["first_reading"] for x in looks if "first_reading" in x] or [len(pts)])
    if len(pts):
        loop = pts[: looks_from + 1]
        ax.plot(loop[:, 0], loop[:, 1], color="#c44", lw=0.5, alpha=0.5)
    if looks_from < len(pts):  # the second looks: the way there and the stretch re-flown
        after = pts[looks_from:]
        ax.plot(
            after[:, 0], after[:, 1], color="#e07b00", lw=1.1, ls="--", zorder=3.5,
            label="second looks",
        )  # fmt: skip
        for n, look in enumerate(looks, start=1):
            ax.annotate(
                f"look {n}", look["centre_m"], fontsize=7, color="#e07b00", weight="bold",
                xytext=(6, 6), textcoords="offset points", zorder=4,
            )  # fmt: skip
    if len(pts):
        sc = ax.scatter(
            pts[:, 0], pts[:, 1], c=[v for _, _, v in path], s=10, cmap="inferno", zorder=3
        )
        fig.colorbar(sc, ax=ax, shrink=0.8, label=f"reading [{units}]")
    if band_m is not None:
        inner, outer = band_m
        # one patch with a hole: the outer ring, then the inner one reversed
        vertices = outer if inner is None else np.vstack([outer, inner[::-1]])
        codes = np.full(len(vertices), MplPath.LINETO)
        codes[0] = codes[len(outer) % len(vertices)] = MplPath.MOVETO
        band = PathPatch(MplPath(vertices, codes), color="#1a9c3a", alpha=0.2, lw=0)
        band.set_label("2-sigma band")
        ax.add_patch(band)
        for edge in (outer, inner):
            if edge is not None:
                ax.plot(edge[:, 0], edge[:, 1], color="#1a9c3a", lw=0.6, ls="--")
    if visible_m is not None:  # the ground's line is the estimate; this, the line seen
        ax.plot(
            visible_m[:, 0], visible_m[:, 1], color="#7b3fa0", lw=1.4, ls="--", zorder=3.6,
            label="the line seen from the air",
        )  # fmt: skip
    if estimate_m is not None:
        label = "estimate" if visible_m is None else "estimate: the ground's line"
        ax.plot(estimate_m[:, 0], estimate_m[:, 1], color="#1a9c3a", lw=2.0, label=label)
    if partial is not None:
        _plot_partial(ax, partial)
    if reference_m is not None:
        ax.plot(*reference_m, marker="+", color="k", ms=12, mew=2, ls="none", label="O_ref")
    if start_m is not None:
        ax.plot(*start_m, marker="o", mfc="none", color="k", ms=9, ls="none", label="start x0")
    ax.set_title("\n".join(title_lines(title, summary)), fontsize=10)
    ax.set_xlabel("x east [m]")
    ax.set_ylabel("y north [m]")
    ax.set_aspect("equal")
    ax.grid(True, lw=0.3, alpha=0.5)
    # under the map, where it hides none of the flight (a corner of it held a plume's end)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=4, fontsize=7, frameon=False)
    if len(pts) or len(track) > 1:
        # the flight, the truth and home in view; the fence where it is near them
        span = np.vstack(
            [pts, track[np.isfinite(track).all(axis=1)]]  # a NaN row: a gap between parts
            + ([truth_m] if truth_m is not None else [])
            + ([np.asarray(home_m, dtype=float)[None, :]] if home_m is not None else [])
        )
        pad = max(0.6, 0.05 * float(np.ptp(span, axis=0).max()))
        ax.set_xlim(span[:, 0].min() - pad, span[:, 0].max() + pad)
        ax.set_ylim(span[:, 1].min() - pad, span[:, 1].max() + pad)
    fig.tight_layout()
    fig.savefig(png, bbox_inches="tight", pad_inches=0.1)  # the legend under the map too
    plt.close(fig)


def _plot_partial(ax: Any, partial: PartialBoundary) -> None:
    """The boundary measured where none closed, and its band as two thin lines."""
    line = partial.line_m
    ax.plot(
        line[:, 0], line[:, 1], color="#1a9c3a", lw=2.0, ls=(0, (4, 2)),
        label="boundary measured (not closed)",
    )  # fmt: skip
    if partial.half_width_m is None or len(line) < 3:
        return
    tangent = np.gradient(line, axis=0)
    normal = np.c_[-tangent[:, 1], tangent[:, 0]]
    normal /= np.maximum(np.hypot(*normal.T), 1e-12)[:, None]
    for side, label in ((-1.0, "2-sigma band"), (1.0, None)):
        edge = line + side * partial.half_width_m[:, None] * normal
        ax.plot(edge[:, 0], edge[:, 1], color="#1a9c3a", lw=0.6, ls="--", label=label)
