"""Every method on the paper's scenes and ours: accuracy, path, samples, flight time.

The contour follower, the paper's three polar trackers and the lawnmower survey,
each from N random starts per scene (``random_starts``, beta = z(x0)). For the
lawnmower, a sweep of line spacings finds the widest that matches the contour
follower's mean Hausdorff distance on each scene, and the path that costs.

    python benchmarks/compare.py --runs 10 --json out/compare.json
    python benchmarks/compare.py --mavlink --runs 3 --methods contour,lawnmower --scenes notch

prints the tables, writes the JSON, ``docs/results/compare.md`` and
``docs/results/compare_scenes.png`` (unless ``--no-figures``; with
``--mavlink``, ``compare_mavlink.md`` and ``compare_mavlink_scenes.png``).

Flights are offline (:func:`companion.simulation.simulate`: a point mass at the
sensor rate for continuous trackers), or with ``--mavlink`` whole missions
through MAVLink against the fake PX4 on loopback (:func:`fly_mavlink`: take-off,
transit, tracking, estimate, landing, at ``--speedup``), scored on the tracking
alone: path and time from the ``acquire`` phase to ``estimate``, the tracker's
compute counted at 1x. A MAVLink
flight takes seconds of wall time where an offline one takes milliseconds:
``--methods``, ``--scenes`` and ``--spacings`` pick a subset. ``--cruise-speed``
and ``--steering`` fly every mission at one speed, or the contour follower with
one guidance law, instead of each mission file's. ``--command-delay`` delays
each of a continuous tracker's answers offline, as the link does through
MAVLink (about 0.1 s against the fake PX4: ``compare_delayed.md``). The
lawnmower surveys the true region's bounding box ``--box-margin`` (0.5 m)
wider on every side, and maps its readings by each mission's
``lawnmower.interpolation`` (kriging) unless ``--interpolation`` says otherwise.
Every flight is a task of the sweep runner (``companion.sweep``, a worker a
core unless ``--workers``; with ``--mavlink`` one, as in ``contour_mavlink.py``).
"""

from __future__ import annotations

import argparse
import functools
import json
import shlex
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, get_args

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from companion.config import Interpolation, MissionFile, Steering, load_mission
from companion.evaluation import path_length_m
from companion.simulation import (
    SensorTiming,
    SimulationResult,
    random_starts,
    score_against_truth,
    simulate,
)
from companion.sweep import ClusterSpec, Task, sweep_rows
from fakeautopilot.field import RadiationField

RESULTS = Path("docs/results")
METHODS = ("contour", "adaptive", "deterministic", "adaptive_ekf", "lawnmower")
SPACINGS_M = (1.0, 0.7, 0.5, 0.35, 0.25)  # lawnmower line spacings swept
LAWNMOWER_SPACING_M = 0.5  # the one shown in the main table
BOX_MARGIN_M = 0.5  # the lawnmower's box: the true region's bounding box plus this


@dataclass(frozen=True)
class Scene:
    """A mission file and the range of start levels (fractions of the peak) it is flown at."""

    name: str
    path: str
    level_range: tuple[float, float] = (0.3, 0.6)


SCENES = (
    Scene("paper 1", "missions/paper-scene1.yaml"),
    Scene("paper 2", "missions/paper-scene2.yaml"),
    Scene("paper 3", "missions/paper-scene3.yaml"),
    Scene("notch", "missions/scene-notch.yaml"),
    Scene("neck", "missions/scene-neck.yaml", (0.3, 0.45)),  # above, the neck breaks
    Scene("lobes", "missions/scene-lobes.yaml", (0.3, 0.45)),  # above, the lobes part
    Scene("small", "missions/scene-small.yaml"),
    Scene("background", "missions/scene-background.yaml"),
    Scene("elongated", "missions/scene-elongated.yaml"),
)

# (mission, field, seed) -> a flown, unscored result
Flight = Callable[[MissionFile, RadiationField, int], SimulationResult]


