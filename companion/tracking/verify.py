"""Is a closed boundary believable? The checks a loop passes before it is called closed.

A tracker that says "closed" has only come back near where it began. That
is not proof that it went round the region: through MAVLink on paper scene
1 the follower has closed a figure-eight after 9 m of an 18 m boundary, and
a loop that cut across a lobe has drawn the region a lobe short (issue 19).
Each check here is a property every correct boundary has, tested on what
the flight itself measured, so that none needs the ground truth:

============================  ==================================================
check                         a correct loop's boundary ...
============================  ==================================================
``simple``                    is a valid polygon whose ring never crosses itself
``counter_clockwise``         runs counter-clockwise, the region on its left
``band_nested``               has its band's inner ring inside it and the outer
                              ring round it, neither crossing itself
``area_in_band``              encloses an area between its band rings' areas
``winds_once``                is gone round by the loop the vehicle flew: the
                              track, closed, winds at least once round most of
                              its area (``WOUND_FRACTION``)
``path_covers_perimeter``     is no longer than the path flown to draw it
``coverage``                  rests on readings all the way round: no stretch
                              longer than ``gap_limit_m`` is further than
                              ``cover_m`` from a boundary point measured
``follows_loop``              runs where the loop flew: at least half the
                              closing loop's readings are within ``cover_m``
                              of it (``FOLLOWED_FRACTION``)
============================  ==================================================

The first four judge a polygon alone and apply to every boundary written,
the lawnmower's map included; the last four judge a loop against what it
flew and apply to the trackers that go round (the contour follower and the
paper's polar trackers). Pure: no I/O, no clock.

>>> import numpy as np
>>> t = np.linspace(0.0, 2 * np.pi, 201)
>>> circle = np.c_[np.cos(t), np.sin(t)]
>>> verdict = verify(circle, 0.9 * circle, 1.1 * circle, loop_m=1.05 * circle,
...                  boundary_points_m=circle[:-1], gap_limit_m=1.0, cover_m=0.2)
>>> verdict.passed
True
>>> bow_tie = np.array([(0, 0), (1, 1), (1, 0), (0, 1), (0, 0)], dtype=float)
>>> [c.name for c in verify(bow_tie).failed]
['simple', 'counter_clockwise']
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray
from shapely.geometry import LinearRing, Polygon

from companion.estimation import resample_ring, signed_area
from companion.evaluation import path_length_m
from companion.tracking.records import TrackerState

if TYPE_CHECKING:
    from companion.tracking.base import BoundaryEstimate, PartialBoundary, Tracker

__all__ = [
    "Check",
    "Verdict",
    "clean_band",
    "judge_estimate",
    "judged_estimate",
    "loop_checks",
    "outcome_label",
    "polygon_checks",
    "quality_record",
    "verify",
    "winding_numbers",
    "wound_fraction",
    "written_band",
]

FloatArray = NDArray[np.float64]
COVER_SAMPLES = 400  # the ring is judged for coverage at this many even points
WOUND_FRACTION = 0.5  # "winds_once": the loop winds round at least this share of the region
WOUND_SAMPLES = 2000  # ... judged at about this many points inside it
WINDING_CHUNK_ELEMENTS = 1_000_000  # points x path segments at once in winding_numbers
FOLLOWED_FRACTION = 0.5  # "follows_loop": this share of the loop's readings lie near the ring


@dataclass(frozen=True)
class Check:
    """One property of a boundary, and whether it held, with the figures that decided it."""

    name: str
    passed: bool
    detail: str


@dataclass(frozen=True)
class Verdict:
    """Every check made of one boundary."""

    checks: tuple[Check, ...]

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.checks)

    @property
    def failed(self) -> list[Check]:
        return [c for c in self.checks if not c.passed]

    def describe(self) -> str:
        """The failed checks, one clause each (empty when every check passed)."""
        return "; ".join(f"{c.name}: {c.detail}" for c in self.failed)

    def as_dict(self) -> dict[str, Any]:
        """For summary.json: ``{"verdict": "pass"|"fail", "checks": {name: "pass"|"fail"},
        "details": {name: sentence}}``."""
        return {
            "verdict": "pass" if self.passed else "fail",
            "checks": {c.name: "pass" if c.passed else "fail" for c in self.checks},
            "details": {c.name: c.detail for c in self.checks},
        }


def _open(ring_m: ArrayLike) -> FloatArray:
    p = np.asarray(ring_m, dtype=np.float64)
    return p[:-1] if len(p) > 1 and np.allclose(p[0], p[-1]) else p


def _is_simple_ring(ring_m: ArrayLike) -> bool:
    p = _open(ring_m)
    if len(p) < 3 or not np.isfinite(p).all():
        return False
    return bool(LinearRing(p).is_simple and Polygon(p).is_valid)


def polygon_checks(
    ring_m: ArrayLike, inner_m: ArrayLike | None = None, outer_m: ArrayLike | None = None
) -> list[Check]:
    """``simple``, ``counter_clockwise``, and with a band ``band_nested`` and ``area_in_band``."""
    ring = np.asarray(ring_m, dtype=np.float64)
    simple = _is_simple_ring(ring)
    checks = [
        Check(
            "simple",
            simple,
            "a simple closed curve" if simple else "the ring crosses itself or is degenerate",
        )
    ]
    area = signed_area(ring)
    checks.append(
        Check(
            "counter_clockwise",
            area > 0.0,
            f"signed area {area:.3g} m^2" + ("" if area > 0 else ": not counter-clockwise"),
        )
    )
    if inner_m is None or outer_m is None:
        return checks
    inner, outer = np.asarray(inner_m, dtype=np.float64), np.asarray(outer_m, dtype=np.float64)
    nested, why = False, ""
    if not simple:
        why = "the estimate is not a simple polygon"
    elif not _is_simple_ring(inner):
        why = "the inner ring crosses itself"
    elif not _is_simple_ring(outer):
        why = "the outer ring crosses itself"
    else:
        p_in, p_ring, p_out = Polygon(_open(inner)), Polygon(_open(ring)), Polygon(_open(outer))
        # a hair of tolerance: a band of zero width at a point touches the ring there
        slack = 1e-6 * math.sqrt(max(abs(area), 1e-12))
        nested = bool(p_ring.buffer(slack).contains(p_in) and p_out.buffer(slack).contains(p_ring))
        why = "inner inside the estimate inside outer" if nested else "the rings are not nested"
    checks.append(Check("band_nested", nested, why))
    inner_area, outer_area = abs(signed_area(inner)), abs(signed_area(outer))
    inside = inner_area <= abs(area) <= outer_area and area > 0.0
    checks.append(
        Check(
            "area_in_band",
            inside,
            f"area {area:.3g} m^2, band {inner_area:.3g}-{outer_area:.3g} m^2",
        )
    )
    return checks


def winding_numbers(path_m: ArrayLike, points_m: ArrayLike) -> NDArray[np.int64]:
    """How many times the closed ``path_m`` (last point joined to the first) turns round each point.

    Counter-clockwise counts +1; ``points_m`` is (M, 2), the answer (M,).

    >>> square = [(1, 0), (0, 1), (-1, 0), (0, -1)]
    >>> winding_numbers(square, [(0, 0), (5, 0)]).tolist()
    [1, 0]
    """
    path = np.asarray(path_m, dtype=np.float64)
    closed = np.vstack([path, path[:1]])
    points = np.asarray(points_m, dtype=np.float64).reshape(-1, 2)
    out = np.empty(len(points), dtype=np.int64)
    # a few (points, path) arrays at once: in chunks of points, so that a long loop
    # (8,000 readings against 2,000 points took 650 MB) costs time, not memory
    chunk = max(1, WINDING_CHUNK_ELEMENTS // len(closed))
    for start in range(0, len(points), chunk):
        offsets = closed[None, :, :] - points[start : start + chunk, None]
        angles = np.arctan2(offsets[..., 1], offsets[..., 0])  # (points, path)
        turns = (np.diff(angles, axis=1) + math.pi) % (2 * math.pi) - math.pi
        out[start : start + chunk] = np.rint(turns.sum(axis=1) / (2 * math.pi))
    return out


def wound_fraction(path_m: ArrayLike, ring_m: ArrayLike, samples: int = WOUND_SAMPLES) -> float:
    """The share of the ring's area that the closed ``path_m`` winds round at least once.

    Judged at about ``samples`` points of a grid inside the ring (shapely
    makes a ring that crosses itself valid first). A loop round the region,
    weaving either side of its boundary, winds round nearly all of it; one
    that came back to its start without going round, little of it. One
    point alone would not do: a weaving loop round a clover can pass inside
    one lobe early and round it later, and wind 0 times round its middle.

    >>> t = np.linspace(0.0, 2 * np.pi, 201)
    >>> circle = np.c_[np.cos(t), np.sin(t)]
    >>> round(wound_fraction(1.1 * circle, circle), 2)
    1.0
    >>> round(wound_fraction(0.5 * circle, circle), 2)
    0.25
    """
    polygon = _largest_polygon(shapely.make_valid(Polygon(_open(ring_m))))
    if polygon is None:
        return 0.0
    x0, y0, x1, y1 = polygon.bounds
    step = math.sqrt((x1 - x0) * (y1 - y0) / samples)
    xs, ys = np.meshgrid(np.arange(x0 + step / 2, x1, step), np.arange(y0 + step / 2, y1, step))
    inside = shapely.contains_xy(polygon, xs.ravel(), ys.ravel())
    points = np.c_[xs.ravel()[inside], ys.ravel()[inside]]
    if len(points) == 0:
        return 0.0
    return float(np.mean(winding_numbers(path_m, points) >= 1))


def _longest_gap_m(ring_m: FloatArray, points_m: FloatArray, cover_m: float) -> float:
    """The longest stretch of the ring [m] further than ``cover_m`` from every point."""
    even = resample_ring(ring_m, COVER_SAMPLES)[:-1]
    spacing = path_length_m(np.vstack([even, even[:1]])) / len(even)
    if len(points_m) == 0:
        return spacing * len(even)
    nearest = np.full(len(even), np.inf)
    for chunk in np.array_split(points_m, max(1, len(points_m) // 2000 + 1)):
        d = np.hypot(*(even[:, None, :] - chunk[None, :, :]).transpose(2, 0, 1))
        nearest = np.minimum(nearest, d.min(axis=1))
    uncovered = nearest > cover_m
    if uncovered.all():
        return spacing * len(even)
    # the longest run of uncovered samples, round the ring: start the count after a covered one
    rolled = np.roll(uncovered, -int(np.argmin(uncovered)))
    longest = run = 0
    for u in rolled:
        run = run + 1 if u else 0
        longest = max(longest, run)
    return spacing * longest


def loop_checks(
    ring_m: ArrayLike,
    *,
    loop_m: ArrayLike,
    boundary_points_m: ArrayLike,
    gap_limit_m: float,
    cover_m: float,
    closing_loop_m: ArrayLike | None = None,
) -> list[Check]:
    """``winds_once``, ``path_covers_perimeter``, ``coverage`` and ``follows_loop``.

    ``loop_m`` is the vehicle's track round the region (N, 2) [m], in flight
    order; ``boundary_points_m`` the points the estimate rests on (the
    readings placed on the level set, or the polar trackers' explored points);
    ``closing_loop_m`` the readings of the loop that closed (``loop_m`` if
    None), without the second looks that followed it. ``coverage`` asks that
    the ring have readings near it all the way round; ``follows_loop`` the
    converse, that the loop's readings lie near the ring: a field model of
    readings placed by a drifting position can close its level set round a
    small region the loop flew past, whose every point has a reading near it
    (0.3 m^2 of a 7.6 m^2 region, on a 0.5 m GNSS), and only the loop, most
    of it metres away, says it is not the boundary that was followed.
    """
    ring = np.asarray(ring_m, dtype=np.float64)
    loop = np.asarray(loop_m, dtype=np.float64)
    points = np.asarray(boundary_points_m, dtype=np.float64).reshape(-1, 2)
    checks = []
    wound = wound_fraction(loop, ring) if len(loop) >= 3 else 0.0
    checks.append(
        Check(
            "winds_once",
            wound >= WOUND_FRACTION,
            f"the track winds at least once round {100 * wound:.0f} % of the region "
            f"(at least {100 * WOUND_FRACTION:.0f} %)",
        )
    )
    flown_m, perimeter_m = path_length_m(loop), path_length_m(ring)
    checks.append(
        Check(
            "path_covers_perimeter",
            flown_m >= perimeter_m,
            f"path flown {flown_m:.3g} m, perimeter {perimeter_m:.3g} m",
        )
    )
    gap_m = _longest_gap_m(ring, points, cover_m)
    checks.append(
        Check(
            "coverage",
            gap_m <= gap_limit_m,
            f"longest stretch with no boundary reading within {cover_m:.2g} m: "
            f"{gap_m:.3g} m (limit {gap_limit_m:.3g} m)",
        )
    )
    closing = loop if closing_loop_m is None else np.asarray(closing_loop_m, dtype=np.float64)
    near = _near_fraction(ring, closing.reshape(-1, 2), cover_m)
    checks.append(
        Check(
            "follows_loop",
            near >= FOLLOWED_FRACTION,
            f"{100 * near:.0f} % of the loop's readings within {cover_m:.2g} m of it "
            f"(at least {100 * FOLLOWED_FRACTION:.0f} %)",
        )
    )
    return checks


def _near_fraction(ring_m: FloatArray, points_m: FloatArray, within_m: float) -> float:
    """The share of ``points_m`` within ``within_m`` of the ring's line (1 with none)."""
    if len(points_m) == 0 or math.isinf(within_m):
        return 1.0
    line = LinearRing(_open(ring_m))
    distances = shapely.distance(line, shapely.points(points_m))
    return float(np.mean(distances <= within_m))


def verify(
    ring_m: ArrayLike,
    inner_m: ArrayLike | None = None,
    outer_m: ArrayLike | None = None,
    *,
    loop_m: ArrayLike | None = None,
    boundary_points_m: ArrayLike | None = None,
    gap_limit_m: float = math.inf,
    cover_m: float = math.inf,
) -> Verdict:
    """Every check that applies: the polygon's always, the loop's when ``loop_m`` is given."""
    checks = polygon_checks(ring_m, inner_m, outer_m)
    if loop_m is not None:
        checks += loop_checks(
            ring_m,
            loop_m=loop_m,
            boundary_points_m=np.zeros((0, 2)) if boundary_points_m is None else boundary_points_m,
            gap_limit_m=gap_limit_m,
            cover_m=cover_m,
        )
    return Verdict(tuple(checks))


def _largest_polygon(geometry: Any) -> Polygon | None:
    parts = [g for g in getattr(geometry, "geoms", [geometry]) if isinstance(g, Polygon)]
    parts = [g for g in parts if g.area > 0.0]
    return max(parts, key=lambda g: g.area) if parts else None


def _ring_of(polygon: Polygon) -> FloatArray:
    """The polygon's outer ring (K, 2), counter-clockwise, first point repeated last."""
    ring = np.asarray(polygon.exterior.coords, dtype=np.float64)
    return ring if signed_area(ring) > 0 else ring[::-1].copy()


def clean_band(
    ring_m: ArrayLike, inner_m: ArrayLike, outer_m: ArrayLike
) -> tuple[FloatArray | None, FloatArray]:
    """The band's rings as a GIS can read them: simple, and nested round the estimate.

    The band's rings are the estimate moved in and out along its normals by
    the half-width at each point. Where the boundary bends tighter than the
    band is wide, that offset folds over itself (a "swallowtail": the outer
    ring in a bay, the inner round a tight lobe), and the rings cross
    themselves. The band is the region within the half-width of the
    estimate; its outer edge is the outer offset's largest simple part joined
    with the estimate's region, its inner edge the inner offset's largest
    simple part within it. Returns ``(inner, outer)``; ``inner`` is None where
    the band is wider than the region itself. An estimate that is not a simple
    polygon is returned unchanged (:func:`polygon_checks` fails it).
    """
    ring = np.asarray(ring_m, dtype=np.float64)
    inner, outer = np.asarray(inner_m, dtype=np.float64), np.asarray(outer_m, dtype=np.float64)
    if not _is_simple_ring(ring):
        return inner, outer
    region = Polygon(_open(ring))
    grown = _largest_polygon(shapely.make_valid(Polygon(_open(outer))).union(region))
    shrunk = _largest_polygon(shapely.make_valid(Polygon(_open(inner))).intersection(region))
    return (None if shrunk is None else _ring_of(shrunk)), _ring_of(grown or region)


def written_band(estimate: BoundaryEstimate) -> BoundaryEstimate:
    """``estimate`` with its band's rings as they are written (:func:`clean_band`).

    The rings no longer match the ring point for point: take the band's
    half-width (:meth:`BoundaryEstimate.half_width_m`) before.
    """
    from companion.tracking.base import BoundaryEstimate

    if estimate.inner_m is None or estimate.outer_m is None:
        return estimate
    return BoundaryEstimate(
        estimate.ring_m, *clean_band(estimate.ring_m, estimate.inner_m, estimate.outer_m)
    )


def judge_estimate(
    tracker: Tracker, estimate: BoundaryEstimate, *, widen_by_m: float = 0.0
) -> tuple[BoundaryEstimate, Verdict]:
    """The estimate as it is written, and its verdict.

    The band is widened by ``widen_by_m`` (the vehicle's position accuracy:
    :meth:`BoundaryEstimate.widened`) and cleaned (:func:`clean_band`); the
    polygon checks judge the rings as written, and the tracker's own
    ``loop_checks`` judge its loop against the ring.
    """
    written = written_band(estimate.widened(widen_by_m))
    inner, outer = written.inner_m, written.outer_m
    if inner is None and outer is not None:
        checks = [*polygon_checks(written.ring_m), _no_inner_ring(written.ring_m, outer)]
    else:
        checks = polygon_checks(written.ring_m, inner, outer)
    checks += tracker.loop_checks(written.ring_m)
    return written, Verdict(tuple(checks))


def _no_inner_ring(ring_m: FloatArray, outer_m: FloatArray) -> Check:
    """``band_nested`` where the band is wider than the region: the outer ring round it."""
    if not (_is_simple_ring(ring_m) and _is_simple_ring(outer_m)):
        return Check("band_nested", False, "a ring crosses itself")
    around = bool(Polygon(_open(outer_m)).buffer(1e-9).contains(Polygon(_open(ring_m))))
    return Check(
        "band_nested",
        around,
        "the band is wider than the region (no inner ring); the outer ring is round it"
        if around
        else "the outer ring is not round the estimate",
    )


def judged_estimate(
    tracker: Tracker, found: BoundaryEstimate | None, *, widen_by_m: float = 0.0
) -> tuple[BoundaryEstimate | None, dict[str, Any] | None, PartialBoundary | None]:
    """``found`` if it passes its checks (:func:`judge_estimate`, its band widened by
    ``widen_by_m`` as it is written), the ``quality`` record, and the partial line where
    there is no boundary: the tracker's, or for a closed loop that failed, its boundary
    points."""
    from companion.tracking.base import PartialBoundary

    verdict = None
    if found is not None:
        verdict = judge_estimate(tracker, found, widen_by_m=widen_by_m)[1]
        if not verdict.passed:
            found = None
    partial = tracker.partial_boundary() if found is None else None
    if partial is None and verdict is not None and not verdict.passed:
        points = tracker.boundary_points()
        partial = PartialBoundary(points) if len(points) >= 2 else None
    return found, quality_record(tracker, verdict), partial


def quality_record(tracker: Tracker, verdict: Verdict | None) -> dict[str, Any] | None:
    """summary.json's ``quality``: the written boundary's checks, and the closures not believed.

    ``verdict`` is the estimate's (:func:`judge_estimate`); a tracker that
    gave up after its closures failed (status ``suspect``) has none, and the
    last failed closure's checks stand instead. None where there was nothing
    to judge (no estimate, no closure).
    """
    false: list[dict[str, Any]] = list(getattr(tracker, "false_closures", []))
    if verdict is None:
        verdict = getattr(tracker, "last_false_verdict", None)
    if verdict is None:
        return None
    out = verdict.as_dict()
    if false:
        out["false_closures"] = false
    return out


def outcome_label(
    state: TrackerState | None,
    quality: dict[str, Any] | None,
    *,
    closed_boundary: bool,
    aborted: bool = False,
) -> str:
    """What a crew is told of a flight, a simulation or a replay.

    ``done`` only with a closed boundary that passed its checks; ``aborted``
    after a failsafe; ``suspect`` when the loop closed but failed its checks;
    ``no_region`` when the tracker found no region; ``incomplete`` when the
    loop ended without closing (its budget, a lost boundary).
    """
    if aborted:
        return "aborted"
    if state is TrackerState.SUSPECT or (quality or {}).get("verdict") == "fail":
        return "suspect"
    if state is TrackerState.NO_REGION:
        return "no_region"
    return "done" if closed_boundary else "incomplete"
