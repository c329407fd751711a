"""Resume after a crash, at many kill points: how the resumed map compares with the unbroken one.

    python benchmarks/resume_points.py [--mission missions/demo.yaml] [--out out/resume_points]
        [--readings 10,14,18,22,26,30,35,40,45,50,55,60,65,70,75]

Flies ``companion demo MISSION --speedup 200`` (in lockstep: the same flight
on any host) once unbroken; then, for each N, what a SIGKILL after the
tracker's Nth reading leaves (its ``flight.jsonl`` up to that reading's status
record, the last line torn), and ``companion demo MISSION --resume DIR`` from
there on a fresh fake autopilot. Prints, per kill point, the resumed flight's
outcome and its Hausdorff and mean distance against the unbroken flight's
(``tests/integration/test_resume.py`` kills the process for real, at 30, 60
and 90 % of the loop).
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path
from typing import Any


def demo(mission: Path, out: Path, *extra: str) -> dict[str, Any]:
    cmd = [sys.executable, "-m", "companion.cli", "demo", str(mission), "--speedup", "200"]
    subprocess.run([*cmd, "--out", str(out), *extra], capture_output=True, check=False)
    summary: dict[str, Any] = json.loads((out / "summary.json").read_text())
    return summary


def cut_after(record: Path, readings: int, into: Path) -> None:
    """``record`` up to the status of its ``readings``-th reading, then a torn line."""
    kept = []
    for line in record.read_text().splitlines():
        kept.append(line)
        row = json.loads(line)
        if row.get("kind") == "status" and row.get("samples", 0) >= readings:
            break
    into.mkdir(parents=True, exist_ok=True)
    (into / "flight.jsonl").write_text("\n".join(kept) + '\n{"kind": "measurement", "t": 3')


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--mission", type=Path, default=Path("missions/demo.yaml"))
    parser.add_argument("--out", type=Path, default=Path("out/resume_points"))
    parser.add_argument("--readings", default="10,14,18,22,26,30,35,40,45,50,55,60,65,70,75")
    args = parser.parse_args(argv)
    whole = demo(args.mission, args.out / "unbroken")
    h0, d0 = whole["evaluation"]["hausdorff_m"], whole["evaluation"]["mean_distance_m"]
    print(
        f"unbroken: {whole['outcome']}, {whole['samples']} samples, Hausdorff {h0:.3f} m, "
        f"mean distance {d0:.4f} m\n"
    )
    print(
        "| readings before the kill | outcome | Hausdorff (m) | x unbroken | mean distance (m) "
        "| x unbroken |\n|---|---|---|---|---|---|"
    )
    ratios = []
    for n in (int(k) for k in args.readings.split(",")):
        directory = args.out / f"killed-{n}"
        cut_after(args.out / "unbroken" / "flight.jsonl", n, directory)
        resumed = demo(args.mission, directory, "--resume", str(directory))
        h, d = resumed["evaluation"]["hausdorff_m"], resumed["evaluation"]["mean_distance_m"]
        ratios.append(h / h0)
        print(
            f"| {n} | {resumed['outcome']} | {h:.3f} | {h / h0:.2f} | {d:.4f} | {d / d0:.2f} |",
            flush=True,
        )
    over = sum(r > 1.2 for r in ratios)
    print(
        f"\nmedian {statistics.median(ratios):.2f}x the unbroken Hausdorff, {over} of "
        f"{len(ratios)} over 1.2x, worst {max(ratios):.2f}x"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
