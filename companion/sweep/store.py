"""Where a sweep's results live: an append-only ``results.jsonl``, tables made from it.

Every attempt's record is appended and fsync'd as it arrives, so a Ctrl-C, a
crash or a killed machine loses nothing that finished. A task's row is its
last record; a task is finished when that is a success, or a failure of its
last allowed attempt. ``results.parquet`` and ``results.csv`` are written from
the rows of the tasks asked for, one each (pyarrow).

>>> store = ResultStore(None)
>>> store.add({"task_id": "a", "status": "failed", "attempt": 1, "error": "x"})
>>> store.finished(max_attempts=2)
set()
>>> store.add({"task_id": "a", "status": "ok", "attempt": 2})
>>> store.finished(max_attempts=2), store.rows(["a"])[0]["status"]
({'a'}, 'ok')
"""

from __future__ import annotations

import json
import logging
import math
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

__all__ = ["ResultStore"]

logger = logging.getLogger(__name__)

JSONL = "results.jsonl"


class ResultStore:
    """A sweep's results, in ``directory`` (None: in memory only, for a benchmark)."""

    def __init__(self, directory: Path | None) -> None:
        self.directory = directory
        self._last: dict[str, dict[str, Any]] = {}
        self._fh = None
        if directory is not None:
            directory.mkdir(parents=True, exist_ok=True)
            path = directory / JSONL
            if path.exists():
                self._read(path)
            self._fh = path.open("a", encoding="utf-8")

    def _read(self, path: Path) -> None:
        lines = path.read_text(encoding="utf-8").splitlines()
        for number, line in enumerate(lines, 1):
            try:
                record = json.loads(line)
                self._last[record["task_id"]] = record
            except (json.JSONDecodeError, KeyError, TypeError):
                # a line cut short by a crash mid-write: its task is simply run again
                logger.warning("%s:%d: not a whole record, ignored", path, number)

    def add(self, record: dict[str, Any]) -> None:
        """Keep ``record`` (a dict with ``task_id``), durably before returning."""
        self._last[record["task_id"]] = record
        if self._fh is not None:
            self._fh.write(json.dumps(record, default=_plain, allow_nan=True) + "\n")
            self._fh.flush()
            os.fsync(self._fh.fileno())

    def finished(self, *, max_attempts: int) -> set[str]:
        """The task ids not to run again: succeeded, or failed on their last attempt."""
        return {
            task_id
            for task_id, r in self._last.items()
            if r.get("status") == "ok" or r.get("attempt", 1) >= max_attempts
        }

    def last(self, task_id: str) -> dict[str, Any] | None:
        return self._last.get(task_id)

    def rows(self, task_ids: Iterable[str]) -> list[dict[str, Any]]:
        """The last record of each of ``task_ids`` that has one, in that order."""
        return [self._last[t] for t in task_ids if t in self._last]

    def write_tables(self, task_ids: Iterable[str]) -> list[Path]:
        """``results.parquet`` and ``results.csv`` of those tasks; the files written."""
        if self.directory is None:
            return []
        import pyarrow as pa
        import pyarrow.csv
        import pyarrow.parquet

        rows = self.rows(task_ids)
        columns: dict[str, None] = {}
        for row in rows:
            columns.update(dict.fromkeys(row))
        data = {c: _column([row.get(c) for row in rows]) for c in columns}
        table = pa.table(data) if rows else pa.table({"task_id": pa.array([], pa.string())})
        parquet, csv = self.directory / "results.parquet", self.directory / "results.csv"
        pyarrow.parquet.write_table(table, _partial(parquet))
        pyarrow.csv.write_csv(table, _partial(csv))
        for path in (parquet, csv):
            _partial(path).replace(path)  # whole or not at all
        return [parquet, csv]

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None

    def __enter__(self) -> ResultStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _partial(path: Path) -> Path:
    return path.with_name(path.name + ".partial")


def _column(values: list[Any]) -> Any:
    """One column as pyarrow takes it: numbers that mix ints and floats as floats,
    anything else that mixes types as text."""
    import pyarrow as pa

    kinds = {type(v) for v in values if v is not None}
    if kinds <= {int, float} and float in kinds:
        return pa.array([None if v is None else float(v) for v in values], pa.float64())
    if len(kinds) > 1:
        return pa.array([None if v is None else str(v) for v in values], pa.string())
    return pa.array(values)


def _plain(value: Any) -> Any:
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, float) and math.isnan(value):
        return None
    return str(value)
