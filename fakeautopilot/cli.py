"""Command line: the fake autopilot, the standalone sensor, and the ground truth.

::

    fakeautopilot MISSION.yaml --listen URL [--listen URL ...] --flavour px4|ardupilot
                  [--speedup N] [--lockstep] [--tlog FILE] [--journal FILE] [--no-sensor]
                  [fault flags]
    fakeautopilot sensor MISSION.yaml --attach URL [--speedup N]
    fakeautopilot truth MISSION.yaml --beta B --out FILE.csv [--interior X Y | --near X Y]

Fault flags override or extend the mission's ``sim.faults`` section and are
validated by the same model, so errors read the same way.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import logging
import signal
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ValidationError

from companion.config import (
    ConfigError,
    FaultsConfig,
    SimMissionFile,
    format_validation_error,
    load_sim_mission,
    read_signing_key,
)
from fakeautopilot.modes import Flavour

__all__ = ["build_parser", "main"]


def _window(text: str) -> dict[str, float]:
    start, _, duration = text.partition(":")
    try:
        return {"start_s": float(start), "duration_s": float(duration)}
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected START:DURATION in seconds, got {text!r}"
        ) from None


def _at_value(text: str) -> tuple[float, str]:
    at, _, value = text.partition(":")
    try:
        return float(at), value
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected T:VALUE, T in seconds, got {text!r}") from None


def build_parser() -> argparse.ArgumentParser:
    """The parser of the main command (``fakeautopilot MISSION ...``)."""
    p = argparse.ArgumentParser(
        prog="fakeautopilot", description="A fake PX4/ArduPilot speaking MAVLink 2."
    )
    p.add_argument("mission", type=Path, help="mission YAML file")
    p.add_argument(
        "--listen",
        action="append",
        required=True,
        metavar="URL",
        help="udpin:|udpout:|tcpin:|tcp:HOST:PORT",
    )
    p.add_argument("--flavour", "--flavor", choices=[f.value for f in Flavour], required=True)
    p.add_argument("--speedup", type=float, default=1.0, help="sim seconds per wall second")
    p.add_argument(
        "--lockstep",
        action="store_true",
        help="never run ahead of a companion that reports its progress (at most --speedup)",
    )
    p.add_argument("--tlog", type=Path, help="write a .tlog of every frame")
    p.add_argument(
        "--journal",
        type=Path,
        metavar="FILE",
        help="write JSON lines of every reading the sensor sent, every change of the "
        "vehicle's state and every fault injected (what a soak checks the companion against)",
    )
    p.add_argument(
        "--no-sensor", action="store_true", help="do not run the radiation sensor in-process"
    )
    p.add_argument("--no-status", action="store_true", help="no status line on stderr")
    p.add_argument(
        "--signing-key",
        type=Path,
        metavar="FILE",
        help="MAVLink 2 signing key held at boot: 32 bytes, or a passphrase (SHA-256). "
        "ArduPilot: signing is on; PX4: with MAV_SIGN_CFG >= 1 (sim.vehicle.sign_cfg)",
    )
    p.add_argument("-v", "--verbose", action="count", default=0)
    f = p.add_argument_group("faults (added to sim.faults)")
    f.add_argument("--fault-seed", type=int)
    f.add_argument("--loss-up", type=float, metavar="P", help="uplink packet loss probability")
    f.add_argument("--loss-down", type=float, metavar="P", help="downlink packet loss probability")
    f.add_argument("--duplicate", type=float, metavar="P")
    f.add_argument("--reorder", type=float, metavar="P")
    f.add_argument("--latency-s", type=float)
    f.add_argument(
        "--blackout", action="append", type=_window, metavar="START:DURATION", default=[]
    )
    f.add_argument("--sensor-dropout", type=float, metavar="P")
    f.add_argument("--sensor-garbage", type=float, metavar="P")
    f.add_argument(
        "--deny", action="append", metavar="COMMAND", default=[], help="deny its first attempt"
    )
    f.add_argument(
        "--gps-loss", action="append", type=_window, metavar="START:DURATION", default=[]
    )
    f.add_argument(
        "--battery-drop", action="append", type=_at_value, metavar="T:FRACTION", default=[]
    )
    f.add_argument("--takeover", action="append", type=_at_value, metavar="T[:MODE]", default=[])
    f.add_argument("--reboot-at", action="append", type=float, metavar="T", default=[])
    return p


def _faults_with_flags(mission: SimMissionFile, args: argparse.Namespace) -> FaultsConfig:
    data: dict[str, Any] = mission.sim.faults.model_dump()
    link, sensor = data["link"], data["sensor"]
    if args.fault_seed is not None:
        data["seed"] = args.fault_seed
    for flag, key in (
        ("loss_up", "loss_up_probability"),
        ("loss_down", "loss_down_probability"),
        ("duplicate", "duplicate_probability"),
        ("reorder", "reorder_probability"),
        ("latency_s", "latency_s"),
    ):
        if getattr(args, flag) is not None:
            link[key] = getattr(args, flag)
    link["blackouts"] = [*link["blackouts"], *args.blackout]
    if args.sensor_dropout is not None:
        sensor["dropout_probability"] = args.sensor_dropout
    if args.sensor_garbage is not None:
        sensor["garbage_probability"] = args.sensor_garbage
    data["deny_commands"] = [*data["deny_commands"], *({"command": c} for c in args.deny)]
    data["gps_loss"] = [*data["gps_loss"], *args.gps_loss]
    data["battery_drops"] = [
        *data["battery_drops"],
        *({"at_s": t, "remaining_fraction": float(v)} for t, v in args.battery_drop),
    ]
    data["pilot_takeovers"] = [
        *data["pilot_takeovers"],
        *({"at_s": t, **({"mode": v} if v else {})} for t, v in args.takeover),
    ]
    data["reboots"] = [*data["reboots"], *({"at_s": t} for t in args.reboot_at)]
    try:
        return FaultsConfig.model_validate(data)
    except ValidationError as exc:
        error = format_validation_error("command line", exc)
        raise ConfigError(error.path, "sim.faults." + error.field, error.message) from exc


def _key(path: Path | None) -> bytes | None:
    """The signing key in ``path`` (ValueError names the file), or None."""
    return None if path is None else read_signing_key(path)


def _logging(verbose: int) -> None:
    level = logging.WARNING if verbose == 0 else logging.INFO if verbose == 1 else logging.DEBUG
    logging.basicConfig(level=level, format="%(asctime)s %(levelname)s %(name)s: %(message)s")


async def _until_terminated(run: Any) -> None:
    """Await ``run``; SIGTERM and SIGINT cancel it cleanly.

    SIGINT is handled here too, not left to asyncio.run: a process started
    in the background by a non-interactive shell (``cmd &``, as CI scripts
    and service managers do) inherits SIGINT ignored, and asyncio.run then
    leaves it ignored, so Ctrl-C or ``kill -INT`` would not stop the fake.
    """
    task = asyncio.ensure_future(run)
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGTERM, signal.SIGINT):
        loop.add_signal_handler(sig, task.cancel)
    with contextlib.suppress(asyncio.CancelledError):
        await task


async def _serve(args: argparse.Namespace, mission: SimMissionFile) -> None:
    from fakeautopilot.server import FakeAutopilot

    status = None if args.no_status or not sys.stderr.isatty() else sys.stderr
    fake = FakeAutopilot(
        mission,
        flavour=Flavour(args.flavour),
        listen=args.listen,
        speedup=args.speedup,
        lockstep=args.lockstep,
        tlog=args.tlog,
        journal=args.journal,
        with_sensor=not args.no_sensor,
        status=status,
        signing_key=_key(args.signing_key),
    )
    async with fake:
        bound = ", ".join(f"{e} -> {fake.hub.bound.get(str(e))}" for e in fake.endpoints)
        # said whatever the log level: whoever started it waits for this line
        print(f"fakeautopilot: fake {args.flavour} serving on {bound}", file=sys.stderr, flush=True)
        try:
            await fake.wait_closed()
        finally:  # what it would not take, for whoever reads its log
            print(f"fakeautopilot: {fake.refused_line()}", file=sys.stderr, flush=True)


def _main_serve(argv: Sequence[str]) -> int:
    args = build_parser().parse_args(argv)
    _logging(args.verbose)
    mission = load_sim_mission(args.mission)
    faults = _faults_with_flags(mission, args)
    sim = mission.sim.model_copy(update={"faults": faults})
    mission = mission.model_copy(update={"sim": sim})
    try:
        asyncio.run(_until_terminated(_serve(args, mission)))
    except (ValueError, OSError) as exc:  # a bad argument; an endpoint or --tlog that won't open
        print(f"fakeautopilot: {exc}", file=sys.stderr)
        return 2
    return 0


def _main_sensor(argv: Sequence[str]) -> int:
    p = argparse.ArgumentParser(
        prog="fakeautopilot sensor", description="The radiation sensor, standalone."
    )
    p.add_argument("mission", type=Path)
    p.add_argument("--attach", required=True, metavar="URL", help="udpin:|udpout:|tcp:HOST:PORT")
    p.add_argument("--speedup", type=float, default=1.0, help="the autopilot's speedup")
    p.add_argument("--system-id", type=int, default=1, help="until the autopilot's is known")
    p.add_argument(
        "--signing-key",
        type=Path,
        metavar="FILE",
        help="MAVLink 2 signing key: 32 bytes, or a passphrase (SHA-256); take signed only",
    )
    p.add_argument("-v", "--verbose", action="count", default=0)
    args = p.parse_args(argv)
    _logging(args.verbose + 1)  # what it heard and sent, on stderr
    mission = load_sim_mission(args.mission)
    try:
        key = _key(args.signing_key)
    except ValueError as exc:
        print(f"fakeautopilot sensor: --signing-key {exc}", file=sys.stderr)
        return 2

    async def run() -> None:
        from fakeautopilot.sensor_node import SensorNode

        async with SensorNode(
            mission, args.attach, speedup=args.speedup, system_id=args.system_id, signing_key=key
        ) as node:
            await node.wait_closed()

    try:
        asyncio.run(_until_terminated(run()))
    except (ValueError, OSError) as exc:
        print(f"fakeautopilot sensor: {exc}", file=sys.stderr)
        return 2
    return 0


def _main_truth(argv: Sequence[str]) -> int:
    p = argparse.ArgumentParser(
        prog="fakeautopilot truth", description="Ground-truth boundary as CSV."
    )
    p.add_argument("mission", type=Path)
    p.add_argument("--beta", type=float, required=True, help="threshold [counts]")
    p.add_argument("--out", type=Path, required=True)
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        "--interior", type=float, nargs=2, metavar=("X", "Y"), help="a point inside [m]"
    )
    where.add_argument(
        "--near", type=float, nargs=2, metavar=("X", "Y"), help="a point on the boundary [m]"
    )
    p.add_argument("--spacing-m", type=float, default=None, help="grid [m]: the field's own")
    p.add_argument(
        "--height-m",
        type=float,
        default=None,
        help="an aerial detector's height [m]: the level set it sees from there (default 30)",
    )
    args = p.parse_args(argv)
    from fakeautopilot.field import build_field

    mission = load_sim_mission(args.mission)
    field = build_field(mission, altitude_m=args.height_m)
    try:
        ring = field.truth_boundary(
            args.beta, args.interior, near_m=args.near, spacing_m=args.spacing_m
        )
    except ValueError as exc:
        print(f"fakeautopilot truth: {args.mission}: {exc}", file=sys.stderr)
        return 1
    args.out.parent.mkdir(parents=True, exist_ok=True)
    np.savetxt(args.out, ring, delimiter=",", header="x_east_m,y_north_m", comments="", fmt="%.6f")
    perimeter = float(np.sum(np.hypot(*np.diff(ring, axis=0).T)))
    print(
        f"wrote {args.out}: the closed boundary at beta={args.beta:g}, "
        f"{len(ring)} points, {perimeter:.2f} m long"
    )
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``fakeautopilot`` console script.

    Exit status: 0 done (SIGINT and SIGTERM shut down cleanly, files closed),
    1 no truth boundary, 2 bad mission file or arguments.
    """
    args = list(sys.argv[1:] if argv is None else argv)
    commands = {"sensor": _main_sensor, "truth": _main_truth}
    try:
        if args and args[0] in commands:
            return commands[args[0]](args[1:])
        return _main_serve(args)
    except ConfigError as exc:
        print(f"fakeautopilot: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
