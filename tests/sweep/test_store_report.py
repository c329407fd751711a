"""The result store and the report, without a cluster: tables, a torn line, the summary."""

from __future__ import annotations

import math

import pyarrow.parquet as pq

from companion.sweep import ResultStore
from companion.sweep.report import write_report


def rows():
    base = {"scene": "s", "mode": "offline", "mission.cruise_speed_m_s": 1}
    return [
        {**base, "task_id": "a", "method": "contour", "status": "ok", "attempt": 1,
         "outcome": "done", "hausdorff_m": 0.1, "samples": 80},
        {**base, "task_id": "b", "method": "contour", "status": "ok", "attempt": 2,
         "outcome": "suspect", "hausdorff_m": 0.3, "samples": 90.5},
        {**base, "task_id": "c", "method": "contour", "status": "failed", "attempt": 2,
         "error": "TaskTimeout: took longer than 1 s"},
        {**base, "task_id": "d", "method": "adaptive", "status": "ok", "attempt": 1,
         "outcome": "incomplete", "hausdorff_m": math.nan, "samples": 300},
    ]  # fmt: skip


def test_a_torn_last_line_is_run_again_and_the_tables_hold_one_row_a_task(tmp_path):
    with ResultStore(tmp_path) as store:
        for row in rows():
            store.add(row)
        store.add({**rows()[0], "hausdorff_m": 0.2})  # a later record of a replaces the first
    with (tmp_path / "results.jsonl").open("a") as fh:
        fh.write('{"task_id": "e", "sta')  # killed mid-write
    with ResultStore(tmp_path) as store:
        assert store.finished(max_attempts=2) == {"a", "b", "c", "d"}
        written = store.write_tables(["a", "b", "c", "d", "e"])
    table = pq.read_table(written[0]).to_pylist()
    assert [r["task_id"] for r in table] == ["a", "b", "c", "d"]
    assert table[0]["hausdorff_m"] == 0.2
    assert table[1]["samples"] == 90.5 and table[0]["samples"] == 80.0  # ints and floats: floats
    assert table[2]["error"].startswith("TaskTimeout") and table[2]["hausdorff_m"] is None
    assert written[1].read_text().count("\n") == 5  # the header and four rows


def test_the_summary_counts_failures_apart_and_skips_nan(tmp_path):
    table, written = write_report(rows(), tmp_path, overrides=["mission.cruise_speed_m_s"])
    lines = table.splitlines()
    assert lines[0].startswith("| scene | method | mission.cruise_speed_m_s | flights | failed")
    contour = next(line for line in lines if "| contour |" in line)
    assert "| 2 | 1 | 1 |" in contour  # two flights, one failed, one done
    assert "0.2 +/- 0.14 [-1.07, 1.47]" in contour  # mean, std, Student's 95 % CI of 0.1, 0.3
    adaptive = next(line for line in lines if "| adaptive |" in line)
    assert "| 300 |" in adaptive  # one flight: its value, no spread; its NaN left out
    assert {p.name for p in written} == {"summary.md", "summary.csv", "box_s.png"}
