"""Output: the time-series table and JSON files (trajectories: :mod:`sskt.dem.run.trajectory`)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from ..engine.quantity import TENSOR_ORDER

#: The series columns (a contract, SI units), then the extra pressure-tensor components.
SERIES_COLUMNS = ("t", "T_k", "T_e", "T_g", "E_kin", "E_el", "n_contacts", "contacts_per_particle",
                  "collision_rate", "binary_fraction", "mean_contact_duration", "p_kin", "p_col", "p", "tau_xy")
EXTRA_COLUMNS = tuple("P_" + c for c in TENSOR_ORDER)
UNITS = {"t": "s", "T_k": "m^2/s^2", "T_e": "m^2/s^2", "T_g": "m^2/s^2", "E_kin": "J", "E_el": "J",
         "n_contacts": "-", "contacts_per_particle": "-", "collision_rate": "1/s", "binary_fraction": "-",
         "mean_contact_duration": "s", "p_kin": "Pa", "p_col": "Pa", "p": "Pa", "tau_xy": "Pa",
         **{c: "Pa" for c in EXTRA_COLUMNS}}


class Series:
    """A small column table: ``series["T_k"]`` is a NumPy array; rows are appended while running."""

    def __init__(self, columns=SERIES_COLUMNS + EXTRA_COLUMNS, data: dict | None = None):
        self._cols = tuple(columns)
        self._data = {c: [float(v) for v in data[c]] if data else [] for c in self._cols}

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

    def to_csv(self, path: str | Path) -> None:
        """Write a CSV with a header row; floats with 17 significant digits (lossless)."""
        lines = [",".join(self._cols)]
        for r in range(len(self)):
            lines.append(",".join(repr(float(self._data[c][r])) for c in self._cols))
        Path(path).write_text("\n".join(lines) + "\n")

    @classmethod
    def read_csv(cls, path: str | Path) -> "Series":
        """Read a CSV written by :meth:`to_csv`."""
        text = Path(path).read_text().splitlines()
        cols = text[0].split(",")
        data = {c: [] for c in cols}
        for line in text[1:]:
            for c, v in zip(cols, line.split(",")):
                data[c].append(float(v))
        return cls(cols, data)


def write_json(path: str | Path, data: dict) -> None:
    """JSON with NaN written as null."""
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

    Path(path).write_text(json.dumps(clean(data), indent=2) + "\n")