def fly_offline(
    mission: MissionFile, the_field: RadiationField, seed: int, *, command_delay_s: float = 0.0
) -> SimulationResult:
    """The offline flight: :func:`simulate`, unscored; each of the tracker's answers taking
    effect ``command_delay_s`` after its reading."""
    timing = SensorTiming(command_delay_s=command_delay_s)
    return simulate(
        mission, field_model=the_field, rng=np.random.default_rng(seed), score=False, timing=timing
    )


def fly_mavlink(
    mission: MissionFile, the_field: RadiationField, seed: int, *, speedup: float = 20.0
) -> SimulationResult:
    """One whole mission through MAVLink against the fake PX4; the tracking part as a result.

    The fake autopilot reads the same field from the mission's ``sim`` section
    (its noise seeded there, not by ``seed``); the mission flies at 2 m, so the
    climb and descent are short.
    """
    import asyncio
    import tempfile

    from contour_mavlink import fly, phase_times, tracking_time_s  # the sibling script

    from companion.mission.phases import MissionPhase
    from companion.tracking.records import TrackerState, TrackerStatus
    from fakeautopilot.modes import Flavour

    low = mission.model_copy(
        update={"mission": mission.mission.model_copy(update={"altitude_m": 2.0})}
    )
    with tempfile.TemporaryDirectory() as tmp:
        outcome = asyncio.run(fly(low, Flavour.PX4, speedup, Path(tmp)))
        phases = phase_times(Path(tmp) / "flight.jsonl")
    status = outcome.status or TrackerStatus(
        TrackerState.BUDGET_EXHAUSTED, None, outcome.beta, None, 0.0, 0.0, 0, "no tracking"
    )
    estimate = outcome.estimate
    tracked = [(x, y) for x, y, _ in outcome.path]
    return SimulationResult(
        method=mission.mission.tracker.method,
        estimator=mission.mission.estimator.method,
        status=status,
        path=outcome.path,
        explored_m=np.asarray(tracked, dtype=float).reshape(-1, 2),
        estimate_m=None
        if estimate is None or outcome.phase is not MissionPhase.DONE
        else estimate.ring_m,
        reference_m=outcome.reference_m,
        beta=outcome.beta,
        delta_theta=[],
        flight_time_s=tracking_time_s(outcome, phases, speedup),
        flown_length_m=path_length_m(tracked),
        inner_m=None if estimate is None else estimate.inner_m,
        outer_m=None if estimate is None else estimate.outer_m,
        extra={"whole_flight_s": outcome.flight_time_s},
    )


def configure(
    base: MissionFile,
    method: str,
    start: tuple[float, float],
    *,
    box_m: tuple[tuple[float, float], tuple[float, float]] | None = None,
    spacing_m: float | None = None,
    cruise_speed_m_s: float | None = None,
    steering: Steering | None = None,
    interpolation: Interpolation | None = None,
) -> MissionFile:
    """``base`` with the method, the start, (lawnmower) the box and spacing, and a speed set;
    ``steering`` sets the contour follower's guidance law."""
    mission = base.with_overrides(method=method)  # type: ignore[arg-type]
    tracker = mission.mission.tracker
    if steering is not None:
        contour = tracker.contour.model_copy(update={"steering": steering})
        tracker = tracker.model_copy(update={"contour": contour})
    if method == "lawnmower":
        assert box_m is not None and spacing_m is not None
        mower_update: dict[str, Any] = {"box_m": box_m, "line_spacing_m": spacing_m}
        if interpolation is not None:
            mower_update["interpolation"] = interpolation
        mower = tracker.lawnmower.model_copy(update=mower_update)
        tracker = tracker.model_copy(update={"lawnmower": mower})
    update: dict[str, Any] = {"start_m": start, "tracker": tracker}
    if cruise_speed_m_s is not None:
        update["cruise_speed_m_s"] = cruise_speed_m_s
    return mission.model_copy(update={"mission": mission.mission.model_copy(update=update)})


