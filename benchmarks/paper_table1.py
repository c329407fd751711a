"""Reproduce the paper's Table 1 and the analogues of its Figs. 3 and 4.

Nine experiments: the three scenes of Fig. 2 times the three trackers
(deterministic, adaptive, adaptive + EKF), each from N random starts with
beta = z(x0). Every flight is estimated twice: with the paper's order-4
polynomial (its pipeline, the column to compare with Table 1) and with our
periodic fit (same flight, better estimator).

    python benchmarks/paper_table1.py --runs 10 --json out/table1.json

prints the table, writes the JSON, ``docs/results/table1.md``,
``docs/results/fig3_delta_theta.png`` and ``docs/results/fig4_estimates.png``.
Every flight is a task of the sweep runner (``companion.sweep``, a worker a
core unless ``--workers``); the figures' example flights (each cell's first
start) are flown again here, the same flights.
"""

from __future__ import annotations

import argparse
import functools
import json
import sys
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from companion.config import MissionFile, load_mission
from companion.estimation import fit_periodic, fit_polynomial
from companion.evaluation import hausdorff_m, mean_distance_m, path_length_m
from companion.simulation import SimulationResult, random_starts, score_against_truth, simulate
from companion.sweep import ClusterSpec, Task, sweep_rows
from companion.sweep.deadline import deadline
from fakeautopilot.field import RadiationField

METHODS = ("adaptive", "deterministic", "adaptive_ekf")  # the paper's column order
LABELS = {
    "adaptive": "Adaptive",
    "deterministic": "Deterministic",
    "adaptive_ekf": "Adaptive+EKF",
}
PAPER = {  # Table 1 of the paper: Hausdorff mean, std [m]
    1: {"adaptive": (1.00, 0.07), "deterministic": (2.36, 0.45), "adaptive_ekf": (0.74, 0.05)},
    2: {"adaptive": (0.30, 0.05), "deterministic": (5.53, 0.09), "adaptive_ekf": (0.23, 0.01)},
    3: {"adaptive": (0.29, 0.20), "deterministic": (0.87, 0.11), "adaptive_ekf": (0.29, 0.00)},
}
RESULTS = Path("docs/results")
ROW_KEYS = (  # score()'s, in its order: a cell's keys
    "samples",
    "path_length_m",
    "perimeter_ratio",
    "closed",
    "hausdorff_poly_m",
    "mean_poly_m",
    "hausdorff_periodic_m",
    "mean_periodic_m",
)


def fly(base: MissionFile, the_field: RadiationField, method: str, start, seed: int):
    mission = base.with_overrides(method=method)  # type: ignore[arg-type]
    mission = mission.model_copy(
        update={"mission": mission.mission.model_copy(update={"start_m": start})}
    )
    result = simulate(mission, field_model=the_field, rng=np.random.default_rng(seed), score=False)
    score_against_truth(result, the_field, start)
    return result


@functools.cache
def scene_setup(path: str) -> tuple[MissionFile, RadiationField]:
    """A scene's mission and field (once per worker)."""
    base = load_mission(path)
    return base, RadiationField.from_config(base.sim.field)


def table1_task(task: Task, timeout_s: float) -> dict[str, float]:
    """The sweep runner's task: one start of one scene, one method, both fits scored."""
    base, the_field = scene_setup(task.mission)
    with deadline(timeout_s):
        return score(fly(base, the_field, task.method, task.start_m, seed=task.seed))


def score(result: SimulationResult) -> dict[str, float]:
    """Both estimators on one flight."""
    row: dict[str, float] = {
        "samples": float(len(result.path)),
        "path_length_m": path_length_m([(x, y) for x, y, _ in result.path]),
        "perimeter_ratio": result.metrics.get("perimeter_ratio", np.nan),
        "closed": float(result.estimate_m is not None),
    }
    truth, explored = result.truth_m, result.explored_m
    if truth is None or result.estimate_m is None or result.reference_m is None:
        row.update(hausdorff_poly_m=np.nan, hausdorff_periodic_m=np.nan, mean_periodic_m=np.nan)
        return row
    poly = fit_polynomial(explored, result.reference_m, degree=4)
    periodic = fit_periodic(explored)
    row["hausdorff_poly_m"] = hausdorff_m(poly, truth)
    row["mean_poly_m"] = mean_distance_m(poly, truth)
    row["hausdorff_periodic_m"] = hausdorff_m(periodic, truth)
    row["mean_periodic_m"] = mean_distance_m(periodic, truth)
    return row


