"""A soak: N missions back to back through MAVLink, each under a random fault plan.

    python benchmarks/soak.py --missions 50 [--seed 24] [--speedup 200] [--out out/soak]

Each mission is ``companion demo``'s flight (the fake PX4 or ArduPilot as a
child process on loopback UDP, in lockstep; the companion in this process,
so that its memory is measured across all the missions), of
``missions/demo.yaml`` with a fault plan drawn from ``(seed, mission)``:

- always: packet loss 0-30 % each way, duplicates 0-5 %, reordering 0-5 %;
- one fault kind in turn, and each other with probability 0.2: a link
  blackout of 1-10 s mid-loop; sensor garbage (NaN, negative, spikes; 2-15 %
  of readings); sensor dropouts (1-5 %, and a silence of 1-6 s); GPS lost
  for 2-15 s; an autopilot reboot mid-loop; the companion killed with
  SIGKILL mid-loop and started again with ``companion fly --resume``
  (skipped, and said so, while ``companion fly`` has no ``--resume``).

Each mission must end ``done`` or ``aborted`` with the vehicle safe, judged
from the fake's journal 60 s of sim time after the companion's end (landed
and disarmed, or in RTL or LAND: PX4's offboard-loss failsafe holds 5 s
before it lands, so a vehicle the companion left in Hold is judged once it
has acted), and every
reading the fake's sensor let out while a companion was connected must be in
a ``flight.jsonl`` (``benchmarks/soak_check.py``). Printed: a row a mission
(outcome, faults, readings sent/recorded/lost, the vehicle at the end, CPU
and RSS) and the totals; written: ``OUT/soak.jsonl`` (a row a mission) and
``OUT/soak.md`` (the table). Exit 0 when every mission passed, 1 otherwise.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import resource
import signal
import subprocess
import sys
import time
import traceback
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))

from soak_check import ReadingTally, tally_readings, vehicle_end

from companion.config import load_mission
from companion.flight import FlightLimits, demo, fake_autopilot, journal_t

ROOT = Path(__file__).resolve().parents[1]
KINDS = ("blackout", "sensor_garbage", "sensor_dropout", "gps_loss", "reboot", "kill_resume")
LOOP_S = (20.0, 45.0)  # the demo's loop [s, sim]: 14-47 s, later when the link is lossy
MISSION_TIMEOUT_S = 600.0  # wall [s]: a mission that takes longer has hung
LINGER_S = 60.0  # sim [s] the fake runs on after the flight: its own failsafes act, then judged


@dataclass
class Plan:
    """One mission's flavour and faults, drawn from its seed."""

    index: int
    seed: int
    flavour: str
    faults: dict[str, Any]
    kinds: list[str]
    kill_at_s: float | None = None  # sim time of the companion's SIGKILL

    def describe(self) -> str:
        link = self.faults["link"]
        up, down = link["loss_up_probability"], link["loss_down_probability"]
        parts = [f"loss {100 * up:.0f}/{100 * down:.0f}%"]
        for b in link.get("blackouts", []):
            parts.append(f"blackout {b['start_s']:.0f}+{b['duration_s']:.1f}s")
        sensor = self.faults.get("sensor", {})
        if sensor.get("garbage_probability"):
            parts.append(f"garbage {100 * sensor['garbage_probability']:.0f}%")
        if sensor.get("dropout_probability"):
            w = sensor["dropouts"][0]
            parts.append(
                f"dropout {100 * sensor['dropout_probability']:.0f}%"
                f" +{w['start_s']:.0f}+{w['duration_s']:.1f}s"
            )
        for g in self.faults.get("gps_loss", []):
            parts.append(f"gps lost {g['start_s']:.0f}+{g['duration_s']:.1f}s")
        for r in self.faults.get("reboots", []):
            parts.append(f"reboot {r['at_s']:.0f}s")
        if self.kill_at_s is not None:
            parts.append(f"kill-9 {self.kill_at_s:.0f}s")
        elif "kill_resume" in self.kinds:
            parts.append("kill-9 SKIPPED (no --resume)")
        return ", ".join(parts)