def survey_box(
    the_field: RadiationField, start: tuple[float, float], margin_m: float = BOX_MARGIN_M
) -> tuple[tuple[float, float], tuple[float, float]]:
    """The box a crew who knew roughly where the region is would survey: the true
    region's bounding box, ``margin_m`` wider on every side."""
    beta = float(the_field.expected(np.asarray(start)))
    truth = the_field.truth_boundary(beta, near_m=start)
    low, high = truth.min(axis=0) - margin_m, truth.max(axis=0) + margin_m
    return (float(low[0]), float(low[1])), (float(high[0]), float(high[1]))


def row(result: SimulationResult, cruise_speed_m_s: float) -> dict[str, float]:
    """One flight's scores."""
    m = result.metrics
    look = result.extra.get("second_look", {})
    looked = "flown_path_m" in look
    perimeter = m.get("true_perimeter_m", np.nan)
    return {
        "closed": float(result.estimate_m is not None),
        "hausdorff_m": m.get("hausdorff_m", np.nan),
        "mean_distance_m": m.get("mean_distance_m", np.nan),
        "perimeter_ratio": m.get("perimeter_ratio", np.nan),
        "path_length_m": result.path_length_m,
        "samples": float(len(result.path)),
        "flight_time_s": result.flight_time_s,
        "time_ratio": result.flight_time_s / (perimeter / cruise_speed_m_s),
        "band_coverage": m.get("band_coverage", np.nan),
        "band_half_width_mean_m": result.extra.get("band_half_width_mean_m", np.nan),
        "hausdorff_first_pass_m": look.get("hausdorff_first_pass_m", np.nan),
        "looked": float("flown_path_m" in look),
        "second_look_path_m": look.get("flown_path_m", 0.0),
        # of the first stretch looked at, where a look flew
        "stretch_band_before_m": look.get("stretch_band_before_m", np.nan) if looked else np.nan,
        "stretch_band_after_m": look.get("stretch_band_after_m", np.nan),
        # the widest stretch's band at closure over the median: what decides a look
        "band_ratio": look.get("stretch_band_before_m", np.nan)
        / look.get("first_pass_band_median_m", np.nan),
        "level_set": float(result.extra.get("estimate_from") == "level set"),
    }


def stats(rows: list[dict[str, float]]) -> dict[str, tuple[float, float]]:
    out = {}
    for key in rows[0]:
        values = np.asarray([r[key] for r in rows], dtype=float)
        finite = values[np.isfinite(values)]
        out[key] = (float(finite.mean()), float(finite.std())) if len(finite) else (np.nan, np.nan)
    return out


@functools.cache
def scene_setup(
    k: int, runs: int, seed: int, box_margin_m: float
) -> tuple[MissionFile, RadiationField, list[tuple[float, float]], list[Any]]:
    """Scene ``k``'s mission, field, ``runs`` starts and survey boxes (once per worker)."""
    scene = SCENES[k]
    base = load_mission(scene.path)
    the_field = RadiationField.from_config(base.sim.field)
    starts = random_starts(
        the_field, runs, np.random.default_rng(seed + k), level_range=scene.level_range
    )
    return base, the_field, starts, [survey_box(the_field, s, box_margin_m) for s in starts]


