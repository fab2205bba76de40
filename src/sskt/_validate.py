"""Input validation shared by every public entry point.

Every check raises :class:`ParameterError` (a :class:`ValueError`) whose message names the
parameter, the value it got and the allowed range, so that the CLI can print it as one line.
"""

from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path

import click
import numpy as np


class ParameterError(ValueError):
    """A parameter is outside its allowed range; the message names it and the range."""


class RunError(RuntimeError):
    """A run cannot go on (e.g. the time step is too coarse for the speeds reached); the message says
    why and what to change, so the CLI prints it as one line and exits with 1."""


def _fmt(value) -> str:
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 0:
        return f"{float(arr):.6g}"
    bad = ~np.isfinite(arr)
    if np.any(bad):  # name the first entry that is not a number, not a range that leaves it out
        idx = np.unravel_index(int(np.flatnonzero(bad)[0]), arr.shape)
        where = idx[0] if arr.ndim == 1 else idx
        return f"an array of shape {arr.shape} with {float(arr[idx]):g} at index {where}"
    return f"array with values in [{arr.min():.6g}, {arr.max():.6g}]"


def _scalar(value) -> float | None:
    """``value`` as a float if it is one float64 number (a Python float, a NumPy float64 or a 0-d
    float64 array), else None. The checks below take this path first: a model evaluated point by
    point (a jackknife, a root finder) validates its inputs thousands of times, and NumPy's array
    checks cost microseconds each on a single number."""
    t = type(value)
    if t is float or t is np.float64:
        return float(value)
    if t is np.ndarray and value.ndim == 0 and value.dtype == np.float64:
        return float(value)
    return None


def is_number(value) -> bool:
    """Whether ``value`` is one real number: a Python or NumPy integer or float, or a 0-d array of one
    (booleans are not)."""
    if isinstance(value, np.ndarray):
        return value.ndim == 0 and value.dtype.kind in "fiu"
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))


def _as_array(value) -> np.ndarray:
    """What :func:`_as_float_array` returns for a value :func:`_scalar` accepted."""
    return value if type(value) is np.ndarray else np.asarray(value, dtype=np.float64)


def _as_float_array(name: str, value) -> np.ndarray:
    x = _scalar(value)
    if x is not None and math.isfinite(x):  # one finite float64: the common case, without the array checks
        return _as_array(value)
    # None and booleans convert to float64 silently (None as nan, True as 1): refuse them by name
    if value is None or isinstance(value, (bool, np.bool_)):
        raise ParameterError(f"{name} must be a number, got {value!r}")
    if not isinstance(value, (int, float, np.number)):
        raw = np.asarray(value) if not isinstance(value, np.ndarray) else value
        if raw.dtype.kind == "b" or (raw.dtype.kind == "O" and any(x is None or isinstance(x, (bool, np.bool_))
                                                                    for x in raw.flat)):
            raise ParameterError(f"{name} must be numbers, got {value!r}")
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a number, got {value!r}") from None
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"{name} must be finite, got {_fmt(arr)}")
    return arr


def _one(name: str, arr: np.ndarray) -> float:
    """The single number of a checked ``arr``; an array of several is refused by name."""
    if np.ndim(arr) != 0:
        raise ParameterError(f"{name} must be a single number, got an array of shape {np.shape(arr)}")
    return float(arr)


def positive(name: str, value, unit: str = "", *, scalar: bool = False):
    """Return ``value`` as float64 after checking ``value > 0`` (finite); a float with ``scalar=True``."""
    x = _scalar(value)
    if x is not None and 0.0 < x < math.inf:
        return x if scalar else _as_array(value)
    arr = _as_float_array(name, value)
    if np.any(arr <= 0.0):
        raise ParameterError(f"{name} = {_fmt(arr)} is out of range: must be > 0{_unit(unit)}")
    return _one(name, arr) if scalar else arr


