"""``companion``: the command line.

Exit codes: 0 the mission is done, 2 a bad mission file or arguments,
3 the mission ended without a boundary (the output files are still written).
"""

from __future__ import annotations

import argparse
import logging
import math
import sys
import typing
from collections.abc import Sequence
from pathlib import Path

from companion.config import (
    ConfigError,
    FieldTooLargeError,
    LinkConfig,
    MissionFile,
    SigningConfig,
    TrackerMethod,
    load_mission,
    read_signing_key,
)
from companion.errors import FakeAutopilotFailed, LinkError, LinkNotOpened, LinkUrlError
from companion.line_description import closing_lines
from companion.mavlink.url import listens_everywhere, off_host, parse_url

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
    parser.add_argument(
        "-v", "--verbose", action="store_true", help="log every event (INFO) on stderr too"
    )
    sub = parser.add_subparsers(dest="command", required=True)
    sim = sub.add_parser(
        "simulate",
        help="fly the mission offline against the field emulator and score it",
        description="Run the tracker in-process against the mission's simulated field "
        "(step trackers hop from sample to sample; continuous ones fly the fake autopilot's "
        "point mass), then estimate the boundary and score it.",
    )
    sim.add_argument("mission", type=Path, help="mission file (YAML)")
    sim.add_argument("--out", type=Path, required=True, help="directory for the output files")
    sim.add_argument("--method", choices=METHODS, help="override mission.tracker.method")
    sim.add_argument("--seed", type=int, help="override sim.field.seed")
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("mission", type=Path, help="mission file (YAML)")
    common.add_argument(
        "--out", type=Path, help="directory for the output files (with --resume: DIR)"
    )
    common.add_argument(
        "--resume",
        type=Path,
        metavar="DIR",
        help="continue the flight recorded in DIR/flight.jsonl (after a crash or a battery "
        "swap): take off again or take the vehicle back, fly to where the loop stopped and "
        "finish it; its records and outputs go to DIR",
    )
    common.add_argument("--method", choices=METHODS, help="override mission.tracker.method")
    common.add_argument("--seed", type=int, help="override sim.field.seed")
    common.add_argument(
        "--speedup",
        type=float,
        default=1.0,
        help="the simulator is asked to run this many times faster than real time: the "
        "companion's first guess until it hears the autopilot's own clock, which its rates, "
        "waits and timeouts then follow (demo: the fake runs in lockstep with it)",
    )
    common.add_argument(
        "--signing-key",
        type=Path,
        metavar="FILE",
        help="sign the link with MAVLink 2 signing and drop every frame that is not signed "
        "with this key (32 bytes, or a passphrase hashed with SHA-256 as MAVProxy and "
        "QGroundControl do); overrides the mission's link.signing (demo: the fake holds it too)",
    )
    common.add_argument(
        "--live",
        metavar="HOST:PORT",
        help="serve the crew's live map on HOST:PORT (or PORT, on loopback) during the "
        "flight: read-only, pushed as it happens; another address than loopback serves it "
        "to that network",
    )
    f = sub.add_parser(
        "fly",
        parents=[common],
        help="fly the mission: connect to the autopilot and track the boundary",
    )
    f.add_argument(
        "--connect",
        required=True,
        metavar="URL",
        help="udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT or serial:DEVICE:BAUD",
    )
    f.add_argument("--truth", type=Path, help="ground-truth CSV to score against")
    d = sub.add_parser(
        "demo",
        parents=[common],
        help="start the bundled fake autopilot and fly the mission against it over UDP",
    )
    d.add_argument("--flavour", "--flavor", choices=("px4", "ardupilot"), default="px4")
    r = sub.add_parser("replay", help="re-run the tracker and the estimation from a flight.jsonl")
    r.add_argument("flight", type=Path, help="the flight record")
    r.add_argument("--out", type=Path, required=True, help="directory for the output files")
    c = sub.add_parser("check", help="validate a mission file and print what it will do")
    c.add_argument("mission", type=Path, help="mission file (YAML)")
    c.add_argument(
        "--resolved", action="store_true", help="print the whole mission, defaults filled in"
    )
    c.add_argument(
        "--simulate", action="store_true", help="price the loop by flying it offline (slower)"
    )
    p = sub.add_parser(
        "sensor",
        help="read a detector's source and republish it as NAMED_VALUE_FLOAT on MAVLink",
        description="For a detector on another computer of the vehicle: read SOURCE (a "
        "mission file's sensor, or lines or radiacode with the keys of sensor.source as "
        "KEY=VALUE, docs/missions.md) and send each reading as the sensor's NAMED_VALUE_FLOAT "
        "(RAD_CPS, component 158) on the autopilot's clock, until Ctrl-C.",
    )
    p.add_argument("source", nargs="+", metavar="SOURCE", help="FILE.yaml, or KIND KEY=VALUE ...")
    p.add_argument(
        "--publish",
        required=True,
        metavar="URL",
        help="the link to send on: udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT or "
        "serial:DEVICE:BAUD (an autopilot's spare port, or a router's)",
    )
    v = sub.add_parser("view", help="serve the live map's page for a finished flight")
    v.add_argument("out", type=Path, metavar="OUTDIR", help="a flight's --out (its flight.jsonl)")
    v.add_argument(
        "--live", metavar="HOST:PORT", default="127.0.0.1:8765", help="where (default: %(default)s)"
    )
    w = sub.add_parser(
        "sweep",
        help="fly many missions, methods, seeds and starts on a Dask cluster; tabulate them",
        description="Expand a sweep spec (docs/sweeps.md) into flights, run them on an "
        "embedded Dask cluster (a worker a core) or an existing one, and write "
        "results.parquet, results.csv, summary.md and box plots into --out. Stopped and "
        "run again, it flies only what was left.",
    )
    w.add_argument("spec", type=Path, help="sweep spec (YAML)")
    w.add_argument("--out", type=Path, required=True, help="directory for the results")
    w.add_argument(
        "--workers", type=int, help="the embedded cluster's worker processes (default: cores)"
    )
    w.add_argument(
        "--scheduler", metavar="tcp://HOST:8786", help="run on this Dask scheduler's workers"
    )
    w.add_argument(
        "--dashboard", metavar="ADDRESS", help="the embedded cluster's dashboard (e.g. :8787)"
    )
    return parser