@dataclass(frozen=True)
class SceneFlights:
    """The sweep runner's task of this benchmark: one start of one scene, flown by one method
    (and lawnmower spacing, ``task.params``); its scores, and the flight itself for start 0."""

    runs: int
    seed: int
    flight: Flight
    cruise_speed_m_s: float | None = None  # every mission at this speed; None: the file's
    steering: Steering | None = None  # the contour follower's guidance law; None: the file's
    interpolation: Interpolation | None = None  # the lawnmower's map; None: the file's
    box_margin_m: float = BOX_MARGIN_M

    def task(self, k: int, method: str, i: int, spacing: float | None) -> Task:
        _, _, starts, _ = scene_setup(k, self.runs, self.seed, self.box_margin_m)
        return Task.of_mission(
            SCENES[k].path,
            method,
            start_index=i,
            start_m=starts[i],
            params=(("scene_index", k), ("spacing_m", spacing)),
        )

    def __call__(self, task: Task, timeout_s: float) -> dict[str, Any]:
        p = dict(task.params)
        i = task.start_index
        assert i is not None
        base, the_field, starts, boxes = scene_setup(
            p["scene_index"], self.runs, self.seed, self.box_margin_m
        )
        mission = configure(
            base,
            task.method,
            starts[i],
            box_m=boxes[i],
            spacing_m=p["spacing_m"],
            cruise_speed_m_s=self.cruise_speed_m_s,
            steering=self.steering,
            interpolation=self.interpolation,
        )
        result = self.flight(mission, the_field, self.seed * 100 + i)
        score_against_truth(result, the_field, starts[i])
        scores: dict[str, Any] = row(result, mission.mission.cruise_speed_m_s)
        return {"scores": scores, "example": result if i == 0 else None}


def run(
    runs: int,
    seed: int,
    flight: Flight = fly_offline,
    *,
    methods: tuple[str, ...] = METHODS,
    scenes: tuple[str, ...] | None = None,
    spacings: tuple[float, ...] = SPACINGS_M,
    cruise_speed_m_s: float | None = None,
    steering: Steering | None = None,
    box_margin_m: float = BOX_MARGIN_M,
    interpolation: Interpolation | None = None,
    workers: int | None = None,
) -> dict[str, Any]:
    """Fly everything asked for; return the table (and one example flight per scene and method).

    Every flight is a task of the sweep runner (``companion.sweep``), on an
    embedded cluster of ``workers`` (one a core if None). The lawnmower's
    match to the contour follower needs both in ``methods``.
    ``cruise_speed_m_s`` flies every mission at that speed instead of its file's,
    ``steering`` the contour follower with that guidance law, and the lawnmower
    surveys the true region's bounding box ``box_margin_m`` wider on every side.
    """
    table: dict[str, Any] = {"runs": runs, "seed": seed, "scenes": {}}
    if box_margin_m != BOX_MARGIN_M:
        table["box_margin_m"] = box_margin_m
    if interpolation is not None:
        table["interpolation"] = interpolation
    if cruise_speed_m_s is not None:
        table["cruise_speed_m_s"] = cruise_speed_m_s
    if steering is not None:
        table["steering"] = steering
    flights = SceneFlights(
        runs, seed, flight, cruise_speed_m_s, steering, interpolation, box_margin_m
    )
    asked = [  # k stays the scene's index: the same starts as a full run
        k for k, scene in enumerate(SCENES) if scenes is None or scene.name in scenes
    ]
    groups: dict[tuple[int, str, float | None], list[Task]] = {}
    for k in asked:
        for method in methods:
            for spacing in spacings if method == "lawnmower" else (None,):
                groups[k, method, spacing] = [
                    flights.task(k, method, i, spacing) for i in range(runs)
                ]
    everything = [t for group in groups.values() for t in group]
    found = sweep_rows(everything, flights, cluster=ClusterSpec(workers=workers))
    by_id = {r["task_id"]: r for r in found}
    examples: dict[str, dict[str, SimulationResult]] = {}
    for k in asked:
        scene = SCENES[k]
        cells: dict[str, Any] = {}
        examples[scene.name] = {}

        def flown(method: str, spacing: float | None = None) -> list[dict[str, float]]:
            group = [by_id[t.task_id] for t in groups[k, method, spacing]]  # noqa: B023
            examples[scene.name].setdefault(method, group[0]["example"])  # noqa: B023
            return [r["scores"] for r in group]

        for method in methods:
            if method == "lawnmower":
                sweep = {sp: stats(flown(method, sp)) for sp in spacings}
                shown = LAWNMOWER_SPACING_M if LAWNMOWER_SPACING_M in sweep else spacings[0]
                cells[method] = sweep[shown]
                cells["lawnmower_sweep"] = {str(sp): c for sp, c in sweep.items()}
                if "contour" in cells:
                    cells["lawnmower_match"] = match(sweep, cells["contour"])
            else:
                cells[method] = stats(flown(method))
        table["scenes"][scene.name] = cells
    table["_examples"] = examples
    return table