def non_negative(name: str, value, unit: str = "", *, scalar: bool = False):
    """Return ``value`` as float64 after checking ``value >= 0`` (finite); a float with ``scalar=True``."""
    x = _scalar(value)
    if x is not None and 0.0 <= x < math.inf:
        return x if scalar else _as_array(value)
    arr = _as_float_array(name, value)
    if np.any(arr < 0.0):
        raise ParameterError(f"{name} = {_fmt(arr)} is out of range: must be >= 0{_unit(unit)}")
    return _one(name, arr) if scalar else arr


def in_range(
    name: str,
    value,
    low: float,
    high: float,
    *,
    low_open: bool = True,
    high_open: bool = True,
    unit: str = "",
    scalar: bool = False,
):
    """Return ``value`` as float64 after checking it lies in the interval (low, high).

    ``low_open``/``high_open`` choose open or closed ends; the message prints the interval in
    standard notation, e.g. ``e = 1.2 is out of range: must be in (0, 1]``. With ``scalar=True``
    the value must be one number, returned as a float.
    """
    x = _scalar(value)
    if (x is not None and math.isfinite(x) and (x > low if low_open else x >= low)
            and (x < high if high_open else x <= high)):
        return x if scalar else _as_array(value)
    arr = _as_float_array(name, value)
    bad_low = arr <= low if low_open else arr < low
    bad_high = arr >= high if high_open else arr > high
    if np.any(bad_low | bad_high):
        lb = "(" if low_open else "["
        hb = ")" if high_open else "]"
        raise ParameterError(
            f"{name} = {_fmt(arr)} is out of range: must be in {lb}{_num(low)}, {_num(high)}{hb}{_unit(unit)}"
        )
    return _one(name, arr) if scalar else arr


def restitution(value, name: str = "e", *, scalar: bool = False):
    """Normal coefficient of restitution, 0 < e <= 1."""
    return in_range(name, value, 0.0, 1.0, low_open=True, high_open=False, scalar=scalar)


def _num(x: float) -> str:
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return f"{x:g}"


def _unit(unit: str) -> str:
    return f" {unit}" if unit else ""


def scalar_or_array(arr: np.ndarray):
    """Return a Python float for 0-d input, the array otherwise."""
    return float(arr) if np.ndim(arr) == 0 else arr


# ---------------------------------------------------------------------------- magnitudes
#: Range of every dimensional input at the public interface (SI units): inside it every derived scale
#: (masses ρd³, contact times, pressures ρT, dissipation ρT^{3/2}/d, ...) stays a normal float64.
SI_MIN = 1e-30
SI_MAX = 1e30


def magnitude(name: str, value, unit: str = "", *, scalar: bool = False):
    """Return ``value`` as float64 after checking SI_MIN <= value <= SI_MAX (a dimensional scale)."""
    return in_range(name, value, SI_MIN, SI_MAX, low_open=False, high_open=False, unit=unit, scalar=scalar)


def at_most(name: str, value, high: float, unit: str = "", *, low: float = 0.0, scalar: bool = False):
    """Return ``value`` as float64 after checking low <= value <= high."""
    return in_range(name, value, low, high, low_open=False, high_open=False, unit=unit, scalar=scalar)


def all_finite(what: str, values: dict) -> None:
    """Raise ParameterError naming the first non-finite entry of ``values`` ({name: number})."""
    for key, val in values.items():
        if not np.all(np.isfinite(np.asarray(val, dtype=np.float64))):
            raise ParameterError(f"{what}: {key} = {_fmt(val)} is not representable in float64 at these inputs")