def _sweep(args: argparse.Namespace) -> int:
    from companion.sweep import ClusterSpec, SchedulerUnreachable
    from companion.sweep.command import sweep

    if args.workers is not None and args.workers < 1:
        raise UsageError("--workers must be >= 1")
    if args.scheduler is not None and (args.workers is not None or args.dashboard):
        raise UsageError("--workers and --dashboard are the embedded cluster's, not --scheduler's")
    _ready_out(args.out)
    cluster = ClusterSpec(workers=args.workers, scheduler=args.scheduler, dashboard=args.dashboard)
    try:
        return sweep(args.spec, args.out, cluster=cluster)
    except SchedulerUnreachable as exc:
        raise UsageError(str(exc)) from exc


def _fly(args: argparse.Namespace) -> int:
    from companion.flight import demo, fly, outcome_exit_code, read_truth

    if args.speedup <= 0:
        print("error: --speedup must be > 0", file=sys.stderr)
        return EXIT_BAD_INPUT
    mission = _with_signing_key(_load(args.mission, args.method, args.seed), args.signing_key)
    m = mission.mission
    resume = None
    if args.resume is not None:
        if args.out is not None and args.out.resolve() != args.resume.resolve():
            raise UsageError(f"--out {args.out}: a resumed flight writes to --resume {args.resume}")
        args.out = args.resume
        resume = _resume(mission, args.mission, args.resume)
    elif args.out is None:
        raise UsageError("--out DIR is required (or --resume DIR)")
    if args.command == "fly":
        try:
            url = parse_url(args.connect)
        except LinkUrlError as exc:
            raise UsageError(f"--connect: {exc}") from exc
        if listens_everywhere(url) and mission.link.signing is None:
            print(
                f"warning: --connect {url} listens on every interface without MAVLink signing: "
                "whoever reaches that port can speak for the autopilot and the sensor; bind the "
                "interface the autopilot is on (udpin:IP:PORT) or sign the link (--signing-key)",
                file=sys.stderr,
            )
        elif off_host(url) and mission.link.signing is None:
            print(
                f"warning: --connect {url} is a network link without MAVLink signing: the "
                "companion answers only the autopilot's address, but whoever can send from that "
                "address (or spoof it) can still speak for the autopilot and the sensor; sign "
                "the link (--signing-key)",
                file=sys.stderr,
            )
    truth = None
    if getattr(args, "truth", None):
        try:
            truth = read_truth(args.truth)
        except (OSError, ValueError, UnicodeDecodeError) as exc:
            raise UsageError(f"--truth {args.truth}: not a truth CSV: {exc}") from exc
    _ready_out(args.out)
    live = _live(args.live)
    if args.command == "demo":
        print(
            f"demo {args.mission}: fake {args.flavour} autopilot on loopback at "
            f"{args.speedup:g}x, method {m.tracker.method}"
        )
        outcome, summary = demo(
            args.mission,
            mission,
            args.out,
            flavour=args.flavour,
            speedup=args.speedup,
            resume=resume,
            live=live,
        )
    else:
        print(f"fly {args.mission} via {args.connect}: method {m.tracker.method}")
        try:
            outcome, summary = fly(
                mission,
                args.connect,
                args.out,
                speedup=args.speedup,
                truth_m=truth,
                resume=resume,
                live=live,
            )
        except LinkNotOpened as exc:  # nothing flew: a wrong URL, or no autopilot on it
            raise UsageError(f"--connect: {exc}") from exc
    print(f"  outcome: {outcome.label}" + (f" ({outcome.failsafe})" if outcome.failsafe else ""))
    for line in quality_lines(summary):
        print(f"  {line}")
    print(
        f"  {summary['samples']} samples, path {summary['path_length_m']:.1f} m "
        f"({summary['tracked_path_length_m']:.1f} m of it tracking), "
        f"flight {summary['flight_time_s']:.0f} s"
    )
    if "hausdorff_m" in summary:
        print(
            f"  Hausdorff {summary['hausdorff_m']:.3f} m, mean distance "
            f"{summary['mean_distance_m']:.3f} m against the ground truth; tracking path / "
            f"true perimeter {summary['perimeter_ratio']:.2f}"
        )
    if "boundary_area_m2" in summary:
        print(f"  {region_line(summary)}")
    print(f"  {_band_line(summary)}")
    for line in closing_lines(summary):
        print(f"  {line}")
    rejected = summary.get("readings_rejected") or {}
    if rejected:
        print(f"  readings rejected: {rejected}")
    for line in link_lines(summary.get("link") or {}):
        print(f"  {line}")
    if (pace := _pace_line(summary, args.speedup, lockstep=args.command == "demo")) is not None:
        print(f"  {pace}")
    for part in summary.get("parts", []):
        print(
            f"  part {part['part']}: {part['samples']} samples, path "
            f"{part['path_length_m']:.1f} m, flight {part['flight_time_s']:.0f} s ({part['ended']})"
        )
    print(f"  wrote {', '.join(summary['files'])}")
    if _resumable(outcome):
        print(f"  resume with: {_resume_command(args.out)}")
    return outcome_exit_code(outcome)