def match(
    sweep: dict[float, dict[str, tuple[float, float]]], contour: dict[str, tuple[float, float]]
) -> dict[str, Any]:
    """The widest line spacing whose mean Hausdorff is at most the contour follower's."""
    target = contour["hausdorff_m"][0]
    good = [sp for sp, c in sweep.items() if c["hausdorff_m"][0] <= target]
    if not good:
        best = min(sweep, key=lambda sp: np.nan_to_num(sweep[sp]["hausdorff_m"][0], nan=np.inf))
        return {
            "spacing_m": None,
            "best_spacing_m": best,
            "best_hausdorff_m": sweep[best]["hausdorff_m"][0],
            "path_m": sweep[best]["path_length_m"][0],
            "path_over_contour": sweep[best]["path_length_m"][0] / contour["path_length_m"][0],
        }
    spacing = max(good)
    path = sweep[spacing]["path_length_m"][0]
    return {
        "spacing_m": spacing,
        "hausdorff_m": sweep[spacing]["hausdorff_m"][0],
        "path_m": path,
        "path_over_contour": path / contour["path_length_m"][0],
    }


LABELS = {
    "contour": "Contour (ours)",
    "adaptive": "Adaptive",
    "deterministic": "Deterministic",
    "adaptive_ekf": "Adaptive+EKF",
    "lawnmower": f"Lawnmower {LAWNMOWER_SPACING_M:g} m",
}


def render(table: dict[str, Any]) -> str:
    head = (
        "| scene | method | Hausdorff (m) | mean dist. (m) | path / perimeter | samples "
        "| flight (s) | flight / (perimeter / cruise) | closed | truth inside band |"
    )
    lines = [head, "|" + "---|" * 10]
    for scene, cells in table["scenes"].items():
        for method in (m for m in METHODS if m in cells):
            c = cells[method]
            h, hs = c["hausdorff_m"]
            held = c["band_coverage"][0]  # NaN for the methods without a band
            lines.append(
                f"| {scene} | {LABELS[method]} | {h:.3f} +/- {hs:.3f} "
                f"| {c['mean_distance_m'][0]:.3f} | {c['perimeter_ratio'][0]:.2f} "
                f"| {c['samples'][0]:.0f} | {c['flight_time_s'][0]:.1f} "
                f"| {c['time_ratio'][0]:.2f} | {c['closed'][0]:.0%} "
                f"| {'-' if not np.isfinite(held) else f'{held:.0%}'} |"
            )
    return "\n".join(lines)


def _band_change(before: float, after: float) -> str:
    """``before -> after`` [m], or a dash where no start flew a second look."""
    return "-" if not np.isfinite(before) else f"{before:.3f} -> {after:.3f}"


def render_contour(table: dict[str, Any]) -> str:
    head = (
        "| scene | Hausdorff at closure (m) | Hausdorff, estimate (m) "
        "| starts with a second look | second-look path (m) "
        "| its stretch's band before -> after (m) | widest stretch's band / median, at closure "
        "| band half-width (m) | truth inside band | level set instead of the fit |"
    )
    lines = [head, "|" + "---|" * 10]
    for scene, cells in table["scenes"].items():
        if "contour" not in cells:
            continue
        c = cells["contour"]
        lines.append(
            f"| {scene} | {c['hausdorff_first_pass_m'][0]:.3f} | {c['hausdorff_m'][0]:.3f} "
            f"| {c['looked'][0]:.0%} | {c['second_look_path_m'][0]:.2f} "
            f"| {_band_change(c['stretch_band_before_m'][0], c['stretch_band_after_m'][0])} "
            f"| {c['band_ratio'][0]:.1f} "
            f"| {c['band_half_width_mean_m'][0]:.3f} "
            f"| {c['band_coverage'][0]:.0%} | {c['level_set'][0]:.0%} of starts |"
        )
    return "\n".join(lines)