# ---------------------------------------------------------------------------- command-line numbers
class FiniteFloat(click.ParamType):
    """A click option type: a finite float (``nan``/``inf`` and booleans refused, naming the option)."""

    name = "float"

    def convert(self, value, param, ctx):
        if isinstance(value, bool):
            self.fail(f"{value!r} is a boolean, not a number", param, ctx)
        if isinstance(value, (int, float)):
            out = float(value)
        elif isinstance(value, str):
            try:
                out = float(value)
            except ValueError:
                self.fail(f"{value!r} is not a number", param, ctx)
        else:
            self.fail(f"{value!r} ({type(value).__name__}) is not a number", param, ctx)
        if not math.isfinite(out):
            self.fail(f"{value!r} is not a finite number", param, ctx)
        return out


#: Use as ``type=FLOAT`` for every float option of the CLI.
FLOAT = FiniteFloat()


# ---------------------------------------------------------------------------- files
def read_toml(path, what: str = "file") -> dict:
    """Read a TOML file; every failure is a ParameterError that names the file and says what is wrong."""
    import tomllib

    path = Path(path)
    if path.is_dir():
        raise ParameterError(f"{what} {str(path)!r} is a folder, not a TOML file")
    if not path.is_file():
        raise ParameterError(f"{what} {str(path)!r} does not exist")
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise ParameterError(f"{what} {path}: cannot be read ({exc.strerror or exc})") from None
    if b"\x00" in raw:
        raise ParameterError(f"{what} {path}: is a binary file, not TOML text")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise ParameterError(f"{what} {path}: is not UTF-8 text (byte 0x{raw[exc.start]:02x} on line {line}); "
                             "TOML files must be UTF-8") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{what} {path}: not valid TOML: {exc}") from None


def writable_folder(path, option: str = "--out") -> Path:
    """Create folder ``path`` (and its parents) and check that a file can be written in it.

    Called up front by every command that writes, so that an unwritable location (a read-only file
    system, a path under a file, ``/dev/null``, missing permission) is refused before any work with
    one line naming the path; returns the path.
    """
    if isinstance(path, str) and not path.strip():  # Path("") is the current folder: not what was meant
        raise ParameterError(f"{option or 'output folder'} {path!r}: the path is empty: give a folder")
    path = Path(path)
    label = f"{option} {path}" if option else str(path)
    if path.exists() and not path.is_dir():
        raise ParameterError(f"{label}: cannot write output there: it is a file, not a folder")
    for parent in path.parents:  # a file on the way ("out.csv/run") cannot hold a folder
        if parent.exists():
            if not parent.is_dir():
                raise ParameterError(f"{label}: cannot write output there: {parent} is a file, not a folder")
            break
    missing = [p for p in (path, *path.parents) if not p.exists()]
    try:
        path.mkdir(parents=True, exist_ok=True)
        _CREATED.extend(p for p in missing if p not in _CREATED)
        fd, probe = tempfile.mkstemp(prefix=".sskt-write-test-", dir=path)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise ParameterError(f"{label}: cannot write output there: {exc.strerror or exc}") from None
    return path


#: Folders :func:`writable_folder` created (they did not exist before), deepest last.
_CREATED: list[Path] = []


def forget_created_folders() -> None:
    """Keep the folders :func:`writable_folder` created (the command that asked for them succeeded)."""
    _CREATED.clear()


def remove_created_folders() -> None:
    """Remove the folders :func:`writable_folder` created that are still empty (a command that failed
    leaves no empty output folder behind); a folder with anything in it is kept."""
    for path in sorted(_CREATED, key=lambda p: len(p.parts), reverse=True):
        try:
            path.rmdir()  # only an empty folder
        except OSError:
            pass
    _CREATED.clear()


def os_error_line(exc: OSError) -> str:
    """One line for an OSError met while reading or writing: the path and the reason."""
    reason = exc.strerror or str(exc)
    if exc.filename is not None:
        where = str(exc.filename) + (f" -> {exc.filename2}" if exc.filename2 is not None else "")
        return f"{where}: {reason}"
    return reason


def available_memory() -> int | None:
    """Memory available to a new process [bytes] (MemAvailable of /proc/meminfo, or free pages), or None."""
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return None
