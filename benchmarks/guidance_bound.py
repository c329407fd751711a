"""The contour follower's path and time: how much is its guidance law, how much its field estimate.

    python benchmarks/guidance_bound.py --runs 10 [--command-delay S] [--json FILE]

Every scene of ``benchmarks/compare.py`` (same starts), flown offline four ways:

- ``estimated``: the follower as it flies, its value and gradient fitted from
  its own readings (:meth:`ContourTracker._local_model`), its tangent from the
  boundary points behind it (:meth:`ContourTracker._tangent`);
- ``plane tangent``: the same with ``tangent_window_m: 0``, steering by the
  local plane's gradient turned by -90 deg;
- ``true gradient``: the value from the reading, the gradient (and the
  tangent, ``tangent_window_m: 0``) of the field's true ``ln E[z]`` at the vehicle;
- ``oracle``: value and gradient both true (no noise, no estimation lag).

The guidance law, the vehicle, the closure and the estimate are the same in
all four, so the oracle's path and time are what the law and the airframe
can do with a perfect picture of the field, and the gap to ``estimated`` is
what estimating it costs. Prints per scene and variant the mean Hausdorff
distance, the tracked path over the true perimeter, the tracking time over
(perimeter / cruise) and the RMS distance of the loop's readings from the
boundary (the cross-track error, ``(ln E[z] - ln beta) / abs(grad ln E[z])``).
With ``--command-delay 0.1`` each answer takes effect 0.1 s after its reading,
as through MAVLink (``SensorTiming.command_delay_s``, docs/contour.md).
Every flight is a task of the sweep runner (``companion.sweep``, a worker a
core unless ``--workers``).
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
from compare import SCENES, configure  # the sibling script: same scenes, same starts

from companion.config import MissionFile, load_mission
from companion.evaluation import path_length_m
from companion.simulation import SensorTiming, random_starts, score_against_truth, simulate
from companion.sweep import ClusterSpec, Task, sweep_rows
from companion.sweep.deadline import deadline
from companion.tracking.base import make_tracker
from companion.tracking.contour import ContourTracker
from companion.tracking.records import Measurement
from fakeautopilot.field import RadiationField

VARIANTS = ("estimated", "plane tangent", "true gradient", "oracle")
FIGURES = ("hausdorff_m", "path_ratio", "time_ratio", "cross_track_rms_m")
STEP_M = 1e-3  # central differences of the true field


def true_log_gradient(the_field: RadiationField, xy: np.ndarray) -> np.ndarray:
    """grad ln E[z] at each point (N, 2) [1/m]."""
    e = the_field.expected(xy)
    step_x, step_y = np.array([STEP_M, 0.0]), np.array([0.0, STEP_M])
    dx = the_field.expected(xy + step_x) - the_field.expected(xy - step_x)
    dy = the_field.expected(xy + step_y) - the_field.expected(xy - step_y)
    return np.c_[dx, dy] / (2.0 * STEP_M) / np.maximum(e, 1e-12)[:, None]


class InformedTracker(ContourTracker):
    """The follower with its local field model replaced by the true field's."""

    def __init__(self, the_field: RadiationField, true_value: bool, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self._field = the_field
        self._true_value = true_value

    def _local_model(self, m: Measurement) -> tuple[float, np.ndarray]:
        here = np.asarray([m.xy_m])
        gradient = true_log_gradient(self._field, here)[0]
        if self._true_value:
            return math.log(float(self._field.expected(here)[0])), gradient
        return math.log(max(m.value, 1.0)), gradient


@functools.cache
def scene_setup(k: int) -> tuple[MissionFile, RadiationField, list[tuple[float, float]]]:
    """Scene ``k``'s mission, field and the 10 starts of compare.py (once per worker)."""
    scene = SCENES[k]
    base = load_mission(scene.path)
    the_field = RadiationField.from_config(base.sim.field)
    starts = random_starts(
        the_field, 10, np.random.default_rng(2017 + k), level_range=scene.level_range
    )
    return base, the_field, starts


def fly_task(task: Task, timeout_s: float) -> dict[str, float]:
    """The sweep runner's task: one start of one scene, one variant (``task.params``)."""
    p = dict(task.params)
    with deadline(timeout_s):
        return fly((p["scene_name"], p["start"], p["variant"], task.command_delay_s))


def fly(args: tuple[str, int, str, float]) -> dict[str, float]:
    """One start of one scene, one variant, one command delay [s]: its scores."""
    scene_name, i, variant, delay_s = args
    base, the_field, starts = scene_setup([s.name for s in SCENES].index(scene_name))
    mission: MissionFile = configure(base, "contour", starts[i])
    m = mission.mission
    if variant != "estimated":  # steer by the gradient given, turned by -90 deg
        contour = m.tracker.contour.model_copy(update={"tangent_window_m": 0.0})
        tracker_cfg = m.tracker.model_copy(update={"contour": contour})
        m = m.model_copy(update={"tracker": tracker_cfg})
        mission = mission.model_copy(update={"mission": m})
    tracker = make_tracker(mission)  # the mission's follower, its budgets capped as in flight
    assert isinstance(tracker, ContourTracker)
    if variant in ("true gradient", "oracle"):
        tracker = InformedTracker(
            the_field,
            variant == "oracle",
            cfg=tracker.cfg,
            start_m=tracker.start_m,
            beta=tracker.beta,
            speed_m_s=tracker.speed_m_s,
        )
    result = simulate(
        mission,
        field_model=the_field,
        rng=np.random.default_rng(2017 * 100 + i),  # as compare.py
        score=False,
        tracker=tracker,
        timing=SensorTiming(command_delay_s=delay_s),
    )
    score_against_truth(result, the_field, starts[i])
    perimeter = result.metrics.get("true_perimeter_m", math.nan)
    xy = np.array([r.xy_m for r in tracker.readings])
    end = tracker.loop_end if tracker.loop_end is not None else len(xy) - 1
    loop = xy[tracker.loop_start : end + 1]
    assert tracker.beta is not None
    g = true_log_gradient(the_field, loop)
    cross = (np.log(the_field.expected(loop)) - math.log(tracker.beta)) / np.hypot(*g.T)
    return {
        "hausdorff_m": result.metrics.get("hausdorff_m", math.nan),
        "path_ratio": path_length_m(xy) / perimeter,
        "time_ratio": result.flight_time_s / (perimeter / m.cruise_speed_m_s),
        "cross_track_rms_m": float(np.sqrt(np.mean(cross**2))),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=10, help="starts per scene (at most 10)")
    parser.add_argument(
        "--command-delay", type=float, default=0.0, help="seconds from a reading to its answer"
    )
    parser.add_argument("--json", type=Path)
    parser.add_argument(
        "--workers", type=int, help="the sweep's worker processes (default: one a core)"
    )
    args = parser.parse_args(argv)
    runs = range(min(args.runs, 10))
    jobs = [(s.name, i, v, args.command_delay) for s in SCENES for v in VARIANTS for i in runs]
    tasks = [
        Task.of_mission(
            next(s.path for s in SCENES if s.name == scene),
            "contour",
            command_delay_s=delay,
            params=(("scene_name", scene), ("start", i), ("variant", variant)),
        )
        for scene, i, variant, delay in jobs
    ]
    found = sweep_rows(tasks, fly_task, cluster=ClusterSpec(workers=args.workers))
    rows = [{key: r[key] for key in FIGURES} for r in found]
    table: dict[str, dict[str, dict[str, float]]] = {}
    for (scene, _, variant, _), row in zip(jobs, rows, strict=True):
        cell = table.setdefault(scene, {}).setdefault(variant, {})
        for key, value in row.items():
            cell.setdefault(key, []).append(value)  # type: ignore[attr-defined]
    print(
        "| scene | variant | Hausdorff (m) | path / perimeter | time / (perimeter / cruise) "
        "| cross-track RMS (m) |"
    )
    print("|---|---|---|---|---|---|")
    summary: dict[str, dict[str, dict[str, float]]] = {}
    for scene, variants in table.items():
        for variant, cell in variants.items():
            means = {key: float(np.nanmean(values)) for key, values in cell.items()}
            summary.setdefault(scene, {})[variant] = means
            print(
                f"| {scene} | {variant} | {means['hausdorff_m']:.3f} | {means['path_ratio']:.2f} "
                f"| {means['time_ratio']:.2f} | {means['cross_track_rms_m']:.3f} |"
            )
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(summary, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
