"""Would a better-informed follower meet issue 5's time target? Each MAVLink flight's
tracking swapped for the offline guidance variants'.

    python benchmarks/time_bound.py [--run FILE] [--bound FILE]

Issue 5 asks for a flight time "within 1.3x of (true perimeter / cruise speed)
plus take-off, transit and landing". ``benchmarks/guidance_bound.py
--command-delay 0.1`` measures, offline and behind the link's delay, the
tracking time of the follower as it flies and of variants told the true
field's gradient, or its value and gradient (the oracle). This script puts
those tracking times into the whole flights of a ``contour_mavlink.py --json``
run (``--run``, a run from session 13 on, whose flights record their
``loop_s``, ``tracking_s``, ``whole_flight_s`` and ``ideal_flight_s``), and
prints the whole-flight ratio each variant would make, per scene, against 1.3:

    whole' = (whole_flight_s - tracking_s + tracking') / ideal_flight_s

with ``tracking'`` the flight's own tracking time scaled by the variant's
offline time ratio over the offline follower's (``scaled``: the offline
flights behind 0.1 s run a little longer than the MAVLink ones), and, in the
last column, the oracle's offline ratio times ``loop_s`` as it stands
(``oracle as is``). Both read the flown take-off, transit, return and landing,
which the fake autopilot flies a little slower than ``companion check``
prices them. The tracking-time reading of the target is
``guidance_bound.py``'s own table: no variant there is under 1.3x.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

RESULTS = Path(__file__).resolve().parent.parent / "docs" / "results"
RATIO_TARGET = 1.3  # issue 5's
VARIANTS = ("true gradient", "oracle")
NEEDED = ("loop_s", "tracking_s", "whole_flight_s", "ideal_flight_s")


def whole_flight_ratios(
    flights: list[dict[str, float] | None], bound: dict[str, dict[str, float]]
) -> dict[str, float]:
    """Mean whole-flight ratio, as flown and with each variant's tracking in its place."""
    done = [f for f in flights if f is not None]
    missing = [key for key in NEEDED if any(key not in f for f in done)]
    if missing:
        raise ValueError(
            f"its flights do not record {', '.join(missing)} (runs flown since session 13 do)"
        )
    estimated = bound["estimated"]["time_ratio"]
    out = {"flown": float(np.mean([f["whole_flight_s"] / f["ideal_flight_s"] for f in done]))}
    for variant in VARIANTS:
        scale = bound[variant]["time_ratio"] / estimated
        out[variant] = float(
            np.mean(
                [
                    (f["whole_flight_s"] - f["tracking_s"] * (1.0 - scale)) / f["ideal_flight_s"]
                    for f in done
                ]
            )
        )
    oracle = bound["oracle"]["time_ratio"]
    out["oracle as is"] = float(
        np.mean(
            [
                (f["whole_flight_s"] - f["tracking_s"] + oracle * f["loop_s"]) / f["ideal_flight_s"]
                for f in done
            ]
        )
    )
    return out


def table(run: dict[str, Any], bounds: dict[str, Any]) -> list[tuple[str, dict[str, float]]]:
    return [
        (scene, whole_flight_ratios(cell["flights"], bounds[scene]))
        for scene, cell in run.items()
        if scene in bounds and cell.get("flights")
    ]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--run",
        type=Path,
        default=RESULTS / "contour_mavlink_5x_session13_run9.json",
        help="a contour_mavlink.py --json run that records each flight's times",
    )
    parser.add_argument(
        "--bound",
        type=Path,
        default=RESULTS / "guidance_bound_delayed.json",
        help="a guidance_bound.py --json run (with --command-delay 0.1)",
    )
    args = parser.parse_args(argv)
    try:
        run, bounds = json.loads(args.run.read_text()), json.loads(args.bound.read_text())
    except (OSError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    try:
        rows = table(run, bounds)
    except (ValueError, KeyError) as exc:
        print(f"error: {args.run}: {exc}", file=sys.stderr)
        return 2
    columns = ("flown", *VARIANTS, "oracle as is")
    print(
        f"whole flight / (perimeter / cruise + take-off, transit, return, landing), "
        f"{args.run.name}'s flights with {args.bound.name}'s tracking (yes: <= {RATIO_TARGET})\n"
    )
    print("| scene | " + " | ".join(columns) + " |")
    print("|---" * (len(columns) + 1) + "|")
    for scene, ratios in rows:
        cells = (f"{ratios[c]:.2f} {'yes' if ratios[c] <= RATIO_TARGET else 'no'}" for c in columns)
        print(f"| {scene} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
