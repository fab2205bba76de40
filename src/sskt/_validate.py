"""Input validation shared by every public entry point.

Every check raises :class:`ParameterError` (a :class:`ValueError`) whose message names the
parameter, the value it got and the allowed range, so that the CLI can print it as one line.
"""

from __future__ import annotations

import math

import numpy as np


class ParameterError(ValueError):
    """A parameter is outside its allowed range; the message names it and the range."""


class RunError(RuntimeError):
    """A run cannot go on (e.g. the time step is too coarse for the speeds reached); the message says
    why and what to change, so the CLI prints it as one line and exits with 1."""


def _fmt(value) -> str:
    arr = np.asarray(value)
    if arr.ndim == 0:
        return f"{float(arr):.6g}"
    return f"array with values in [{np.nanmin(arr):.6g}, {np.nanmax(arr):.6g}]"


def _as_float_array(name: str, value) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a number, got {value!r}") from None
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"{name} must be finite, got {_fmt(arr)}")
    return arr


def positive(name: str, value, unit: str = "") -> np.ndarray:
    """Return ``value`` as float64 after checking ``value > 0`` (finite)."""
    arr = _as_float_array(name, value)
    if np.any(arr <= 0.0):
        raise ParameterError(f"{name} = {_fmt(arr)} is out of range: must be > 0{_unit(unit)}")
    return arr


def non_negative(name: str, value, unit: str = "") -> np.ndarray:
    """Return ``value`` as float64 after checking ``value >= 0`` (finite)."""
    arr = _as_float_array(name, value)
    if np.any(arr < 0.0):
        raise ParameterError(f"{name} = {_fmt(arr)} is out of range: must be >= 0{_unit(unit)}")
    return arr


def in_range(
    name: str,
    value,
    low: float,
    high: float,
    *,
    low_open: bool = True,
    high_open: bool = True,
    unit: str = "",
) -> np.ndarray:
    """Return ``value`` as float64 after checking it lies in the interval (low, high).

    ``low_open``/``high_open`` choose open or closed ends; the message prints the interval in
    standard notation, e.g. ``e = 1.2 is out of range: must be in (0, 1]``.
    """
    arr = _as_float_array(name, value)
    bad_low = arr <= low if low_open else arr < low
    bad_high = arr >= high if high_open else arr > high
    if np.any(bad_low | bad_high):
        lb = "(" if low_open else "["
        hb = ")" if high_open else "]"
        raise ParameterError(
            f"{name} = {_fmt(arr)} is out of range: must be in {lb}{_num(low)}, {_num(high)}{hb}{_unit(unit)}"
        )
    return arr


def restitution(value, name: str = "e") -> np.ndarray:
    """Normal coefficient of restitution, 0 < e <= 1."""
    return in_range(name, value, 0.0, 1.0, low_open=True, high_open=False)


def _num(x: float) -> str:
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return f"{x:g}"


def _unit(unit: str) -> str:
    return f" {unit}" if unit else ""


def scalar_or_array(arr: np.ndarray):
    """Return a Python float for 0-d input, the array otherwise."""
    return float(arr) if np.ndim(arr) == 0 else arr
