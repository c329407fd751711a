"""A sweep's report: per cell (scene, method, override values) the mean, std and a 95 % CI.

The confidence interval of a mean over n flights is Student's,
``mean +/- t(0.975, n - 1) s / sqrt(n)``, with ``s`` the sample standard
deviation (n - 1 in its denominator): flights of one cell differ in their
seed and start only, so they are independent draws. One flight has no
spread: its std and interval are blank.

>>> cells = summarise([{"scene": "s", "method": "m", "status": "ok", "hausdorff_m": v}
...                    for v in (0.1, 0.2, 0.3)], overrides=[])
>>> c = cells[0]["metrics"]["hausdorff_m"]
>>> round(c.mean, 3), round(c.std, 3), round(c.low, 3), round(c.high, 3), c.n
(0.2, 0.1, -0.048, 0.448, 3)
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["METRICS", "CellStats", "summarise", "write_report"]

# the figures summarised, in the table's order, with their headings
METRICS = {
    "hausdorff_m": "Hausdorff (m)",
    "mean_distance_m": "mean distance (m)",
    "path_length_m": "path (m)",
    "flight_time_s": "flight time (s)",
    "perimeter_ratio": "path / perimeter",
    "samples": "samples",
    "boundary_area_m2": "area (m^2)",
    "band_coverage": "band coverage",
}
BOXED = ("hausdorff_m", "path_length_m", "flight_time_s")  # drawn in the box plots


@dataclass(frozen=True)
class CellStats:
    """One figure over a cell's flights: n, mean, sample std and the 95 % CI's ends."""

    n: int
    mean: float
    std: float
    low: float
    high: float

    @classmethod
    def of(cls, values: Sequence[float]) -> CellStats:
        from scipy import stats

        x = np.asarray([v for v in values if v is not None and math.isfinite(v)], dtype=float)
        n = len(x)
        if n == 0:
            return cls(0, math.nan, math.nan, math.nan, math.nan)
        mean = float(x.mean())
        if n == 1:
            return cls(1, mean, math.nan, math.nan, math.nan)
        std = float(x.std(ddof=1))
        half = float(stats.t.ppf(0.975, n - 1)) * std / math.sqrt(n)
        return cls(n, mean, std, mean - half, mean + half)


def summarise(rows: Sequence[dict[str, Any]], *, overrides: Sequence[str]) -> list[dict[str, Any]]:
    """The cells of ``rows``: each ``{"key": (scene, method, *override values), "flights",
    "failed", "done", "metrics": {figure: CellStats}}``, in the order first met."""
    cells: dict[tuple[Any, ...], list[dict[str, Any]]] = {}
    for row in rows:
        key = (row.get("scene"), row.get("method"), *(row.get(k) for k in overrides))
        cells.setdefault(key, []).append(row)
    out = []
    for key, members in cells.items():
        ok = [r for r in members if r.get("status") == "ok"]
        metrics = {
            name: CellStats.of([r[name] for r in ok if isinstance(r.get(name), int | float)])
            for name in METRICS
            if any(name in r for r in ok)
        }
        out.append(
            {
                "key": key,
                "flights": len(ok),
                "failed": len(members) - len(ok),
                "done": sum(r.get("outcome") == "done" for r in ok),
                "metrics": metrics,
            }
        )
    return out


def markdown(cells: list[dict[str, Any]], overrides: Sequence[str]) -> str:
    """The summary as a Markdown table: per cell, each figure's mean +/- std [95 % CI]."""
    names = [m for m in METRICS if any(m in c["metrics"] for c in cells)]
    head = [
        "scene",
        "method",
        *overrides,
        "flights",
        "failed",
        "done",
        *(METRICS[m] for m in names),
    ]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for c in cells:
        values = [str(v) for v in c["key"]]
        values += [str(c["flights"]), str(c["failed"]), str(c["done"])]
        values += [_cell_text(c["metrics"].get(m)) for m in names]
        lines.append("| " + " | ".join(values) + " |")
    return "\n".join(lines)


