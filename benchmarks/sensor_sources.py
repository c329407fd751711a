"""``companion demo missions/demo.yaml`` flown from each sensor source, against the MAVLink source.

    python benchmarks/sensor_sources.py [--speedup 200] [--out DIR]

Each flight is the demo with ``sensor.source`` switched: ``mavlink`` (the
fake's NAMED_VALUE_FLOAT, as ``make demo``), ``lines`` over a pseudo-terminal
pair (a regex), ``lines`` over TCP on 127.0.0.1 (a JSON field), and
``radiacode`` (the library decoding RealTimeData frames built from the
simulated readings); ``companion.sensors.rehearsal`` plays the fake's
detector to each as the device would. In lockstep each is one flight on any
host, so one run of each is the figure. Prints the outcome, the Hausdorff
distance, its ratio to the MAVLink source's, the samples and the area.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import tempfile
from pathlib import Path
from typing import Any

import yaml

from companion.config import load_mission
from companion.flight import demo

ROOT = Path(__file__).resolve().parents[1]
SOURCES: dict[str, dict[str, Any]] = {
    "mavlink": {"kind": "mavlink"},
    "lines (pty, regex)": {"kind": "lines", "port": "/dev/ttyUSB0", "baud_rate": 115200,
                           "regex": r"(?P<value>[-+0-9.eE]+|nan)"},
    "lines (tcp, json)": {"kind": "lines", "tcp": "127.0.0.1:4001", "json_field": "rad.counts"},
    "radiacode (replayed frames)": {"kind": "radiacode"},
}  # fmt: skip


def fly(source: dict[str, Any], out: Path, speedup: float) -> dict[str, Any]:
    """The demo from ``source``: its summary."""
    data = yaml.safe_load((ROOT / "missions" / "demo.yaml").read_text())
    data["sensor"] = {"source": source}
    out.mkdir(parents=True, exist_ok=True)
    path = out / "mission.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    with contextlib.redirect_stdout(io.StringIO()):
        _, summary = demo(path, load_mission(path), out / "out", flavour="px4", speedup=speedup)
    return summary


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--speedup", type=float, default=200.0)
    parser.add_argument("--out", type=Path)
    args = parser.parse_args()
    out = args.out or Path(tempfile.mkdtemp(prefix="sensor_sources_"))
    rows = {name: fly(source, out / str(i), args.speedup) for i, (name, source) in
            enumerate(SOURCES.items())}  # fmt: skip
    base = rows["mavlink"]["hausdorff_m"]
    print("| source | outcome | Hausdorff [m] | / MAVLink's | samples | area [m^2] |")
    print("|---|---|---|---|---|---|")
    for name, s in rows.items():
        print(
            f"| {name} | {s['outcome']} | {s['hausdorff_m']:.3f} | {s['hausdorff_m'] / base:.2f}"
            f" | {s['samples']} | {s['boundary_area_m2']:.2f} |"
        )


if __name__ == "__main__":
    main()
