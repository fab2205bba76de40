"""Output: the time-series table and JSON files (trajectories: :mod:`sskt.dem.run.trajectory`).

``series.csv`` is a header row of column names, a comment line with the unit of each column
(:func:`sskt.dem.run.columns.units_line`), then one row per sample with floats written losslessly
(17 significant digits). It reads with ``pandas.read_csv(path, comment="#")``,
``numpy.genfromtxt(path, delimiter=",", names=True)`` or :meth:`Series.read_csv`.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from .columns import EXTRA_COLUMNS, SERIES_COLUMNS, UNITS, parse_units_line, units_line
from .files import write_atomic

__all__ = ["EXTRA_COLUMNS", "SERIES_COLUMNS", "UNITS", "Series", "write_json"]


class Series:
    """A small column table: ``series["T_k"]`` is a NumPy array; rows are appended while running."""

    def __init__(self, columns=SERIES_COLUMNS + EXTRA_COLUMNS, data: dict | None = None):
        self._cols = tuple(columns)
        self._data = {c: [float(v) for v in data[c]] if data else [] for c in self._cols}
        #: unit of each column
        self.units = {c: UNITS.get(c, "?") for c in self._cols}

    @property
    def columns(self) -> tuple[str, ...]:
        """Column names, in order."""
        return self._cols

    def append(self, row: dict) -> None:
        """Append one row (missing columns become NaN)."""
        for c in self._cols:
            self._data[c].append(float(row.get(c, math.nan)))

    def __getitem__(self, name: str) -> np.ndarray:
        return np.asarray(self._data[name], dtype=np.float64)

    def __len__(self) -> int:
        return len(self._data[self._cols[0]])

    def __contains__(self, name: str) -> bool:
        return name in self._data

    def to_dict(self) -> dict[str, np.ndarray]:
        """Columns as a dict of arrays."""
        return {c: self[c] for c in self._cols}

    def header_text(self) -> str:
        """The header of ``series.csv``: column names, then the units line."""
        return ",".join(self._cols) + "\n" + units_line(self._cols) + "\n"

    def row_text(self, r: int) -> str:
        """Row ``r`` as a CSV line (floats with 17 significant digits: lossless)."""
        return ",".join(repr(float(self._data[c][r])) for c in self._cols) + "\n"

    def csv_text(self) -> str:
        """The whole table as ``series.csv`` holds it."""
        return self.header_text() + "".join(self.row_text(r) for r in range(len(self)))

    def to_csv(self, path: str | Path) -> None:
        """Write ``series.csv`` (header row, units line, rows; see the module docstring), atomically."""
        write_atomic(Path(path), self.csv_text())

    @classmethod
    def read_csv(cls, path: str | Path) -> "Series":
        """Read a CSV written by :meth:`to_csv` (comment lines skipped; units in ``series.units``)."""
        text = Path(path).read_text().splitlines()
        cols = text[0].split(",")
        data = {c: [] for c in cols}
        units = None
        for line in text[1:]:
            if line.startswith("#"):
                units = units or parse_units_line(line, cols)
                continue
            for c, v in zip(cols, line.split(",")):
                data[c].append(float(v))
        out = cls(cols, data)
        if units:
            out.units = units
        return out


def write_json(path: str | Path, data: dict) -> None:
    """JSON with NaN written as null, written atomically."""
    def clean(o):
        if isinstance(o, dict):
            return {k: clean(v) for k, v in o.items()}
        if isinstance(o, (list, tuple)):
            return [clean(v) for v in o]
        if isinstance(o, (float, np.floating)):
            return None if not math.isfinite(float(o)) else float(o)
        if isinstance(o, np.integer):
            return int(o)
        return o

    write_atomic(Path(path), json.dumps(clean(data), indent=2) + "\n")