def _resume(mission: MissionFile, mission_path: Path, directory: Path) -> typing.Any:
    """The flight recorded in ``directory``, ready to continue; a clear refusal if not."""
    from companion.flight import resume_from
    from companion.mission.resume import ResumeRefused

    try:
        return resume_from(mission, directory)
    except ResumeRefused as exc:
        text = str(exc)
        if text.startswith("differs from"):
            raise UsageError(f"{mission_path}: {text}") from exc
        raise UsageError(text) from exc


def _resumable(outcome: typing.Any) -> bool:
    """Whether the flight stopped with its loop still to fly: a failsafe before it ended."""
    failsafe, status = outcome.failsafe, outcome.status
    return (
        failsafe is not None
        and failsafe.kind != "connect"
        and (status is None or not status.state.terminal)
    )


def _resume_command(out: Path) -> str:
    """This command line again, to continue the flight recorded in ``out``."""
    argv, kept, skip = sys.argv[1:], [], False
    for arg in argv:
        if skip:
            skip = False
            continue
        if arg in ("--out", "--resume"):
            skip = True
            continue
        if arg.startswith(("--out=", "--resume=")):
            continue
        kept.append(arg)
    return " ".join(["companion", *kept, "--resume", str(out)])


def _pace_line(summary: dict[str, typing.Any], asked: float, *, lockstep: bool) -> str | None:
    """What the simulator really ran at, where it fell short of ``--speedup`` by a fifth.

    >>> print(_pace_line({"autopilot_time_rate": 9.4}, 20.0, lockstep=False))  # doctest: +ELLIPSIS
    the simulator ran at 9.4x, not the 20x asked: the host could not keep up (the companion ...
    >>> _pace_line({"autopilot_time_rate": 4.9}, 5.0, lockstep=False) is None
    True
    """
    rate = summary.get("autopilot_time_rate")
    if rate is None or asked <= 1.0 or rate >= 0.8 * asked:
        return None
    why = (
        "in lockstep with the companion, as fast as the host let the two run: the same flight"
        if lockstep
        else "the host could not keep up (the companion followed its clock)"
    )
    return f"the simulator ran at {rate:.1f}x, not the {asked:g}x asked: {why}"


