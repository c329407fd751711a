"""Isoline against the real flight stacks: ArduCopter SITL and PX4 SITL (SIH), issue 23.

Each flight is a crew's: ``companion fly`` on the stack's first MAVLink
port, ``fakeautopilot sensor`` on its second, from take-off to landing. Its
Hausdorff distance is held to the same mission flown on the fake autopilot
of that flavour with the fake's GNSS error set to what the stack reports
(GPS_RAW_INT ``h_acc``): the median of three seeds of that error.
"""

from __future__ import annotations

import asyncio
import statistics
import tempfile
from pathlib import Path

import numpy as np
import pytest
import yaml
from fakekit import mavsdk_request_all_streams
from harness import fly_in_memory, merge, write_mission
from sitlkit import PX4_HOME, Flown, Stack, ardupilot, fly, mission_at, px4, truth_for

from companion.config import load_mission
from companion.evaluation import hausdorff_m
from companion.mission.flight_outputs import write_flight_outputs
from companion.simulation import mission_field, truth_rings
from fakeautopilot.field import RadiationField
from fakeautopilot.modes import Flavour

THRESHOLD = 160.0  # the demo's field: its boundary near the start (3.4, 2.0)
AP_HOME = {"lat_deg": 36.4440, "lon_deg": 136.5930, "alt_m": 0.0}  # the demo's own origin
WITHIN = 1.2
# PX4's lockstep asked for more than this host gives it with the companion and the
# sensor beside it (9.6x measured); at 20x and more the companion, not in lockstep
# with PX4, misses its COMMAND_ACKs and its offboard timing (docs/sitl.md)
FAST_FACTOR = 10.0


def _stack(name: str, speedup: float = 5.0):  # type: ignore[no-untyped-def]
    return ardupilot(AP_HOME, speedup=speedup) if name == "ardupilot" else px4(speed_factor=speedup)


def _mission(directory: Path, name: str, **overrides: object) -> Path:
    origin = AP_HOME if name == "ardupilot" else PX4_HOME
    return mission_at("demo.yaml", directory, origin, threshold=THRESHOLD, **overrides)


def _fake_hausdorff_m(mission: Path, flavour: Flavour, method: str, accuracy_m: float) -> float:
    """The same mission on the fake, its GNSS error the stack's h_acc: the median of 3 seeds."""
    scores = []
    for seed in (1, 2, 3):
        with tempfile.TemporaryDirectory() as tmp:
            directory = Path(tmp)
            gnss = {"gps_accuracy_m": accuracy_m, "gps_error_seed": seed}
            overrides = merge(
                {"mission": {"tracker": {"method": method}}}, {"sim": {"vehicle": gnss}}
            )

            base = yaml.safe_load(mission.read_text())
            path = write_mission(directory, merge(base, overrides), base="demo.yaml")
            flight = asyncio.run(fly_in_memory(path, flavour, out=directory))
            field = RadiationField.from_config(flight.mission.sim.field)
            truth = field.truth_boundary(THRESHOLD, near_m=flight.mission.mission.start_m)
            summary, _ = write_flight_outputs(
                directory / "out", flight.mission, flight.outcome, truth_m=truth
            )
            scores.append(summary.get("hausdorff_m") or float("inf"))
    return statistics.median(scores)


def _assert_flown_whole(flown: Flown) -> None:
    assert flown.exit_code == 0, flown.text[-3000:]
    assert flown.summary["outcome"] == "done", flown.text[-3000:]
    assert "publishing RAD_CPS" in flown.sensor_log  # it asked, was answered, and published


STACKS = [
    pytest.param("ardupilot", marks=pytest.mark.ardupilot),
    pytest.param("px4", marks=pytest.mark.px4),
]
# Not met, and kept failing on purpose (strict: a pass is news): the paper's
# adaptive+EKF on PX4 SIH at the paper's scale. SIH's estimate jitters by
# +/- 0.5 m (h_acc 0.9 m) round a region 3 m across whose targets are 0.1 m
# apart: the loop it measures crosses itself and ends `suspect`, never done
# (docs/sitl.md). At field scale it is met: the hotspot test below flies it done.
PAPER_SCALE_ON_SIH = pytest.mark.xfail(
    strict=True, reason="paper-scale step mode under PX4 SIH's GNSS jitter ends suspect"
)


