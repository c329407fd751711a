"""No tuning across scale: the paper's scene 2 flown at s = 0.1 to 300 times its size.

    python benchmarks/scale_sweep.py [--mission missions/demo.yaml] [--json FILE]

Each row is the same mission (``companion.config.scale.scaled_mission``): its
geometry times s, flown at a speed and sensor rate a crew might use there, so
that the readings per metre of boundary stay within a factor of 3 of the
exact scaling. Every default length, time and budget follows from the
mission (``companion.config.scale``); nothing is tuned per row. Offline
(``companion simulate``'s flight), seeded. Issue 20 asks for the same
Hausdorff per equivalent radius (sqrt(area / pi)) and path per perimeter
within 25 % of s = 1's.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from companion.config import MissionFile, read_yaml  # noqa: E402
from companion.config.scale import PAPER_READING_SPACING_M, scaled_mission  # noqa: E402
from companion.simulation import simulate  # noqa: E402

# s: (cruise [m/s], sensor rate [Hz]); readings per metre vs the exact scaling in the last column
PLAN: dict[float, tuple[float, float]] = {
    0.1: (0.1, 5.0),
    1.0: (1.0, 5.0),
    10.0: (3.0, 1.5),
    100.0: (8.0, 1.0),
    300.0: (10.0, 0.4),
}
WITHIN = 0.25


def fly(raw: dict, s: float, speed_m_s: float, rate_hz: float) -> dict[str, float]:
    """One row: the scaled mission flown offline, its figures divided by its own size."""
    mission = MissionFile.model_validate(
        scaled_mission(raw, s, cruise_speed_m_s=speed_m_s, rate_hz=rate_hz)
    )
    result = simulate(mission)
    metrics = result.metrics
    radius_m = math.sqrt(metrics["true_area_m2"] / math.pi)
    spacing_m = speed_m_s / rate_hz
    return {
        "s": s,
        "cruise_m_s": speed_m_s,
        "rate_hz": rate_hz,
        "readings_vs_exact": s * PAPER_READING_SPACING_M / spacing_m,
        "outcome": result.status.state.value,
        "samples": len(result.path),
        "equivalent_radius_m": radius_m,
        "hausdorff_m": metrics.get("hausdorff_m", math.nan),
        "hausdorff_per_radius": metrics.get("hausdorff_m", math.nan) / radius_m,
        "path_per_perimeter": metrics["perimeter_ratio"],
        "flight_s": result.flight_time_s,
    }


def sweep(mission_path: Path, plan: dict[float, tuple[float, float]] = PLAN) -> list[dict]:
    raw = read_yaml(mission_path)
    return [fly(raw, s, *plan[s]) for s in plan]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mission", type=Path, default=ROOT / "missions" / "demo.yaml")
    parser.add_argument("--json", type=Path, help="write the rows here too")
    args = parser.parse_args(argv)
    rows = sweep(args.mission)
    base = next(r for r in rows if r["s"] == 1.0)
    print(f"{args.mission.name}, offline, every default derived from the mission")
    print(
        "| s | cruise m/s | rate Hz | readings / exact | outcome | samples | R_eq m | "
        "Hausdorff m | H / R_eq | vs s=1 | path / perimeter | vs s=1 |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    worst = 0.0
    for r in rows:
        h = r["hausdorff_per_radius"] / base["hausdorff_per_radius"] - 1.0
        p = r["path_per_perimeter"] / base["path_per_perimeter"] - 1.0
        worst = max(worst, abs(h), abs(p))
        print(
            f"| {r['s']:g} | {r['cruise_m_s']:g} | {r['rate_hz']:g} | "
            f"{r['readings_vs_exact']:.2g} | {r['outcome']} | {r['samples']} | "
            f"{r['equivalent_radius_m']:.4g} | {r['hausdorff_m']:.3g} | "
            f"{r['hausdorff_per_radius']:.3f} | {h:+.0%} | "
            f"{r['path_per_perimeter']:.2f} | {p:+.0%} |"
        )
    verdict = "within" if worst <= WITHIN else "NOT within"
    print(f"largest departure from s = 1: {worst:.0%} ({verdict} {WITHIN:.0%})")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))
    return 0 if worst <= WITHIN else 1


if __name__ == "__main__":
    raise SystemExit(main())
