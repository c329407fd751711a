"""The crew's live map as a person sees it: headless Chromium during a demo (issue 34).

``companion demo ... --live`` serves the page; a real browser (Debian's
chromium, driven through chromium-driver by Selenium) loads it while the
demo flies and the test reads what the page shows: the vehicle's marker
moving, the readings in order, the boundary's polygon after the closure with
the summary's area, the outcome. Screenshots at three moments go under the
test's output. ``companion view`` serves the same page for the finished
flight; a page whose companion goes away says so, and reconnects.

Skipped where chromium, its driver or Selenium is missing (``apt-get install
chromium chromium-driver``; Selenium is in the ``dev`` extra).
"""

from __future__ import annotations

import contextlib
import http.client
import json
import os
import shutil
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[2]
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
DRIVER = shutil.which("chromedriver")
webdriver = pytest.importorskip("selenium.webdriver")
pytestmark = [
    pytest.mark.skipif(CHROMIUM is None or DRIVER is None, reason="no chromium/chromedriver"),
    pytest.mark.xdist_group("made_demo"),  # its flight against make demo's
]
FLIGHT_WAIT_S = 600.0  # bounds on the test, never measurements: a loaded host is slow
PAGE_WAIT_S = 60.0


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@contextlib.contextmanager
def _browser() -> Iterator[Any]:
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service

    options = Options()
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--window-size=1200,800"):
        options.add_argument(arg)
    options.binary_location = CHROMIUM
    driver = webdriver.Chrome(options=options, service=Service(DRIVER))
    try:
        yield driver
    finally:
        driver.quit()


class _Companion:
    """``companion ARGS...`` in a child process, its output read as it comes (never blocked)."""

    def __init__(self, *args: str) -> None:
        env = {**os.environ, "PYTHONUNBUFFERED": "1"}
        self.process = subprocess.Popen(
            [sys.executable, "-m", "companion.cli", *args],
            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env,
        )  # fmt: skip
        self.lines: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.process.stdout is not None
        for line in self.process.stdout:
            self.lines.append(line)

    def wait_line(self, start: str) -> str:
        deadline = time.monotonic() + FLIGHT_WAIT_S
        while time.monotonic() < deadline:
            found = [line for line in self.lines if line.startswith(start)]
            if found:
                return found[0]
            if self.process.poll() is not None and not self._reader.is_alive():
                break
            time.sleep(0.05)
        raise AssertionError(f"the companion did not say {start!r}: {''.join(self.lines)}")

    def stop(self) -> None:
        self.process.kill()
        self.process.wait()
        self._reader.join(timeout=10)
        assert self.process.stdout is not None
        self.process.stdout.close()


def _page(driver: Any) -> dict[str, Any]:
    """What the page shows now (its state, and the panel's text)."""
    return driver.execute_script(
        "const s = window.isoline, v = document.querySelector('.vehicle');"
        "return {readings: s.readings.length, times: s.times, outcome: s.outcome,"
        " area: s.area_m2, track: s.track.length,"
        " link: document.getElementById('link').textContent,"
        " panel: document.getElementById('panel').innerText,"
        " vehicle: v ? v.getBoundingClientRect().x + ',' + v.getBoundingClientRect().y : null,"
        " vehicle_xy: s.track.length ? s.track[s.track.length - 1] : null,"
        " polygons: document.querySelectorAll('path.leaflet-interactive').length};"
    )


def _until(driver: Any, what: str, condition: Any, wait_s: float) -> dict[str, Any]:
    deadline = time.monotonic() + wait_s
    while time.monotonic() < deadline:
        shown = _page(driver)
        if condition(shown):
            return shown
        time.sleep(0.05)
    raise AssertionError(f"the page never showed {what}: {_page(driver)}")


def test_the_live_page_shows_the_vehicle_the_readings_the_polygon_and_the_outcome(
    tmp_path: Path, made_demo: Any
) -> None:
    port = _free_port()
    out = tmp_path / "demo"
    demo = _Companion(
        "demo", "missions/demo.yaml", "--out", str(out), "--speedup", "5",
        "--live", f"127.0.0.1:{port}",
    )  # fmt: skip
    try:
        demo.wait_line("live map: ")
        with _browser() as driver:
            driver.get(f"http://127.0.0.1:{port}/")
            first = _until(driver, "the track", lambda s: s["track"] > 0, FLIGHT_WAIT_S)
            driver.save_screenshot(str(tmp_path / "1_track.png"))
            positions = {tuple(first["vehicle_xy"])}
            moved = _until(
                driver,
                "the vehicle moving",
                lambda s: positions.add(tuple(s["vehicle_xy"])) or len(positions) >= 3,
                FLIGHT_WAIT_S,
            )
            assert moved["link"] == "live"
            closed = _until(driver, "the boundary", lambda s: s["area"] is not None, FLIGHT_WAIT_S)
            driver.save_screenshot(str(tmp_path / "2_boundary.png"))
            assert closed["outcome"] is None  # the polygon came before the end
            assert "boundary: area" in closed["panel"]
            done = _until(driver, "the outcome", lambda s: s["outcome"], FLIGHT_WAIT_S)
            driver.save_screenshot(str(tmp_path / "3_outcome.png"))
        assert demo.process.wait(timeout=FLIGHT_WAIT_S) == 0
    finally:
        demo.stop()
    summary = json.loads((out / "summary.json").read_text())
    assert done["outcome"] == "done" and "outcome: done" in done["panel"]
    assert done["times"] == sorted(done["times"]) and done["readings"] == summary["samples"]
    assert done["area"] == pytest.approx(summary["boundary_area_m2"], abs=0.05)
    assert f"area {summary['boundary_area_m2']:.1f} m²" in done["panel"]
    # the page did not change the flight: make demo's, to the reading (lockstep)
    assert summary["samples"] == made_demo.summary["samples"]
    hausdorff_m = summary["evaluation"]["hausdorff_m"]
    assert hausdorff_m == pytest.approx(made_demo.summary["hausdorff_m"], rel=1e-9)


def test_view_serves_a_finished_flight_read_only_and_a_page_that_loses_it_reconnects(
    tmp_path: Path, made_demo: Any
) -> None:
    port = _free_port()
    where = f"127.0.0.1:{port}"
    view = _Companion("view", str(made_demo.out), "--live", where)
    try:
        view.wait_line(f"{made_demo.out}: ")
        conn = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
        conn.request("POST", "/events", body=b"{}")
        assert conn.getresponse().status == 405  # read-only: nothing on it commands
        conn.close()
        with _browser() as driver:
            driver.get(f"http://{where}/")
            shown = _until(driver, "the flight", lambda s: s["outcome"], PAGE_WAIT_S)
            assert shown["readings"] == made_demo.summary["samples"]
            assert shown["polygons"] >= 2  # the boundary and its band
            driver.save_screenshot(str(tmp_path / "view.png"))
            view.stop()
            _until(driver, "the lost link", lambda s: "lost" in s["link"], PAGE_WAIT_S)
            view = _Companion("view", str(made_demo.out), "--live", where)
            view.wait_line(f"{made_demo.out}: ")
            back = _until(driver, "the link back", lambda s: s["link"] == "live", PAGE_WAIT_S)
            assert back["readings"] == made_demo.summary["samples"]  # redrawn, not doubled
    finally:
        view.stop()
