"""Real flight stacks for the tests: ArduCopter SITL and PX4 SITL (SIH), run as child processes.

Each stack is found by an environment variable (``ISOLINE_ARDUPILOT_SITL``:
the ``arducopter`` binary, its ``copter.parm`` beside it or in
``ISOLINE_ARDUPILOT_PARAMS``; ``ISOLINE_PX4_SITL``: the ``px4`` binary, its
``etc`` beside its ``bin``), started in a temporary directory, and stopped
by its own pid. The companion (``companion fly``) and the standalone sensor
(``fakeautopilot sensor``) are the installed commands, as a crew runs them;
the sensor attaches to the stack's second MAVLink port. See docs/sitl.md.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml
from harness import merge  # tests/integration, on the path as for test_sitl

from companion.flight.fake_process import die_with_parent  # PR_SET_PDEATHSIG, as the fake has

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent


def ardupilot_binary() -> Path | None:
    value = os.environ.get("ISOLINE_ARDUPILOT_SITL")
    return Path(value) if value else None


def ardupilot_params(binary: Path) -> Path:
    """copter.parm: ``ISOLINE_ARDUPILOT_PARAMS``, beside the binary, or in its source tree."""
    if value := os.environ.get("ISOLINE_ARDUPILOT_PARAMS"):
        return Path(value)
    for candidate in (
        binary.parent / "copter.parm",
        binary.parents[3] / "Tools" / "autotest" / "default_params" / "copter.parm",
    ):
        if candidate.exists():
            return candidate
    raise FileNotFoundError(f"no copter.parm beside {binary}; set ISOLINE_ARDUPILOT_PARAMS")


def px4_binary() -> Path | None:
    value = os.environ.get("ISOLINE_PX4_SITL")
    return Path(value) if value else None


@dataclass(frozen=True)
class Stack:
    """A running SITL: where the companion and the sensor connect."""

    name: str  # "ardupilot" or "px4"
    companion_url: str
    sensor_url: str
    speedup: float
    log: Path


def mission_at(base: str, directory: Path, origin: dict[str, float], **mission: Any) -> Path:
    """A bundled mission placed at ``origin`` (the SITL's home), with overrides of ``mission``."""
    data = yaml.safe_load((ROOT / "missions" / base).read_text())
    data["origin"] = origin
    raster = data.get("sim", {}).get("field", {}).get("raster")
    if raster is not None:  # relative to the mission file, which moves
        raster["path"] = str(ROOT / "missions" / raster["path"])
    # merged, not replaced: a tracker override keeps the file's own contour keys (the
    # field missions' `second_look_check_count: 0` was lost to `tracker={"method": ...}`)
    data["mission"] = merge(data.get("mission", {}), mission)
    path = directory / f"sitl-{base}"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


@contextlib.contextmanager
def ardupilot(origin: dict[str, float], *, speedup: float = 5.0) -> Iterator[Stack]:
    """ArduCopter SITL at ``origin``: the companion on TCP 5760, the sensor on 5762."""
    binary = ardupilot_binary()
    assert binary is not None
    home = f"{origin['lat_deg']},{origin['lon_deg']},{origin['alt_m']},0"
    with tempfile.TemporaryDirectory(prefix="isoline-ardupilot-") as run:
        log = Path(run) / "arducopter.log"
        # a survey's battery: SITL's 3.3 Ah reads 24 % after the 350 s of a step-mode loop
        survey = Path(run) / "isoline.parm"
        survey.write_text("BATT_CAPACITY 20000\n")
        cmd = [
            str(binary), "--model", "+", "--speedup", f"{speedup:g}", "-I0", "-w",
            "--home", home, "--defaults", f"{ardupilot_params(binary)},{survey}",
        ]  # fmt: skip
        with _child(cmd, cwd=Path(run), log=log):
            yield Stack("ardupilot", "tcp:127.0.0.1:5760", "tcp:127.0.0.1:5762", speedup, log)


PX4_HOME = {"lat_deg": 47.397742, "lon_deg": 8.545594, "alt_m": 488.0}  # SIH_LOC_LAT0/LON0


@contextlib.contextmanager
def px4(*, speed_factor: float = 5.0) -> Iterator[Stack]:
    """PX4 SITL (SIH quadrotor) at its home ``PX4_HOME``: companion on 14540, sensor on 14550."""
    binary = px4_binary()
    assert binary is not None
    etc = binary.parents[1] / "etc"
    with tempfile.TemporaryDirectory(prefix="isoline-px4-") as run:
        log = Path(run) / "px4.log"
        env = {
            **os.environ,
            "PX4_SIM_MODEL": "sihsim_quadx",
            "PX4_SIMULATOR": "sihsim",
            "HEADLESS": "1",
            "PX4_PARAM_SDLOG_MODE": "-1",
            # a survey's battery: SIH's simulated one drains to half in 60 s and holds
            # there (SIM_BAT_DRAIN, SIM_BAT_MIN_PCT), and the battery-swap forecast,
            # learning that drain, lands the vehicle at 51 %; an hour's drain instead
            "PX4_PARAM_SIM_BAT_DRAIN": "3600",
            "PX4_SIM_SPEED_FACTOR": f"{speed_factor:g}",
        }
        cmd = [str(binary), "-d", "-i", "0", "-w", run, str(etc)]
        with _child(cmd, cwd=Path(run), log=log, env=env):
            yield Stack("px4", "udpin:127.0.0.1:14540", "udpin:127.0.0.1:14550", speed_factor, log)


@contextlib.contextmanager
def _child(
    cmd: list[str], *, cwd: Path, log: Path, env: dict[str, str] | None = None
) -> Iterator[subprocess.Popen[bytes]]:
    with log.open("wb") as fh:
        child = subprocess.Popen(
            cmd,
            cwd=cwd,
            stdout=fh,
            stderr=subprocess.STDOUT,
            env=env,
            start_new_session=True,
            preexec_fn=die_with_parent,  # a killed test run leaves no stack behind
        )
        try:
            yield child  # the companion's link retries until the stack listens
        finally:
            _stop(child)


def _stop(child: subprocess.Popen[Any]) -> None:
    """SIGTERM its process group, then SIGKILL: never a SITL left behind."""
    with contextlib.suppress(ProcessLookupError):
        os.killpg(child.pid, signal.SIGTERM)
    try:
        child.wait(timeout=10)
    except subprocess.TimeoutExpired:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(child.pid, signal.SIGKILL)
        child.wait()


@dataclass
class Flown:
    """One ``companion fly`` against a SITL."""

    exit_code: int
    summary: dict[str, Any]
    text: str
    sensor_log: str


def fly(
    stack: Stack,
    mission: Path,
    out: Path,
    *,
    method: str | None = None,
    truth: Path | None = None,
    sensor: bool = True,
    timeout_s: float = 900.0,
) -> Flown:
    """``companion fly`` against ``stack``, with the standalone sensor on its second port."""
    cmd = [
        str(BIN / "companion"), "fly", str(mission), "--connect", stack.companion_url,
        "--speedup", f"{stack.speedup:g}", "--out", str(out),
    ]  # fmt: skip
    if method is not None:
        cmd += ["--method", method]
    if truth is not None:
        cmd += ["--truth", str(truth)]
    out.parent.mkdir(parents=True, exist_ok=True)
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    sensor_log = out.parent / f"{out.name}.sensor.log"
    with (
        (out.parent / f"{out.name}.companion.log").open("wb") as fh,
        sensor_log.open("wb") as sensor_fh,
    ):
        companion = subprocess.Popen(
            cmd, stdout=fh, stderr=subprocess.STDOUT, env=env, preexec_fn=die_with_parent
        )
        # ArduPilot's second port listens once the first has a client and the vehicle
        # boots: the sensor's tcp: link retries until it does, so no wait here
        node = None
        if sensor:
            node = subprocess.Popen(
                [
                    str(BIN / "fakeautopilot"),
                    "sensor",
                    str(mission),
                    "--attach",
                    stack.sensor_url,
                    "--speedup",
                    f"{stack.speedup:g}",
                ],
                stdout=subprocess.DEVNULL,
                stderr=sensor_fh,
                # a sensor left by a killed run holds its port: the next run's fails
                preexec_fn=die_with_parent,
            )
        try:
            code = companion.wait(timeout=timeout_s)
        finally:
            if companion.poll() is None:
                companion.kill()
                companion.wait()
            if node is not None:
                node.terminate()
                node.wait(timeout=10)
    text = (out.parent / f"{out.name}.companion.log").read_text()
    summary_path = out / "summary.json"
    summary = json.loads(summary_path.read_text()) if summary_path.exists() else {}
    return Flown(code, summary, text, sensor_log.read_text() if sensor else "")


def truth_for(mission: Path, beta: float, out: Path) -> Path:
    """The ground truth at ``beta`` (``fakeautopilot truth``)."""
    subprocess.run(
        [
            str(BIN / "fakeautopilot"),
            "truth",
            str(mission),
            "--beta",
            f"{beta:g}",
            "--out",
            str(out),
        ],
        check=True,
        capture_output=True,
    )
    return out