def link_lines(link: dict[str, typing.Any]) -> list[str]:
    """What the link's signing dropped, and the senders it did not listen to.

    >>> link_lines({"signing": "required", "frames_dropped": {"unsigned": 3, "replayed": 0},
    ...             "other_senders": {"2/1": 40}})
    ['link signed (required): dropped unsigned 3, replayed 0', 'ignored senders: 2/1 (40)']
    """
    lines = []
    if link.get("signing", "off") != "off":
        dropped = ", ".join(f"{k} {v}" for k, v in link.get("frames_dropped", {}).items())
        lines.append(f"link signed ({link['signing']}): dropped {dropped}")
    if link.get("other_addresses"):
        lines.append(
            f"dropped {link['other_addresses']} datagrams from addresses other than"
            f" the autopilot's ({link.get('peer')})"
        )
    if link.get("peer_moves"):
        lines.append(f"the autopilot's address moved {link['peer_moves']} times (signed frames)")
    others = link.get("other_senders") or {}
    if others:
        lines.append("ignored senders: " + ", ".join(f"{k} ({v})" for k, v in others.items()))
    return lines


def quality_lines(summary: dict[str, typing.Any]) -> list[str]:
    """Why there is no boundary, where there is none: the highest reading of a flight that
    found no region; the checks that failed, and the closures not believed."""
    quality = summary.get("quality") or {}
    high = summary.get("highest_reading")
    lines = []
    if summary.get("outcome") in ("no_region", "incomplete") and high is not None:
        beta = summary.get("beta")
        under = "" if beta is None else f" (beta {beta:g})"
        lines.append(
            f"highest reading: {high['value']:g} counts at ({high['x_east_m']:.1f}, "
            f"{high['y_north_m']:.1f}) m{under}; {summary.get('message', '')}".rstrip("; ")
        )
    lines += [
        f"closure {k} at {c['path_m']:.1f} m not believed: {c['why']}"
        for k, c in enumerate(quality.get("false_closures", []), 1)
    ]
    if quality.get("verdict") == "fail":
        failed = [name for name, v in quality.get("checks", {}).items() if v == "fail"]
        lines.append(
            f"suspect: the boundary failed {', '.join(failed)}; not written as closed "
            "(boundary_partial.* holds what was measured)"
        )
    return lines


def region_line(summary: dict[str, typing.Any]) -> str:
    """The estimated region's area (with the span of its band) and perimeter, one line.

    >>> print(region_line({"boundary_area_m2": 8.14, "boundary_perimeter_m": 10.31,
    ...     "boundary_area_inner_m2": 7.52, "boundary_area_outer_m2": 8.79, "true_area_m2": 8.2}))
    region: area 8.1 m^2 (7.5-8.8 across the band), perimeter 10.3 m; ground truth 8.2 m^2
    """
    line = f"region: area {summary['boundary_area_m2']:.1f} m^2"
    if "boundary_area_inner_m2" in summary:
        inner, outer = summary["boundary_area_inner_m2"], summary["boundary_area_outer_m2"]
        line += f" ({inner:.1f}-{outer:.1f} across the band)"
    line += f", perimeter {summary['boundary_perimeter_m']:.1f} m"
    if "true_area_m2" in summary:
        line += f"; ground truth {summary['true_area_m2']:.1f} m^2"
    return line


