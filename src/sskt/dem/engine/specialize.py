"""Calling kernels that take their boundary and contact-law flags as compile-time literals.

The kernels of :mod:`sskt.dem.engine.simulate` and :func:`sskt.dem.engine.quantity.contact_sums`
take ``le`` (Lees–Edwards boundary) and ``fric`` (tangential law and spins) as their first two
arguments and ask Numba to compile them as literals (``numba.literally``), so that each combination
is its own specialization with the other combinations' branches removed. From Python those flags are
plain ``bool``: Numba's dispatcher finds no overload for ``(bool, bool, ...)``, runs the front end of
the compiler again until it meets ``literally``, and only then takes the literal specialization it
already has — about 0.05–0.2 s on every call, whatever the work. :func:`call` does that look-up once
per flag values and argument types and then calls the compiled specialization directly.

The argument types are recognised by the fingerprints Numba's own dispatcher keys its type cache on
(a few bytes per argument: kind, dimensions, layout, dtype; about 0.3 µs each); where those are not
available, by ``numba.typeof`` (about 20 µs per array).

Each parallel kernel also has a *serial twin* (:func:`serial_twin`): the same Python function
compiled without ``parallel``, whose ``prange`` loops are plain loops over the same chunks in the
same order. The kernels' results never depend on the thread count, so a twin gives its kernel's
result bit for bit. A run on one thread calls the twins, so it never compiles a parallel region
(about a fifth of a combination's compile time) nor launches one. Python callers pick with
:func:`threaded`; the compiled kernels that call parallel ones take an argument ``par``,
:func:`parallel_flag`: True on several threads, None on one. None is a type of its own, and Numba
removes the branches a comparison ``par is None`` decides before it types a function (it does not
do so for the value of a boolean, even a literal one), so each choice is its own specialization in
which the other's kernels are never compiled.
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


def call(kernel, *args, n_flags: int = 2):
    """``kernel(*args)``, where the first ``n_flags`` arguments are the kernel's literal flags."""
    flags = tuple(bool(a) for a in args[:n_flags])
    key = _key(kernel, flags, args[n_flags:])
    entry = _ENTRY.get(key)
    if entry is not None:
        return entry(*args)
    out = kernel(*args)  # compiles, or loads from the disk cache, the literal specialization
    want = tuple(types.literal(f) for f in flags) + tuple(kernel.typeof_pyval(a) for a in args[n_flags:])
    for sig, cres in kernel.overloads.items():
        if tuple(sig) == want:
            _ENTRY[key] = cres.entry_point
            break
    return out