def draw_plan(seed: int, index: int, *, resume: bool) -> Plan:
    """Mission ``index``'s plan: the same for the same ``(seed, index)``."""
    rng = np.random.default_rng([seed, index])
    flavour = "px4" if rng.random() < 0.5 else "ardupilot"
    link: dict[str, Any] = {
        "loss_up_probability": round(float(rng.uniform(0.0, 0.3)), 3),
        "loss_down_probability": round(float(rng.uniform(0.0, 0.3)), 3),
        "duplicate_probability": round(float(rng.uniform(0.0, 0.05)), 3),
        "reorder_probability": round(float(rng.uniform(0.0, 0.05)), 3),
    }
    faults: dict[str, Any] = {"seed": int(rng.integers(2**31)), "link": link}
    primary = KINDS[index % len(KINDS)]
    kinds = [k for k in KINDS if k == primary or rng.random() < 0.2]

    def mid_loop() -> float:
        return round(float(rng.uniform(*LOOP_S)), 1)

    sensor: dict[str, Any] = {}
    kill_at_s = None
    for kind in kinds:
        if kind == "blackout":
            duration = round(float(rng.uniform(1.0, 10.0)), 1)
            link["blackouts"] = [{"start_s": mid_loop(), "duration_s": duration}]
        elif kind == "sensor_garbage":
            sensor["garbage_probability"] = round(float(rng.uniform(0.02, 0.15)), 3)
        elif kind == "sensor_dropout":
            sensor["dropout_probability"] = round(float(rng.uniform(0.01, 0.05)), 3)
            duration = round(float(rng.uniform(1.0, 6.0)), 1)
            sensor["dropouts"] = [{"start_s": mid_loop(), "duration_s": duration}]
        elif kind == "gps_loss":
            duration = round(float(rng.uniform(2.0, 15.0)), 1)
            faults["gps_loss"] = [{"start_s": mid_loop(), "duration_s": duration}]
        elif kind == "reboot":
            faults["reboots"] = [{"at_s": mid_loop()}]
        elif kind == "kill_resume":
            at = mid_loop()  # drawn either way: the other faults do not depend on it
            kill_at_s = at if resume else None
    if sensor:
        faults["sensor"] = sensor
    return Plan(index, seed, flavour, faults, kinds, kill_at_s)


def write_mission(base: Path, plan: Plan, directory: Path) -> Path:
    """``base`` with the plan's faults, and a sensor range that tells a spike, in ``directory``."""
    data = yaml.safe_load(base.read_text())
    data.setdefault("sensor", {})["valid_range"] = [0.0, 5000.0]
    data.setdefault("sim", {})["faults"] = plan.faults
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / "mission.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def has_resume() -> bool:
    """Whether ``companion fly`` takes ``--resume`` (issue 24 item 4)."""
    out = subprocess.run(
        [sys.executable, "-m", "companion.cli", "fly", "--help"],
        capture_output=True,
        text=True,
        check=False,
    )
    return "--resume" in out.stdout


# -- memory and CPU -----------------------------------------------------------------


def _status_kb(key: str) -> int:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith(key + ":"):
            return int(line.split()[1])
    return 0


def reset_peak_rss() -> None:
    """Start VmHWM again from the RSS now (Linux: ``/proc/self/clear_refs``, 5)."""
    with contextlib.suppress(OSError):
        Path("/proc/self/clear_refs").write_text("5")


@dataclass
class Row:
    """One mission's figures."""

    index: int
    flavour: str
    faults: str
    outcome: str
    failsafe: str
    sent: int
    lost_on_link: int
    expected: int
    recorded: int
    rejected: int
    lost: int
    vehicle: str
    safe: bool
    wall_s: float
    companion_cpu_s: float
    children_cpu_s: float
    rss_mb: float
    peak_rss_mb: float
    error: str = ""
    notes: list[str] = field(default_factory=list)

    @property
    def passed(self) -> bool:
        return (
            not self.error and self.outcome in ("done", "aborted") and self.safe and self.lost == 0
        )


def _children_cpu_s() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def fly_killed_and_resumed(
    path: Path, plan: Plan, out: Path, journal: Path, speedup: float
) -> tuple[str, str, list[Path], list[str]]:
    """``companion fly`` SIGKILLed at ``plan.kill_at_s``, then ``--resume``d; the outcome."""
    assert plan.kill_at_s is not None
    notes: list[str] = []
    fly = [sys.executable, "-m", "companion.cli", "fly", str(path), "--speedup", f"{speedup:g}"]
    with fake_autopilot(
        path, flavour=plan.flavour, speedup=speedup, log=out / "fakeautopilot.log", journal=journal
    ) as port:
        url = f"udpout:127.0.0.1:{port}"
        with (out / "companion.log").open("wb") as log:
            first = subprocess.Popen(
                [*fly, "--connect", url, "--out", str(out)], stdout=log, stderr=subprocess.STDOUT
            )
            deadline = time.monotonic() + MISSION_TIMEOUT_S
            while journal_t(journal) < plan.kill_at_s and first.poll() is None:
                if time.monotonic() > deadline:
                    break
                time.sleep(0.02)
            if first.poll() is None:
                os.kill(first.pid, signal.SIGKILL)
                notes.append(f"killed at sim {journal_t(journal):.1f} s")
            else:
                notes.append(f"ended by itself before the kill (exit {first.returncode})")
            first.wait()
            second = subprocess.run(  # appends the second part to out/flight.jsonl
                [*fly, "--connect", url, "--resume", str(out)],
                stdout=log,
                stderr=subprocess.STDOUT,
                timeout=MISSION_TIMEOUT_S,
                check=False,
            )
            notes.append(f"resumed: exit {second.returncode}")
    summary_path = out / "summary.json"
    summary = json.loads(summary_path.read_text()) if summary_path.exists() else {}
    flights = [out / "flight.jsonl"]  # both parts, one record
    return str(summary.get("outcome", "none")), str(summary.get("failsafe") or ""), flights, notes