def _band_line(summary: dict[str, typing.Any]) -> str:
    """How sure the boundary is: the band's half-width, and the position's share of it."""
    accuracy = summary.get("position_accuracy_m")
    where = (
        "the autopilot did not report its position's accuracy (GPS_RAW_INT h_acc)"
        if accuracy is None
        else f"position accuracy {accuracy:.2f} m (GPS_RAW_INT h_acc)"
    )
    band = summary.get("band_half_width_mean_m")
    if band is None:
        return where
    field = summary.get("band_field_half_width_mean_m")
    if field is None or accuracy is None:
        return f"band +/- {band:.2f} m (the field's alone); {where}"
    return f"band +/- {band:.2f} m: the field's +/- {field:.2f} m and the {where}"


def _replay(args: argparse.Namespace) -> int:
    from companion.flight import replay

    try:
        summary = replay(args.flight, args.out)  # a file that is not a flight: ConfigError
    except OSError as exc:  # replay has read the flight by then: this is the writing
        raise UsageError(f"--out {args.out}: cannot write there: {exc.strerror or exc}") from exc
    print(
        f"replay {args.flight}: {summary['outcome']} ({summary['status']}), "
        f"{summary['samples']} samples; wrote {args.out}"
    )
    for line in quality_lines(summary):
        print(f"  {line}")
    if "boundary_area_m2" in summary:
        print(f"  {region_line(summary)}")
    for line in closing_lines(summary):
        print(f"  {line}")
    return EXIT_OK if summary["outcome"] == "done" else EXIT_ABORTED


def _check(args: argparse.Namespace) -> int:
    from companion.flight import check, map_gap, scaled_to_region

    mission = scaled_to_region(args.mission, load_mission(args.mission))
    gap = map_gap(mission)
    if gap is not None:
        raise ConfigError(args.mission, "sim.field.raster", gap)
    print(check(mission, resolved=args.resolved, simulate_loop=args.simulate))
    return EXIT_OK


class UsageError(Exception):
    """A command-line argument that cannot be acted on (exit 2, before anything moves)."""


def _load(path: Path, method: str | None, seed: int | None) -> MissionFile:
    from companion.flight import scale_warning, scaled_to_region

    mission = scaled_to_region(path, load_mission(path))
    if (warning := scale_warning(mission)) is not None:
        print(f"warning: {warning}")
    return mission.with_overrides(method=method, seed=seed)  # type: ignore[arg-type]


def _with_signing_key(mission: MissionFile, key_file: Path | None) -> MissionFile:
    """The mission with ``--signing-key`` as its ``link.signing`` (required), if given."""
    if key_file is None:
        return mission
    try:
        read_signing_key(key_file)
    except ValueError as exc:
        raise UsageError(f"--signing-key {exc}") from exc
    signing = SigningConfig(key_file=key_file.expanduser().resolve())
    return mission.model_copy(update={"link": LinkConfig(signing=signing)})


def _ready_out(out: Path) -> None:
    """Make the output directory now: a flight with nowhere to write is not begun."""
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"--out {out}: cannot write there: {exc.strerror or exc}") from exc


