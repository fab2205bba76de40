"""Calling kernels whose boundary and contact-law flags are fixed when they compile.

The kernels of :mod:`sskt.dem.engine.simulate` and :func:`sskt.dem.engine.quantity.contact_sums`
take ``le`` (Lees–Edwards boundary) and ``fric`` (tangential law and spins) as their first two
arguments, each either the literal True (on) or None (off), and branch on them with ``flag is not
None``. Numba removes the branches such a test decides before it types a function: where the flag's
type is None, and where it is a literal (whose type can never be None). So each combination is its
own compiled, cached specialization, and the code of the options it does not use is not even typed
(7–10 % off the compile time of a combination other than the full one, against literal booleans).
Numba does not remove branches on the *value* of a boolean, even a literal one, which is why off is
None and not False.

From Python a True is typed as a plain ``bool``, not as the literal, so :func:`call` compiles (or
loads from the disk cache) the specialization for the literal signature itself, once per flag values
and argument types, and then calls its entry point directly. Kernels called from those kernels
receive the flags' types as they are and specialize the same way.

The argument types are recognised by the fingerprints Numba's own dispatcher keys its type cache on
(a few bytes per argument: kind, dimensions, layout, dtype; about 0.3 µs each); where those are not
available, by ``numba.typeof`` (about 20 µs per array).

Each parallel kernel also has a *serial twin* (:func:`serial_twin`): the same Python function
compiled without ``parallel``, whose ``prange`` loops are plain loops over the same chunks in the
same order. The kernels' results never depend on the thread count, so a twin gives its kernel's
result bit for bit. A run on one thread calls the twins, so it never compiles a parallel region
(about a fifth of a combination's compile time) nor launches one. Python callers pick with
:func:`threaded`; the compiled kernels that call parallel ones take an argument ``par``,
:func:`parallel_flag`: True on several threads, None on one, branched on in the same way.
"""

from __future__ import annotations

import types as pytypes

import numba
from numba import njit
from numba.core import types

try:  # the dispatcher's C helper (present in every Numba release this package supports)
    from numba._dispatcher import compute_fingerprint as _fingerprint
except ImportError:  # pragma: no cover - a Numba without it: fall back to full typing
    _fingerprint = None

#: (kernel, flags, argument fingerprints or types) -> compiled entry point of the literal specialization
_ENTRY: dict = {}


#: parallel kernel -> its serial twin (:func:`serial_twin`)
_SERIAL: dict = {}


def serial_twin(kernel):
    """``kernel``'s Python function compiled again without ``parallel`` (cached like it).

    The twin is a copy of the function named ``<name>_serial``: Numba keys its disk cache on a
    function's qualified name and first line, not on its options, so a second dispatcher of the same
    function would load the parallel kernel's cached code as its own.
    """
    py = kernel.py_func
    twin = pytypes.FunctionType(py.__code__, py.__globals__, py.__name__ + "_serial", py.__defaults__, py.__closure__)
    twin.__qualname__ = py.__qualname__ + "_serial"
    twin.__module__ = py.__module__
    twin.__doc__ = f"Serial twin of :func:`{py.__name__}` (the same loops, on the calling thread)."
    opts = {k: v for k, v in kernel.targetoptions.items() if k not in ("parallel", "nopython")}
    out = njit(cache=True, **opts)(twin)
    _SERIAL[kernel] = out
    return out


def parallel_flag() -> bool | None:
    """The kernels' ``par`` argument now: True when Numba runs several threads, None on one."""
    return True if numba.get_num_threads() > 1 else None


def threaded(kernel):
    """``kernel`` when Numba runs several threads now, else its serial twin (:func:`serial_twin`)."""
    return kernel if numba.get_num_threads() > 1 else _SERIAL[kernel]


def _key(kernel, flags: tuple, rest: tuple) -> tuple:
    if _fingerprint is not None:
        try:
            return (kernel, flags, True, tuple(map(_fingerprint, rest)))
        except Exception:  # a value the C helper does not fingerprint: type it the slow way
            pass
    return (kernel, flags, False, tuple(kernel.typeof_pyval(a) for a in rest))


def flag(on: bool):
    """A kernel's flag argument: True when ``on``, else None (see the module docstring)."""
    return True if on else None


def call(kernel, *args, n_flags: int = 2):
    """``kernel(*args)``, where the first ``n_flags`` arguments are the kernel's flags, given as bools
    and passed as the literal True or None (:func:`flag`)."""
    flags = tuple(bool(a) for a in args[:n_flags])
    rest = args[n_flags:]
    key = _key(kernel, flags, rest)
    entry = _ENTRY.get(key)
    if entry is None:
        sig = tuple(types.literal(True) if f else types.none for f in flags) + tuple(
            kernel.typeof_pyval(a) for a in rest)
        entry = kernel.compile(sig)  # compiles, or loads from the disk cache, that specialization
        _ENTRY[key] = entry
    return entry(*map(flag, flags), *rest)