def render_lawnmower(table: dict[str, Any], spacings: tuple[float, ...] = SPACINGS_M) -> str:
    head = "| scene | contour Hausdorff (m) | contour path (m) | " + " | ".join(
        f"mower {sp:g} m: H (m) / path (m)" for sp in spacings
    )
    head += " | spacing that matches | its path / contour path |"
    lines = [head, "|" + "---|" * (5 + len(spacings))]
    for scene, cells in table["scenes"].items():
        if "lawnmower_match" not in cells:
            continue
        c = cells["contour"]
        sweep = cells["lawnmower_sweep"]
        parts = [
            f"{sweep[str(sp)]['hausdorff_m'][0]:.3f} / {sweep[str(sp)]['path_length_m'][0]:.0f}"
            for sp in spacings
        ]
        mt = cells["lawnmower_match"]
        if mt["spacing_m"] is None:
            verdict = f"none (best {mt['best_hausdorff_m']:.3f} m at {mt['best_spacing_m']:g} m)"
        else:
            verdict = f"{mt['spacing_m']:g} m"
        lines.append(
            f"| {scene} | {c['hausdorff_m'][0]:.3f} | {c['path_length_m'][0]:.1f} | "
            + " | ".join(parts)
            + f" | {verdict} | {mt['path_over_contour']:.1f}x |"
        )
    return "\n".join(lines)