def _simulate(args: argparse.Namespace) -> int:
    from companion.flight import simulate_to

    mission = _load(args.mission, args.method, args.seed)
    _ready_out(args.out)
    m = mission.mission
    estimator = (
        f"map {m.tracker.lawnmower.interpolation}"
        if m.tracker.method == "lawnmower"
        else f"estimator {m.estimator.method}"
    )
    print(
        f"simulate {args.mission}: method {m.tracker.method}, {estimator}, "
        f"field seed {mission.sim.field.seed}"
    )
    result, summary, written = simulate_to(args.mission, mission, args.out)
    status = result.status
    print(f"  beta = {result.beta:g} counts, O_ref = {_fmt(result.reference_m)}")
    print(
        f"  {summary['outcome']} ({status.state.value}): {summary['samples']} samples, "
        f"path {summary['path_length_m']:.1f} m, flight {summary['flight_time_s']:.0f} s"
    )
    for line in quality_lines(summary):
        print(f"  {line}")
    if "hausdorff_m" in summary:
        print(
            f"  Hausdorff {summary['hausdorff_m']:.3f} m, mean distance "
            f"{summary['mean_distance_m']:.3f} m, path / true perimeter "
            f"{summary['perimeter_ratio']:.2f}"
        )
    if "boundary_area_m2" in summary:
        print(f"  {region_line(summary)}")
    for line in closing_lines(summary):
        print(f"  {line}")
    if status.message:
        print(f"  {status.message}")
    if result.partial is not None and result.estimate_m is None:
        print(
            f"  no closed boundary: boundary_partial.geojson holds the "
            f"{result.partial.length_m:.1f} m of it measured"
        )
    look = summary.get("second_look", {})
    if look.get("looks"):
        bought = ", ".join(
            f"{x['stretch_band_before_m']:.2f} -> {x.get('stretch_band_after_m', math.nan):.2f}"
            for x in look["stretches"]
        )
        print(
            f"  second looks: {look['looks']}, {look['flown_path_m']:.1f} m of path; "
            f"band over their stretches {bought} m"
        )
    if summary.get("estimate_note"):
        print(f"  note: {summary['estimate_note']}")
    print(f"  wrote {', '.join(str(p) for p in written)}")
    return EXIT_OK if result.estimate_m is not None else EXIT_ABORTED


def _live(text: str | None) -> tuple[str, int] | None:
    """``--live``'s (host, port); a warning when it is not loopback."""
    from companion.live import parse_live

    if text is None:
        return None
    try:
        host, port = parse_live(text)
    except ValueError as exc:
        raise UsageError(str(exc)) from exc
    if not host.startswith("127.") and host not in ("localhost", "::1"):
        print(
            f"warning: --live {text}: the map is served to that network (read-only)",
            file=sys.stderr,
        )
    return host, port


def _view(args: argparse.Namespace) -> int:
    from companion.flight import view

    host, port = _live(args.live) or ("127.0.0.1", 8765)
    if not (args.out / "flight.jsonl").is_file():
        raise UsageError(f"{args.out}: no flight.jsonl")
    try:
        view(args.out, host, port)
    except OSError as exc:
        raise UsageError(f"--live {args.live}: {exc.strerror or exc}") from exc
    return EXIT_OK


def _sensor(args: argparse.Namespace) -> int:
    try:
        from companion.flight import republish

        done = republish(args.source, args.publish)
    except ConfigError:
        raise  # SOURCE's: named as the mission file's are
    except (LinkError, ValueError) as exc:  # a URL that does not parse, a port that will not open
        print(f"error: --publish: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    print(f"sent {done.sent} readings; not sent: {dict(done.not_sent)}")
    return EXIT_OK


def _fmt(xy: tuple[float, float] | None) -> str:
    return "none" if xy is None else f"({xy[0]:.2f}, {xy[1]:.2f}) m"


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``companion`` console script."""
    args = _parser().parse_args(argv)
    logging.basicConfig(
        level=logging.INFO if args.verbose else logging.WARNING,
        format="%(levelname)s %(name)s: %(message)s",
    )
    try:
        if args.command == "simulate":
            return _simulate(args)
        if args.command in ("fly", "demo"):
            return _fly(args)
        if args.command == "replay":
            return _replay(args)
        if args.command == "check":
            return _check(args)
        if args.command == "sweep":
            return _sweep(args)
        if args.command == "sensor":
            return _sensor(args)
        if args.command == "view":
            return _view(args)
    except (ConfigError, UsageError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except FieldTooLargeError as exc:  # the simulated field's grids would not fit: its key
        print(f"error: {args.mission}: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except FakeAutopilotFailed as exc:  # demo's simulator would not start: nothing flew
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
