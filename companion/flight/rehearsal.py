"""``companion demo``: start the bundled fake autopilot for a mission, fly it, score it."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from companion.config import MissionFile
from companion.flight.fake_process import fake_autopilot
from companion.flight.over_link import FlightLimits, run_flight
from companion.mission.flight_outputs import write_flight_outputs
from companion.mission.outcome import MissionOutcome
from companion.mission.resume import Resumed
from companion.sensors.rehearsal import rehearsal_for

__all__ = ["demo"]


def demo(
    mission_path: Path,
    mission: MissionFile,
    out: Path,
    *,
    flavour: str,
    speedup: float,
    unattended: FlightLimits | None = None,
    resume: Resumed | None = None,
    journal: Path | None = None,
    linger_s: float = 0.0,
    live: tuple[str, int] | None = None,
) -> tuple[MissionOutcome, dict[str, Any]]:
    """Start the fake autopilot for ``mission``, fly it, stop it, score the result.

    ``unattended``: as a sweep's task (:func:`run_flight`). ``resume``: continue
    the flight recorded in ``out``, against a fresh fake autopilot (on the
    ground, its battery new: a battery swap), whose log is
    ``fakeautopilot-N.log`` (N: the part). ``journal``: the fake autopilot's
    journal goes there, and it lingers ``linger_s`` of sim time after the
    flight (:func:`fake_autopilot`). ``live``: the live map's (host, port).
    """
    from companion.simulation import map_grid, mission_field, truth_rings

    out.mkdir(parents=True, exist_ok=True)
    # the child reads the same mission, with the CLI's overrides applied; with a signing
    # key, it holds the same key and (PX4) requires signing, MAV_SIGN_CFG 2
    signing = mission.link.signing
    data = mission.model_dump(mode="json")
    if signing is not None:
        data["sim"]["vehicle"]["sign_cfg"] = 2
    resolved = out / "mission.resolved.yaml"
    resolved.write_text(yaml.safe_dump(data, sort_keys=False))
    the_field = mission_field(mission)
    # a detector of the companion's own (sensor.source) is played from the fake's readings
    stand_in = rehearsal_for(mission.sensor)
    if stand_in is not None and unattended is None:
        print(f"sensor: {stand_in.where}, the demo's stand-in for {mission.sensor.source.kind}")
    with fake_autopilot(
        resolved,
        flavour=flavour,
        speedup=speedup,
        log=out / ("fakeautopilot.log" if resume is None else f"fakeautopilot-{resume.part}.log"),
        signing_key=None if signing is None else signing.key_file,
        journal=journal,
        linger_s=linger_s,
    ) as port:
        outcome = run_flight(
            mission,
            f"udpout:127.0.0.1:{port}",
            out,
            speedup,
            lockstep=True,
            unattended=unattended,
            resume=resume,
            rehearsal=stand_in,
            live=live,
        )
    truth = None
    if outcome.beta is not None:
        rings = truth_rings(
            the_field, outcome.beta, mission.mission.start_m, mission.mission.threshold
        )
        truth = None if rings is None else rings[0]
    grid, label = map_grid(the_field)
    summary, written = write_flight_outputs(
        out,
        mission,
        outcome,
        truth_m=truth,
        field_grid=grid,
        field_label=label,
        title=f"{mission_path.name}: {mission.mission.tracker.label}, {flavour} (MAVLink)",
    )
    summary["files"] = [str(p) for p in [*written, out / "flight.jsonl"]]
    return outcome, summary