def _cell_text(s: CellStats | None) -> str:
    if s is None or s.n == 0:
        return ""
    if s.n == 1:
        return f"{s.mean:.3g}"
    return f"{s.mean:.3g} +/- {s.std:.2g} [{s.low:.3g}, {s.high:.3g}]"


def write_report(
    rows: Sequence[dict[str, Any]], out: Path, *, overrides: Sequence[str]
) -> tuple[str, list[Path]]:
    """``summary.md``, ``summary.csv`` (one line a cell and figure) and ``box_<scene>.png``
    into ``out``; the Markdown table and the files."""
    cells = summarise(rows, overrides=overrides)
    table = markdown(cells, overrides)
    written = [out / "summary.md", out / "summary.csv"]
    written[0].write_text(
        "# Sweep summary\n\nPer cell: mean +/- sample std [95 % confidence interval of the "
        "mean, Student's t] over the flights that ran; `done` counts outcome done.\n\n"
        + table
        + "\n",
        encoding="utf-8",
    )
    head = ["scene", "method", *overrides, "figure", "n", "mean", "std", "ci_low", "ci_high"]
    lines = [",".join(head)]
    for c in cells:
        for name, s in c["metrics"].items():
            key = [_csv(v) for v in c["key"]]
            lines.append(",".join([*key, name, str(s.n), *(_csv(v) for v in _numbers(s))]))
    written[1].write_text("\n".join(lines) + "\n", encoding="utf-8")
    written += _box_plots(rows, out, overrides)
    return table, written


def _numbers(s: CellStats) -> tuple[float, float, float, float]:
    return s.mean, s.std, s.low, s.high


def _csv(value: Any) -> str:
    if isinstance(value, float):
        return "" if math.isnan(value) else repr(value)
    text = "" if value is None else str(value)
    return f'"{text}"' if "," in text or '"' in text else text


def _box_plots(rows: Sequence[dict[str, Any]], out: Path, overrides: Sequence[str]) -> list[Path]:
    """One figure a scene: a panel a figure, a box a method (and override values)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = [r for r in rows if r.get("status") == "ok"]
    written = []
    for scene in dict.fromkeys(r.get("scene") for r in ok):
        mine = [r for r in ok if r.get("scene") == scene]
        groups: dict[str, list[dict[str, Any]]] = {}
        for r in mine:
            label = " ".join([str(r.get("method")), *(f"{k}={r.get(k)}" for k in overrides)])
            groups.setdefault(label, []).append(r)
        shown = [m for m in BOXED if any(isinstance(r.get(m), int | float) for r in mine)]
        if not shown:
            continue
        fig, axes = plt.subplots(1, len(shown), figsize=(4.5 * len(shown), 4.2), dpi=100)
        for ax, metric in zip(np.atleast_1d(axes), shown, strict=True):
            data = {
                label: [r[metric] for r in g if isinstance(r.get(metric), int | float)]
                for label, g in groups.items()
            }
            data = {label: v for label, v in data.items() if v}
            ax.boxplot(list(data.values()), tick_labels=list(data), showmeans=True)
            ax.set_title(METRICS[metric], fontsize=10)
            ax.tick_params(axis="x", labelrotation=30, labelsize=7)
            ax.grid(True, axis="y", lw=0.3)
        fig.suptitle(f"{scene}: {len(mine)} flights")
        fig.tight_layout()
        path = out / f"box_{_slug(str(scene))}.png"
        fig.savefig(path)
        plt.close(fig)
        written.append(path)
    return written


def _slug(name: str) -> str:
    """A file name's part of a scene's name.

    >>> _slug("paper scene 2 (Fig. 2b)")
    'paper-scene-2-fig-2b'
    """
    return re.sub(r"[^a-z0-9]+", "-", name.lower()).strip("-") or "scene"