@pytest.mark.parametrize(
    ("name", "method"),
    [
        pytest.param("ardupilot", "contour", marks=pytest.mark.ardupilot),
        pytest.param("ardupilot", "adaptive_ekf", marks=pytest.mark.ardupilot),
        pytest.param("px4", "contour", marks=pytest.mark.px4),
        pytest.param("px4", "adaptive_ekf", marks=[pytest.mark.px4, PAPER_SCALE_ON_SIH]),
    ],
)
def test_a_crew_flies_the_mission_on_the_real_stack_as_well_as_on_the_fake(
    name: str, method: str, tmp_path: Path
) -> None:
    mission = _mission(tmp_path, name)
    truth = truth_for(mission, THRESHOLD, tmp_path / "truth.csv")
    with _stack(name) as stack:
        flown = fly(stack, mission, tmp_path / "out", method=method, truth=truth)
    _assert_flown_whole(flown)
    s = flown.summary
    accuracy = s["position_accuracy_m"]
    assert accuracy is not None and accuracy > 0  # h_acc, asked for and reported
    flavour = Flavour.ARDUPILOT if name == "ardupilot" else Flavour.PX4
    fake = _fake_hausdorff_m(mission, flavour, method, accuracy)
    hausdorff = s["evaluation"]["hausdorff_m"]
    assert hausdorff <= WITHIN * fake, (hausdorff, fake, accuracy)
    # no position from before the fix in any figure (ArduPilot sends lat = lon = 0 first)
    assert s["path_length_m"] < 100.0
    if name == "ardupilot":
        assert s["positions_before_fix"] > 0


def _ground_hausdorff_m(mission_path: Path, ring: np.ndarray) -> float:
    """The Hausdorff distance of ``ring`` to the mission's ground isoline (its dose rate)."""
    mission = load_mission(mission_path)
    m = mission.mission
    rings = truth_rings(mission_field(mission), mission.beta(), m.start_m, m.threshold)
    assert rings is not None
    return hausdorff_m(ring, rings[0])


@pytest.mark.parametrize(
    ("name", "method"),
    [
        pytest.param("ardupilot", "contour", marks=pytest.mark.ardupilot),
        pytest.param("ardupilot", "adaptive_ekf", marks=pytest.mark.ardupilot),
        pytest.param(
            "px4",
            "contour",
            marks=[
                pytest.mark.px4,
                pytest.mark.xfail(
                    reason="on PX4 SIH the loop weaves 20 m into the region, and the "
                    "estimate lands 14-16 m outside the visible isoline (twice at (264, "
                    "382)): 33-37 m to the ground against the fake's 24.5 m in 4 of 5 runs "
                    "of sessions 19-20 (docs/results/sitl.md)",
                    strict=False,
                ),
            ],
        ),
        pytest.param("px4", "adaptive_ekf", marks=pytest.mark.px4),  # suspect at paper scale
    ],
)
def test_the_field_scale_hotspot_is_mapped_on_the_real_stack_as_on_the_fake(
    name: str, method: str, tmp_path: Path
) -> None:
    """0.23 uSv/h from 30 m at 5 m/s, scored against the ground isoline on both."""
    origin = AP_HOME if name == "ardupilot" else PX4_HOME
    mission = mission_at("field-hotspot.yaml", tmp_path, origin, tracker={"method": method})
    with _stack(name) as stack:
        flown = fly(stack, mission, tmp_path / "out", timeout_s=1500.0)
    _assert_flown_whole(flown)
    accuracy = flown.summary["position_accuracy_m"]
    ring = np.loadtxt(tmp_path / "out" / "boundary_local.csv", delimiter=",", skiprows=1)
    on_stack = _ground_hausdorff_m(mission, ring)
    base = yaml.safe_load(mission.read_text())
    gnss = {"sim": {"vehicle": {"gps_accuracy_m": accuracy}}}
    path = tmp_path / "fake.yaml"  # the same mission, the fake's GNSS error the stack's h_acc
    path.write_text(yaml.safe_dump(merge(base, gnss), sort_keys=False))
    flavour = Flavour.ARDUPILOT if name == "ardupilot" else Flavour.PX4
    flight = asyncio.run(fly_in_memory(path, flavour, out=tmp_path, max_sim_s=1200.0))
    assert flight.outcome.estimate is not None
    on_fake = _ground_hausdorff_m(path, flight.outcome.estimate.ring_m)
    assert on_stack <= WITHIN * on_fake, (on_stack, on_fake, accuracy)


