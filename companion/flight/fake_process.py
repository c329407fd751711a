"""The bundled fake autopilot as a child process: its start, its process group, its journal.

``demo`` (and a sweep's MAVLink flights, through it) flies against it on
loopback UDP; the benchmarks and tests that need a fake on a port start it here.
"""

from __future__ import annotations

import contextlib
import ctypes
import json
import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

from companion.errors import FakeAutopilotFailed

__all__ = ["die_with_parent", "fake_autopilot", "journal_t", "wait_until_serving"]

_CHILD_START_TIMEOUT_S = 60.0  # the fake autopilot's start-up [s, wall]

_SERVING_PORT = re.compile(rb"serving on udpin:127\.0\.0\.1:0 -> \('127\.0\.0\.1', (\d+)\)")


@contextlib.contextmanager
def fake_autopilot(
    mission_path: Path,
    *,
    flavour: str,
    speedup: float,
    log: Path,
    signing_key: Path | None = None,
    journal: Path | None = None,
    linger_s: float = 0.0,
) -> Iterator[int]:
    """The bundled fake autopilot as a child process on loopback; yields its UDP port.

    The child binds a port the kernel picks (``udpin:127.0.0.1:0``) and says
    which in its log, so two flights on one host never race for one. It runs
    in a session of its own (a Ctrl-C at the terminal is the companion's to
    act on: it flies the vehicle home), is stopped with its whole process
    group when the flight ends, however it ends, and on Linux dies with the
    process that started it (``PR_SET_PDEATHSIG``), so a companion killed
    outright (a sweep's worker SIGKILLed) leaves no fake behind. With
    ``signing_key`` it signs with that key (and checks, as its mission says);
    with ``journal`` it writes its journal there (``fakeautopilot --journal``),
    and is left running ``linger_s`` of sim time after the flight (by its
    journal's clock; 30 s of wall time at most), for its own failsafes to act.
    """
    extra = [] if signing_key is None else ["--signing-key", str(signing_key)]
    extra += [] if journal is None else ["--journal", str(journal)]
    cmd = [
        sys.executable,
        "-m",
        "fakeautopilot.cli",
        str(mission_path),
        "--listen",
        "udpin:127.0.0.1:0",
        "--flavour",
        flavour,
        "--speedup",
        f"{speedup:g}",
        "--lockstep",
        "--no-status",
        *extra,
    ]
    with log.open("wb") as fh:
        child = subprocess.Popen(
            cmd,
            stdout=fh,
            stderr=subprocess.STDOUT,
            start_new_session=True,
            preexec_fn=die_with_parent,  # one prctl between fork and exec
        )
        try:
            yield wait_until_serving(child, log)
            if journal is not None and linger_s > 0:
                linger(journal, linger_s)
        finally:
            stop_group(child)


def journal_t(journal: Path) -> float:
    """The sim time of a fake autopilot's journal's last whole line [s]; 0 before there is one."""
    try:
        lines = journal.read_bytes().splitlines()
    except OSError:
        return 0.0
    for line in reversed(lines[-3:]):
        with contextlib.suppress(ValueError, KeyError):
            return float(json.loads(line)["t"])
    return 0.0


def linger(journal: Path, sim_s: float, wall_s: float = 30.0) -> None:
    until, deadline = journal_t(journal) + sim_s, time.monotonic() + wall_s
    while journal_t(journal) < until and time.monotonic() < deadline:
        time.sleep(0.05)


def die_with_parent() -> None:
    """In the child, before exec: SIGKILL it when its parent thread exits (Linux only).

    ``prctl`` is looked up in the parent (:data:`_PRCTL`): between fork and exec
    the child only calls it.
    """
    if _PRCTL is not None:
        _PRCTL(_PR_SET_PDEATHSIG, signal.SIGKILL)


_PR_SET_PDEATHSIG = 1  # <linux/prctl.h>
_PRCTL = ctypes.CDLL(None).prctl if sys.platform.startswith("linux") else None


def stop_group(child: subprocess.Popen[bytes]) -> None:
    """SIGTERM the child's process group, SIGKILL it after 10 s, and reap the child."""
    for sig, wait_s in ((signal.SIGTERM, 10.0), (signal.SIGKILL, None)):
        with contextlib.suppress(ProcessLookupError):
            os.killpg(child.pid, sig)
        try:
            child.wait(timeout=wait_s)
            return
        except subprocess.TimeoutExpired:
            continue


def wait_until_serving(
    child: subprocess.Popen[bytes], log: Path, timeout_s: float = _CHILD_START_TIMEOUT_S
) -> int:
    """Block until the child says it serves (its log line), in wall time; its UDP port.

    The flight's own connect timeout runs on the sim clock: at ``--speedup
    25`` its 30 s are 1.2 s of wall time, less than a loaded machine needs to
    start a Python process.
    """
    deadline = time.monotonic() + timeout_s
    while (found := _SERVING_PORT.search(log.read_bytes())) is None:
        if child.poll() is not None:
            raise FakeAutopilotFailed(
                f"the fake autopilot exited with {child.returncode}{_last_line(log)} (see {log})"
            )
        if time.monotonic() > deadline:
            raise FakeAutopilotFailed(
                f"the fake autopilot did not start within {timeout_s:g} s (see {log})"
            )
        time.sleep(0.05)
    return int(found.group(1))


def _last_line(log: Path) -> str:
    """``: `` and the log's last line, what the fake said before it stopped; or ''."""
    lines = [line for line in log.read_text(errors="replace").splitlines() if line.strip()]
    return f": {lines[-1].strip()}" if lines else ""