def stats(values: list[float]) -> tuple[float, float]:
    arr = np.asarray(values, dtype=float)
    return float(np.nanmean(arr)), float(np.nanstd(arr))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=10, help="random starts per experiment")
    parser.add_argument("--json", type=Path, help="write the numbers here")
    parser.add_argument("--seed", type=int, default=2017, help="seed of the random starts")
    parser.add_argument("--no-figures", action="store_true", help="skip the PNGs and table1.md")
    parser.add_argument(
        "--workers", type=int, help="the sweep's worker processes (default: one a core)"
    )
    args = parser.parse_args(argv)

    table: dict[str, Any] = {"runs": args.runs, "seed": args.seed, "scenes": {}}
    examples: dict[int, dict[str, SimulationResult]] = {}
    tasks: dict[tuple[int, str], list[Task]] = {}
    for scene in (1, 2, 3):
        path = f"missions/paper-scene{scene}.yaml"
        base, the_field = scene_setup(path)
        starts = random_starts(the_field, args.runs, np.random.default_rng(args.seed + scene))
        examples[scene] = {}
        for method in METHODS:
            # the task's seed is the flight's noise generator's, as before
            tasks[scene, method] = [
                Task.of_mission(
                    path, method, seed=args.seed * 100 + i, start_index=i, start_m=start
                )
                for i, start in enumerate(starts)
            ]
            first = tasks[scene, method][0]
            examples[scene][method] = fly(base, the_field, method, first.start_m, first.seed)
    everything = [t for group in tasks.values() for t in group]
    found = sweep_rows(everything, table1_task, cluster=ClusterSpec(workers=args.workers))
    by_id = {r["task_id"]: r for r in found}
    for (scene, method), group in tasks.items():
        rows = [{key: by_id[t.task_id].get(key, np.nan) for key in ROW_KEYS} for t in group]
        cell = {key: stats([r[key] for r in rows]) for key in rows[0]}
        cell["paper_hausdorff_m"] = PAPER[scene][method]
        table["scenes"].setdefault(scene, {})[method] = cell

    text = render(table)
    print(text)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(table, indent=2) + "\n")
    if not args.no_figures:
        RESULTS.mkdir(parents=True, exist_ok=True)
        (RESULTS / "table1.md").write_text(
            "# Table 1, reproduced\n\n"
            f"`python benchmarks/paper_table1.py --runs {args.runs}` "
            f"(starts seeded with {args.seed}). Hausdorff distance [m], mean +/- std over "
            f"{args.runs} random starts; see docs/algorithm.md for what differs and why.\n\n"
            + text
            + "\n"
        )
        figure3(examples)
        figure4(examples)
    return 0


def render(table: dict[str, Any]) -> str:
    head = (
        "| scene | tracker | paper (m) | ours, paper's poly-4 fit (m) | ours, periodic fit (m) "
        "| mean dist., periodic (m) | path (m) | path / perimeter | samples |"
    )
    lines = [head, "|" + "---|" * 9]
    for scene, cells in table["scenes"].items():
        for method in METHODS:
            c = cells[method]
            pm, ps = c["paper_hausdorff_m"]
            hp, hps = c["hausdorff_poly_m"]
            hq, hqs = c["hausdorff_periodic_m"]
            md, _ = c["mean_periodic_m"]
            lines.append(
                f"| {scene} | {LABELS[method]} | {pm:.2f} +/- {ps:.2f} | {hp:.2f} +/- {hps:.2f} "
                f"| {hq:.2f} +/- {hqs:.2f} | {md:.3f} | {c['path_length_m'][0]:.1f} "
                f"| {c['perimeter_ratio'][0]:.2f} | {c['samples'][0]:.0f} |"
            )
    return "\n".join(lines)


def figure3(examples: dict[int, dict[str, SimulationResult]]) -> None:
    """delta_theta against time, the three variants, per scene (the paper's Fig. 3)."""
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.6), dpi=110)
    for ax, (scene, runs) in zip(axes, examples.items(), strict=True):
        for method in METHODS:
            # The first sample is the start's reading, taken before the O_ref
            # search; the loop's own clock starts at the second.
            series = np.array(runs[method].delta_theta)[1:]
            ax.plot(series[:, 0] - series[0, 0], series[:, 1], label=LABELS[method], lw=1.2)
        ax.set_title(f"scene {scene}: angle increment")
        ax.set_xlabel("time since tracking began [s]")
        ax.set_ylabel("delta theta [rad]")
        ax.grid(True, lw=0.3)
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(RESULTS / "fig3_delta_theta.png")
    plt.close(fig)


def figure4(examples: dict[int, dict[str, SimulationResult]]) -> None:
    """Explored points, estimate (poly-4 and periodic) and ground truth (the paper's Fig. 4)."""
    fig, axes = plt.subplots(3, 3, figsize=(12, 12), dpi=100)
    for row, (scene, runs) in enumerate(examples.items()):
        for col, method in enumerate(METHODS):
            ax = axes[row, col]
            r = runs[method]
            if r.truth_m is not None:
                ax.plot(*r.truth_m.T, color="#1f4e9c", lw=2, label="ground truth")
            ax.plot(*r.explored_m.T, ".", color="#c22", ms=3, label="explored")
            if r.reference_m is not None and len(r.explored_m) >= 5:
                ax.plot(
                    *fit_polynomial(r.explored_m, r.reference_m).T,
                    color="#d58",
                    lw=1.2,
                    label="poly-4 fit",
                )
                ax.plot(*fit_periodic(r.explored_m).T, color="#1a9c3a", lw=1.6, label="periodic")
            ax.set_title(f"scene {scene}, {LABELS[method]}", fontsize=9)
            ax.set_aspect("equal")
            ax.grid(True, lw=0.3)
    axes[0, 0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(RESULTS / "fig4_estimates.png")
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