def fly_one(plan: Plan, base: Path, out: Path, speedup: float) -> Row:
    directory = out / f"m{plan.index:03d}"
    path = write_mission(base, plan, directory)
    journal = directory / "journal.jsonl"
    mission = load_mission(path)
    reset_peak_rss()
    wall0, cpu0, children0 = time.monotonic(), time.process_time(), _children_cpu_s()
    error, notes = "", []
    outcome, failsafe = "none", ""
    flights = [directory / "flight.jsonl"]
    try:
        if plan.kill_at_s is not None:
            outcome, failsafe, flights, notes = fly_killed_and_resumed(
                path, plan, directory, journal, min(speedup, 10.0)
            )
        else:
            result, summary = demo(
                path,
                mission,
                directory,
                flavour=plan.flavour,
                speedup=speedup,
                unattended=FlightLimits(MISSION_TIMEOUT_S),
                journal=journal,
                linger_s=LINGER_S,
            )
            outcome = str(summary["outcome"])
            failsafe = "" if result.failsafe is None else result.failsafe.kind
    except Exception as exc:  # a traceback is a finding: recorded, and the soak goes on
        error = f"{type(exc).__name__}: {exc}"
        (directory / "traceback.txt").write_text(traceback.format_exc())
    wall = time.monotonic() - wall0
    cpu = time.process_time() - cpu0
    children = _children_cpu_s() - children0
    tally = tally_readings(journal, flights) if journal.exists() else ReadingTally()
    end = vehicle_end(journal) if journal.exists() else None
    if tally.lost:
        (directory / "lost.jsonl").write_text("".join(json.dumps(r) + "\n" for r in tally.lost))
    return Row(
        index=plan.index,
        flavour=plan.flavour,
        faults=plan.describe(),
        outcome=outcome,
        failsafe=failsafe,
        sent=tally.sent,
        lost_on_link=tally.lost_on_link,
        expected=tally.expected,
        recorded=tally.recorded,
        rejected=tally.rejected,
        lost=len(tally.lost),
        vehicle="no journal" if end is None else end.describe(),
        safe=end is not None and end.safe,
        wall_s=round(wall, 1),
        companion_cpu_s=round(cpu, 1),
        children_cpu_s=round(children, 1),
        rss_mb=round(_status_kb("VmRSS") / 1024, 1),
        peak_rss_mb=round(_status_kb("VmHWM") / 1024, 1),
        error=error,
        notes=notes,
    )


HEADER = (
    "| # | ap | faults | outcome | sent | link lost | expected | recorded (rejected) | lost "
    "| vehicle at the end | wall s | CPU s (fake) | RSS / peak MB |\n"
    "|---|---|---|---|---|---|---|---|---|---|---|---|---|"
)


def table_row(r: Row) -> str:
    outcome = r.outcome + (f" ({r.failsafe})" if r.failsafe else "")
    if r.error:
        outcome = f"ERROR {r.error}"
    safe = "" if r.safe else " **UNSAFE**"
    return (
        f"| {r.index} | {r.flavour} | {r.faults} | {outcome} | {r.sent} | {r.lost_on_link} "
        f"| {r.expected} | {r.recorded} ({r.rejected}) | {r.lost} | {r.vehicle}{safe} "
        f"| {r.wall_s:.0f} | {r.companion_cpu_s:.0f} ({r.children_cpu_s:.0f}) "
        f"| {r.rss_mb:.0f} / {r.peak_rss_mb:.0f} |"
    )


