"""The ground's line from the air (issue 33): the ground model against the line the detector sees.

    python benchmarks/ground_model.py [--missions missions/field-hotspot.yaml ...] [--starts 10]
                                      [--spacings 20 40] [--json F]

For each field mission, offline, with the mission's aerial detector and its
Poisson counts:

- the follower from ``--starts`` starts evenly round the ground's line: the
  line it flew round (the visible line's, ``visible_m``) against the ground's
  line, the boundary it handed over (since session 23 the ground model's,
  after the ground survey) and its band's coverage, and the ground model
  (`companion.tracking.ground`) fitted here to every reading of the flight:
  its level set at the crew's threshold and its band's coverage;
- the lawnmower over the crew's box (the region's bounding box plus 25 % a
  side) at each of ``--spacings``: its kriged map's line of the readings, and
  the boundary it hands over, the ground model's (`LawnmowerTracker` with its
  `GroundView`): the baseline whose readings cover the region.

Every Hausdorff distance is to the ground's line, over the region's
equivalent radius R_eq; "footprint" is the exact visible isoline's against
the ground's (what a perfect follower of the readings would hand over).
Printed: a table a mission; ``--json`` writes every row.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from field_lawnmower import crews_survey  # noqa: E402
from field_scale import starts_round  # noqa: E402

from companion.config import MissionFile, load_mission  # noqa: E402
from companion.estimation import signed_area  # noqa: E402
from companion.evaluation import hausdorff_m  # noqa: E402
from companion.simulation import band_coverage, mission_field, simulate, truth_rings  # noqa: E402
from companion.tracking.base import make_tracker  # noqa: E402
from companion.tracking.ground import DetectorKernel, GroundEstimate, fit_ground  # noqa: E402
from companion.tracking.lawnmower import LawnmowerTracker  # noqa: E402


def kernel_of(mission: MissionFile) -> DetectorKernel:
    cal = mission.sensor.calibration
    assert cal is not None, "a dose-rate mission has a calibration"
    return DetectorKernel(
        cal.cps_per_uSv_h, cal.background_cps, cal.air_attenuation_per_m, mission.mission.altitude_m
    )


def ground_fit(
    mission: MissionFile,
    path: list[tuple[float, float, float]],
    near: np.ndarray,
    truth: np.ndarray,
) -> dict[str, Any]:
    """The ground model of ``path``'s readings, scored against ``truth``."""
    kernel = kernel_of(mission)
    xyz = np.asarray(path, dtype=np.float64)
    threshold = mission.mission.threshold.uSv_h  # type: ignore[union-attr]
    t0 = time.perf_counter()
    model = fit_ground(
        kernel, xyz[:, :2], xyz[:, 2], mission.sensor.counts_per_unit,
        scale_m=float(mission.mission.scale_m or 100.0),
    )  # fmt: skip
    estimate = GroundEstimate.of(model, threshold, near, margin_m=kernel.radius_m(0.9), cell_m=5.0)
    row: dict[str, Any] = {"fit_s": time.perf_counter() - t0, "length_m": model.length_m}
    if estimate is None:
        return row
    row["hausdorff_m"] = hausdorff_m(estimate.ring_m, truth)
    if estimate.inner_m is not None and estimate.outer_m is not None:
        row["coverage"] = band_coverage(truth, estimate.inner_m, estimate.outer_m)
    return row


def follower(mission: MissionFile, start: tuple[float, float]) -> dict[str, Any]:
    m = mission.mission.model_copy(update={"start_m": start})
    mission = mission.model_copy(update={"mission": m})
    result = simulate(mission)
    rings = truth_rings(mission_field(mission), mission.beta(), start, m.threshold)
    assert rings is not None
    truth, visible = rings
    row: dict[str, Any] = {"outcome": result.status.state.value, "samples": len(result.path)}
    row["footprint_m"] = hausdorff_m(visible, truth)
    row["radius_m"] = math.sqrt(abs(signed_area(truth)) / math.pi)
    if result.estimate_m is not None:
        seen = result.estimate_m if result.visible_m is None else result.visible_m
        row["visible_line_m"] = hausdorff_m(seen, truth)
        row["handed_over_m"] = hausdorff_m(result.estimate_m, truth)
        if result.inner_m is not None and result.outer_m is not None:
            row["handed_over_coverage"] = band_coverage(truth, result.inner_m, result.outer_m)
        row["ground"] = ground_fit(mission, result.path, seen, truth)
    return row