def figure(examples: dict[str, dict[str, SimulationResult]], png: Path) -> None:
    """One flight per scene (the contour follower's, if flown): truth, path, estimate, band."""
    cols = min(3, max(1, len(examples)))
    rows = -(-len(examples) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(13 * cols / 3, 13 * rows / 3), dpi=90)
    axes = np.atleast_1d(axes).reshape(rows, cols)
    for ax in axes.ravel()[len(examples) :]:
        ax.set_axis_off()
    for ax, (scene, runs) in zip(axes.ravel(), examples.items(), strict=False):
        method = "contour" if "contour" in runs else next(iter(runs))
        r = runs[method]
        if r.truth_m is not None:
            ax.plot(*r.truth_m.T, color="#1f4e9c", lw=2, label="ground truth")
        path = np.array([(x, y) for x, y, _ in r.path])
        ax.plot(*path.T, color="#c44", lw=0.6, alpha=0.7, label="flown (readings)")
        if r.outer_m is not None and r.inner_m is not None:
            ax.fill(*r.outer_m.T, color="#1a9c3a", alpha=0.15, lw=0)
            ax.fill(*r.inner_m.T, color="white", alpha=1.0, lw=0)
            ax.plot(*r.outer_m.T, color="#1a9c3a", lw=0.6, ls=":")
            ax.plot(*r.inner_m.T, color="#1a9c3a", lw=0.6, ls=":", label="band")
        if r.estimate_m is not None:
            ax.plot(*r.estimate_m.T, color="#1a9c3a", lw=1.6, label="estimate")
        h = r.metrics.get("hausdorff_m", np.nan)
        ax.set_title(f"{scene}, {LABELS[method]}: Hausdorff {h:.3f} m", fontsize=9)
        ax.set_aspect("equal")
        ax.grid(True, lw=0.3)
    axes[0, 0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(png)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=10, help="random starts per scene")
    parser.add_argument("--seed", type=int, default=2017, help="seed of the starts")
    parser.add_argument("--json", type=Path, help="write the numbers here")
    parser.add_argument("--no-figures", action="store_true", help="skip docs/results/")
    parser.add_argument("--mavlink", action="store_true", help="fly through the fake PX4")
    parser.add_argument("--speedup", type=float, default=20.0, help="--mavlink: sim speed")
    parser.add_argument("--methods", default=",".join(METHODS), help="comma-separated")
    parser.add_argument("--scenes", help="comma-separated scene names (default: all)")
    parser.add_argument(
        "--spacings", default=",".join(f"{sp:g}" for sp in SPACINGS_M), help="lawnmower [m]"
    )
    parser.add_argument(
        "--cruise-speed", type=float, help="fly every mission at this speed [m/s], not its file's"
    )
    parser.add_argument(
        "--steering",
        choices=get_args(Steering),
        help="the contour follower's guidance law (default: each mission file's)",
    )
    parser.add_argument(
        "--interpolation",
        choices=get_args(Interpolation),
        help="the lawnmower's map of its readings (default: each mission file's, kriging)",
    )
    parser.add_argument(
        "--box-margin",
        type=float,
        default=BOX_MARGIN_M,
        help="the lawnmower's box: the true region's bounding box this much wider [m]",
    )
    parser.add_argument(
        "--command-delay",
        type=float,
        default=0.0,
        help="offline: each tracker answer takes effect this long after its reading [s]",
    )
    parser.add_argument(
        "--workers", type=int, help="the sweep's worker processes (default: one a core)"
    )
    args = parser.parse_args(argv)
    if args.command_delay < 0 or (args.command_delay > 0 and args.mavlink):
        parser.error("--command-delay must be >= 0, and is for offline flights only")
    if args.cruise_speed is not None and args.cruise_speed <= 0:
        parser.error("--cruise-speed must be positive")
    methods = tuple(m.strip() for m in args.methods.split(","))
    unknown = set(methods) - set(METHODS)
    if unknown:
        parser.error(f"unknown method(s) {sorted(unknown)}; choose from {', '.join(METHODS)}")
    scenes = None if args.scenes is None else tuple(n.strip() for n in args.scenes.split(","))
    spacings = tuple(float(sp) for sp in args.spacings.split(","))

    flight: Flight = (
        functools.partial(fly_mavlink, speedup=args.speedup)
        if args.mavlink
        else functools.partial(fly_offline, command_delay_s=args.command_delay)
    )
    table = run(
        args.runs,
        args.seed,
        flight,
        methods=methods,
        scenes=scenes,
        spacings=spacings,
        cruise_speed_m_s=args.cruise_speed,
        steering=args.steering,
        box_margin_m=args.box_margin,
        interpolation=args.interpolation,
        # through MAVLink, not in lockstep: a flight a free core (contour_mavlink.py's --workers)
        workers=1 if args.mavlink and args.workers is None else args.workers,
    )
    examples = table.pop("_examples")
    text = "## Every method\n\n" + render(table)
    if "contour" in methods:
        text += "\n\n## The contour follower: second look and band\n\n" + render_contour(table)
    if {"contour", "lawnmower"} <= set(methods):
        text += (
            "\n\n## The lawnmower's line spacing against the contour follower\n\n"
            + render_lawnmower(table, spacings)
        )
    print(text)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(table, indent=2) + "\n")
    if not args.no_figures:
        RESULTS.mkdir(parents=True, exist_ok=True)
        stem = "compare_mavlink" if args.mavlink else "compare"
        if args.command_delay > 0:
            stem = "compare_delayed"
        how = (
            f"through MAVLink: whole missions against the fake PX4 on loopback at "
            f"{args.speedup:g}x, scored on the tracking alone (path and time from the "
            "acquire phase to estimate)"
            if args.mavlink
            else "offline: the paper's trackers point to point, the contour follower and the "
            "lawnmower as a point mass at the sensor rate (5 Hz, jittered, 2 % of readings "
            "dropped)"
            + (
                f", each tracker answer taking effect {args.command_delay:g} s after its reading"
                if args.command_delay > 0
                else ""
            )
        )
        command = "python benchmarks/compare.py " + shlex.join(
            argv if argv is not None else sys.argv[1:]
        )
        (RESULTS / f"{stem}.md").write_text(
            "# Every method on every scene\n\n"
            f"`{command.strip()}` (starts seeded with {args.seed}), {how}. Mean +/- std over "
            f"{args.runs} random starts; see docs/contour.md.\n"
            f"Figure: `{stem}_scenes.png`.\n\n" + text + "\n"
        )
        figure(examples, RESULTS / f"{stem}_scenes.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