def totals(rows: list[Row], skipped_kill: int) -> str:
    n = len(rows)
    failed = [r for r in rows if not r.passed]
    outcomes: dict[str, int] = {}
    for r in rows:
        key = r.outcome if not r.failsafe else f"{r.outcome} ({r.failsafe})"
        outcomes[key] = outcomes.get(key, 0) + 1
    wall = sum(r.wall_s for r in rows)
    cpu = sum(r.companion_cpu_s for r in rows)
    children = sum(r.children_cpu_s for r in rows)
    peaks = [r.peak_rss_mb for r in rows]
    rss = [r.rss_mb for r in rows]
    growth = 100.0 * (peaks[-1] - peaks[0]) / peaks[0] if peaks and peaks[0] else 0.0
    late = float(np.median(peaks[-5:])) if peaks else 0.0
    early = float(np.median(peaks[:5])) if peaks else 0.0
    lines = [
        f"missions: {n}, passed {n - len(failed)}, failed {len(failed)}"
        + (f" ({', '.join(str(r.index) for r in failed)})" if failed else ""),
        "outcomes: " + ", ".join(f"{v} {k}" for k, v in sorted(outcomes.items())),
        f"readings: {sum(r.sent for r in rows)} sent, {sum(r.lost_on_link for r in rows)} lost "
        f"on the link (its faults), {sum(r.expected for r in rows)} let out to a connected "
        f"companion, {sum(r.recorded for r in rows)} recorded "
        f"({sum(r.rejected for r in rows)} as rejected), {sum(r.lost for r in rows)} lost",
        f"vehicles left flying without a command source: {sum(not r.safe for r in rows)}",
        f"tracebacks: {sum(bool(r.error) for r in rows)}",
        f"companion kill -9 and --resume: {sum('kill-9' in r.faults for r in rows)} missions "
        f"killed and resumed, {sum('kill-9' in r.faults and r.outcome == 'done' for r in rows)} "
        "of them done"
        + (
            f"; {skipped_kill} skipped (`companion fly --help` has no --resume)"
            if skipped_kill
            else ""
        ),
        f"wall {wall / 60:.1f} min; CPU: companion {cpu:.0f} s ({100 * cpu / wall:.0f} % of a "
        f"core), fake autopilots {children:.0f} s ({100 * children / wall:.0f} %)"
        if wall
        else "",
        f"companion RSS after each mission: first {rss[0]:.0f} MB, last {rss[-1]:.0f} MB, "
        f"max {max(rss):.0f} MB"
        if rss
        else "",
        f"peak RSS a mission: first {peaks[0]:.0f} MB, last {peaks[-1]:.0f} MB "
        f"({growth:+.1f} %), median of the first 5 {early:.0f} MB, of the last 5 "
        f"{late:.0f} MB, max {max(peaks):.0f} MB"
        if peaks
        else "",
    ]
    return "\n".join(line for line in lines if line)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--missions", type=int, default=50)
    parser.add_argument("--seed", type=int, default=24)
    parser.add_argument("--first", type=int, default=0, help="index of the first mission")
    parser.add_argument("--speedup", type=float, default=200.0)
    parser.add_argument("--mission", type=Path, default=ROOT / "missions" / "demo.yaml")
    parser.add_argument("--out", type=Path, default=ROOT / "out" / "soak")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    resume = has_resume()
    note = "" if resume else " (companion fly has no --resume: the kill -9 fault is skipped)"
    print(
        f"soak: {args.missions} missions of {args.mission.name}, seed {args.seed}, "
        f"{args.speedup:g}x in lockstep{note}",
        flush=True,
    )
    print(HEADER, flush=True)
    rows: list[Row] = []
    skipped = 0
    with (args.out / "soak.jsonl").open("w", encoding="utf-8") as fh:
        for index in range(args.first, args.first + args.missions):
            plan = draw_plan(args.seed, index, resume=resume)
            skipped += "kill_resume" in plan.kinds and plan.kill_at_s is None
            row = fly_one(plan, args.mission, args.out, args.speedup)
            rows.append(row)
            print(table_row(row), flush=True)
            fh.write(json.dumps({**asdict(row), "plan": asdict(plan)}) + "\n")
            fh.flush()
    summary = totals(rows, skipped)
    print(summary, flush=True)
    command = "python benchmarks/soak.py " + " ".join(argv if argv is not None else sys.argv[1:])
    (args.out / "soak.md").write_text(
        f"`{command.strip()}`\n\n{HEADER}\n"
        + "\n".join(table_row(r) for r in rows)
        + "\n\n```text\n"
        + summary
        + "\n```\n"
    )
    return 0 if all(r.passed for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