@pytest.mark.ardupilot
def test_a_sensor_switched_off_from_the_start_aborts_on_time(tmp_path: Path) -> None:
    mission = _mission(tmp_path, "ardupilot")
    with _stack("ardupilot") as stack:
        flown = fly(stack, mission, tmp_path / "out", sensor=False)
    assert flown.exit_code == 3
    assert flown.summary["outcome"] == "aborted"
    waited = 3 + 10  # sensor_timeout_s + sensor_hold_s, the defaults
    assert (
        f"sensor: no reading in {waited} s (check the sensor's link and component id 158)"
        in (flown.summary["failsafe"])
    )
    assert flown.summary["readings_accepted"] == 0


@pytest.mark.px4
@pytest.mark.xfail(
    # not strict: since a loop flies one checking look (session 19) the two flights match
    # on some runs (the first of two), not on others; a real PX4 does not wait for the
    # companion, so which it is depends on the host (docs/results/sitl.md)
    strict=False,
    reason="not met reliably: at 10x (9.4x achieved) 198 samples in 142 s against 161 in 68 s "
    "at 5x (session 15); matched in one of two runs in session 19",
)
def test_px4_faster_than_the_host_sustains_flies_the_same_mission(tmp_path: Path) -> None:
    """PX4's lockstep at a speed factor the host cannot keep: the companion on its clock."""
    results = {}
    for factor in (5.0, FAST_FACTOR):
        directory = tmp_path / f"x{factor:g}"
        directory.mkdir()
        with _stack("px4", factor) as stack:
            flown = fly(stack, _mission(directory, "px4"), directory / "out")
        _assert_flown_whole(flown)
        results[factor] = flown.summary
    slow, fast = results[5.0], results[FAST_FACTOR]
    assert fast["autopilot_time_rate"] < FAST_FACTOR  # it did not keep up ...
    assert fast["samples"] == pytest.approx(slow["samples"], rel=0.25)  # ... and flew the same
    assert fast["path_length_m"] == pytest.approx(slow["path_length_m"], rel=0.25)
    assert fast["flight_time_s"] == pytest.approx(slow["flight_time_s"], rel=0.35)


__all__ = ["Stack"]


@pytest.mark.parametrize("name", STACKS)
async def test_mavsdks_offboard_example_flies_the_real_stack_as_it_flies_the_fake(
    name: str,
) -> None:
    """Connect, arm, take off, ``set_position_ned`` then at once ``offboard.start()``, land.

    On ArduPilot MAVSDK's user asks for the streams first, as on the fake
    (``tests/fakeautopilot/test_mavsdk.py``): ArduPilot streams nothing on a
    port that has not asked, and MAVSDK asks for none.
    """
    import math

    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.mavlink_direct import MavlinkDirectAsync
    from mavsdk.asyncio.plugins.offboard import OffboardAsync
    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
    from mavsdk.plugins.offboard import PositionNedYaw

    url = "tcpout://127.0.0.1:5760" if name == "ardupilot" else "udpin://127.0.0.1:14540"
    target = (2.0, 3.0, -3.0)
    with _stack(name, 2.0):
        config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
        async with Mavsdk(config) as sdk:
            await sdk.add_any_connection(url)
            system = await sdk.first_autopilot(30.0)
            assert system is not None
            tel, act, off = TelemetryAsync(system), ActionAsync(system), OffboardAsync(system)
            direct = MavlinkDirectAsync(system)
            try:
                if name == "ardupilot":
                    await direct.send_message(mavsdk_request_all_streams(4))
                async with asyncio.timeout(120):
                    async for health in tel.subscribe_health():
                        if all(vars(health).values()):
                            break
                async with asyncio.timeout(30):
                    await act.arm()
                    await act.takeoff()
                async with asyncio.timeout(60):
                    async for position in tel.subscribe_position():
                        if position.relative_altitude_m > 2.0:
                            break
                await off.set_position_ned(PositionNedYaw(*target, 0.0))
                async with asyncio.timeout(30):
                    await off.start()  # at once: one setpoint is enough
                async with asyncio.timeout(60):
                    async for pv in tel.subscribe_position_velocity_ned():
                        p = pv.position
                        if math.dist((p.north_m, p.east_m), target[:2]) < 0.8:
                            break
                async with asyncio.timeout(30):
                    await off.stop()
                    await act.land()
            finally:
                for plugin in (direct, off, act, tel):
                    plugin.destroy()