def lawnmower(mission: MissionFile, spacing_m: float) -> dict[str, Any]:
    m = mission.mission
    truth, visible = truth_rings(mission_field(mission), mission.beta(), m.start_m, m.threshold)  # type: ignore[misc]
    mission = crews_survey(mission, truth, spacing_m)
    tracker = make_tracker(mission)
    assert isinstance(tracker, LawnmowerTracker)
    t0 = time.perf_counter()
    result = simulate(mission, tracker=tracker)
    row: dict[str, Any] = {"samples": len(result.path), "path_m": result.path_length_m}
    row["radius_m"] = math.sqrt(abs(signed_area(truth)) / math.pi)
    row["footprint_m"] = hausdorff_m(visible, truth)
    if tracker.visible_estimate is not None:  # the kriged map's line of the readings
        row["kriged_m"] = hausdorff_m(tracker.visible_estimate.ring_m, truth)
    ground: dict[str, Any] = {"estimate_from": tracker.estimate_from}
    ground["flight_and_fit_s"] = time.perf_counter() - t0
    if result.estimate_m is not None and tracker.estimate_from == "ground model":
        ground["hausdorff_m"] = hausdorff_m(result.estimate_m, truth)
        ground["coverage"] = result.metrics.get("band_coverage")
    row["ground"] = ground
    return row


def _r(value: float | None, radius: float) -> str:
    return "-" if value is None or not math.isfinite(value) else f"{value / radius:.3f}"


def _c(value: float | None) -> str:
    return "-" if value is None else f"{value:.2f}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--missions",
        nargs="*",
        default=[
            str(ROOT / "missions/field-hotspot.yaml"),
            str(ROOT / "missions/field-plume.yaml"),
        ],
    )
    parser.add_argument("--starts", type=int, default=10)
    parser.add_argument("--spacings", nargs="*", type=float, default=[20.0, 40.0])
    parser.add_argument("--json", type=Path)
    args = parser.parse_args(argv)
    rows = []
    for path in args.missions:
        mission = load_mission(path)
        m = mission.mission
        truth, _ = truth_rings(mission_field(mission), mission.beta(), m.start_m, m.threshold)  # type: ignore[misc]
        name = Path(path).stem
        print(f"\n{name}: the follower (H / R_eq to the ground's line)\n")
        print("| start | outcome | footprint | the line seen | handed over | its band's "
              "coverage | ground model of all | its band's coverage | fit s |")  # fmt: skip
        print("|---|---|---|---|---|---|---|---|---|")
        for i, start in enumerate(starts_round(truth, args.starts, m.start_m)):
            row = follower(mission, start)
            rows.append({"mission": name, "method": "contour", "start": i, **row})
            g, radius = row.get("ground", {}), row["radius_m"]
            print(
                f"| {i} | {row['outcome']} | {_r(row['footprint_m'], radius)} "
                f"| {_r(row.get('visible_line_m'), radius)} "
                f"| {_r(row.get('handed_over_m'), radius)} "
                f"| {_c(row.get('handed_over_coverage'))} "
                f"| {_r(g.get('hausdorff_m'), radius)} | {_c(g.get('coverage'))} "
                f"| {g.get('fit_s', math.nan):.1f} |",
                flush=True,
            )
        print(f"\n{name}: the lawnmower over the crew's box\n")
        print("| spacing m | path m | samples | kriged map's line | ground model | "
              "its band's coverage | flight + fit s |")  # fmt: skip
        print("|---|---|---|---|---|---|---|")
        for spacing in args.spacings:
            row = lawnmower(mission, spacing)
            rows.append({"mission": name, "method": "lawnmower", "spacing_m": spacing, **row})
            g, radius = row["ground"], row["radius_m"]
            print(
                f"| {spacing:g} | {row['path_m']:.0f} | {row['samples']} "
                f"| {_r(row.get('kriged_m'), radius)} | {_r(g.get('hausdorff_m'), radius)} "
                f"| {_c(g.get('coverage'))} | {g.get('flight_and_fit_s', math.nan):.1f} |",
                flush=True,
            )
        follow = [r for r in rows if r["mission"] == name and r["method"] == "contour"]
        cover = [r["ground"]["coverage"] for r in follow if "coverage" in r.get("ground", {})]
        if cover:
            print(
                "\nground model of every reading of the flight: coverage median "
                f"{statistics.median(cover):.2f}"
            )
    if args.json is not None:
        args.json.write_text("".join(json.dumps(r) + "\n" for r in rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
