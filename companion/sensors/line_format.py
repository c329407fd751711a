"""A detector's line read as a reading: the format the mission file declares.

Pure: a line (bytes) in, a value or the reason it is none out. The reasons
are the intake's rejections (``companion.mission.intake``): ``unparsed`` (the
line does not match its format, or its value is no number) and ``header``
(a CSV header line, taken to find the column and not counted as a reading).

>>> from companion.config import LinesSource
>>> fmt = LineFormat(LinesSource(kind="lines", port="/dev/ttyUSB0",
...     regex=r"CPS, (?P<value>[0-9.]+)"), sensor_units="cps")
>>> fmt.parse(b"CPS, 42.5, CPM, 2550\\r\\n")
(42.5, '')
>>> fmt.parse(b"garbled")
(None, 'unparsed')
>>> csv = LineFormat(LinesSource(kind="lines", port="p", csv_column="cpm", units="cpm"),
...     sensor_units="cps")
>>> csv.parse(b"time,cpm,usv"), csv.parse(b"12:00:01,120,0.1")
((None, 'header'), (2.0, ''))
>>> LineFormat(LinesSource(kind="lines", port="p", json_field="rad.cps"),
...     sensor_units="cps").parse(b'{"rad": {"cps": 7}}')
(7.0, '')
"""

from __future__ import annotations

import json
import re
from typing import Any

from companion.config import LinesSource
from companion.config.source import unit_factor

__all__ = ["LineFormat"]


class LineFormat:
    """Reads a value out of each line as ``source`` declares, in the sensor's units.

    Parameters
    ----------
    source
        The mission's ``sensor.source`` (a ``lines`` source).
    sensor_units
        ``sensor.units``: the value is converted to them from ``source.units``.
    """

    def __init__(self, source: LinesSource, *, sensor_units: str) -> None:
        self.source = source
        self.factor = unit_factor(source.units, sensor_units)
        self._regex = None if source.regex is None else re.compile(source.regex)
        column = source.csv_column
        # a column named: its index is learnt from the header line; an index: known
        self._column: int | None = column if isinstance(column, int) else None
        self._field = None if source.json_field is None else source.json_field.split(".")

    def parse(self, line: bytes) -> tuple[float | None, str]:
        """``(value, "")`` in the sensor's units, or ``(None, why)``."""
        text = line.decode("utf-8", errors="replace").strip().lstrip("\ufeff")
        if self._regex is not None:
            found = self._regex.search(text)
            raw: Any = None if found is None else found.group("value")
        elif self._field is not None:
            raw = self._json_value(text)
        else:
            if self._is_header(text):
                return None, "header"
            raw = self._csv_value(text)
        value = _number(raw)
        if value is None:
            return None, "unparsed"
        return value * self.factor, ""

    def _json_value(self, text: str) -> Any:
        try:
            node: Any = json.loads(text)
        except ValueError:
            return None
        assert self._field is not None
        for key in self._field:
            if not isinstance(node, dict) or key not in node:
                return None
            node = node[key]
        return node

    def _is_header(self, text: str) -> bool:
        """A line naming the column: remember where it is."""
        name = self.source.csv_column
        if not isinstance(name, str):
            return False
        cells = [c.strip() for c in text.split(self.source.csv_delimiter)]
        if name not in cells:
            return False
        self._column = cells.index(name)
        return True

    def _csv_value(self, text: str) -> str | None:
        if self._column is None:
            return None  # no header seen yet: which column is it?
        cells = text.split(self.source.csv_delimiter)
        return cells[self._column].strip() if self._column < len(cells) else None


def _number(raw: Any) -> float | None:
    """A float from a string or a JSON number; None if it is neither.

    A NaN or an infinity is a number here: the intake rejects it as ``nan``,
    as it does a MAVLink reading's.
    """
    if isinstance(raw, bool) or raw is None:
        return None
    if isinstance(raw, int | float):
        return float(raw)
    if not isinstance(raw, str):
        return None
    try:
        return float(raw)
    except ValueError:
        return None
