"""``companion``: the command line.

Exit codes: 0 the mission is done, 2 a bad mission file or arguments,
3 the mission ended without a boundary (the output files are still written).
"""

from __future__ import annotations

import argparse
import logging
import sys
import typing
from collections.abc import Sequence
from pathlib import Path

from companion.config import ConfigError, MissionFile, TrackerMethod, load_mission

__all__ = ["main"]

logger = logging.getLogger(__name__)

EXIT_OK = 0
EXIT_BAD_INPUT = 2
EXIT_ABORTED = 3

METHODS = typing.get_args(TrackerMethod)  # one list: the mission model's


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="companion",
        description="Isoline: fly a UAV around the boundary where radiation equals a threshold.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    sim = sub.add_parser(
        "simulate",
        help="fly the mission offline against the field emulator and score it",
        description="Run the tracker in-process against the mission's simulated field "
        "with point-to-point motion, then estimate the boundary and score it.",
    )
    sim.add_argument("mission", type=Path, help="mission file (YAML)")
    sim.add_argument("--out", type=Path, required=True, help="directory for the output files")
    sim.add_argument("--method", choices=METHODS, help="override mission.tracker.method")
    sim.add_argument("--seed", type=int, help="override sim.field.seed")
    return parser


def _load(path: Path, method: str | None, seed: int | None) -> MissionFile:
    mission = load_mission(path)
    return mission.with_overrides(method=method, seed=seed)  # type: ignore[arg-type]


def _simulate(args: argparse.Namespace) -> int:
    from companion.outputs import write_outputs
    from companion.simulation import simulate
    from fakeautopilot.field import RadiationField

    mission = _load(args.mission, args.method, args.seed)
    m = mission.mission
    print(
        f"simulate {args.mission}: method {m.tracker.method}, estimator {m.estimator.method}, "
        f"field seed {mission.sim.field.seed}"
    )
    result = simulate(mission)
    summary = result.summary()
    summary["mission"] = str(args.mission)
    field = RadiationField.from_config(mission.sim.field)
    written = write_outputs(
        args.out,
        origin=mission.origin,
        summary=summary,
        path=result.path,
        estimate_m=result.estimate_m,
        truth_m=result.truth_m,
        field_grid=field.grid(),
        reference_m=result.reference_m,
        start_m=m.start_m,
        title=f"{args.mission.name}: {m.tracker.method} + {m.estimator.method} fit",
    )
    status = result.status
    print(f"  beta = {result.beta:g} counts, O_ref = {_fmt(result.reference_m)}")
    print(
        f"  {status.state.value}: {summary['samples']} samples, "
        f"path {summary['path_length_m']:.1f} m, flight {summary['flight_time_s']:.0f} s"
    )
    if "hausdorff_m" in summary:
        print(
            f"  Hausdorff {summary['hausdorff_m']:.3f} m, mean distance "
            f"{summary['mean_distance_m']:.3f} m, path / true perimeter "
            f"{summary['perimeter_ratio']:.2f}"
        )
    if status.message:
        print(f"  {status.message}")
    print(f"  wrote {', '.join(str(p) for p in written)}")
    return EXIT_OK if result.estimate_m is not None else EXIT_ABORTED


def _fmt(xy: tuple[float, float] | None) -> str:
    return "none" if xy is None else f"({xy[0]:.2f}, {xy[1]:.2f}) m"


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``companion`` console script."""
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    args = _parser().parse_args(argv)
    try:
        if args.command == "simulate":
            return _simulate(args)
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
