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
"""

from __future__ import annotations

from numba.core import types

try:  # the dispatcher's C helper (present in every Numba release this package supports)
    from numba._dispatcher import compute_fingerprint as _fingerprint
except ImportError:  # pragma: no cover - a Numba without it: fall back to full typing
    _fingerprint = None

#: (kernel, flags, argument fingerprints or types) -> compiled entry point of the literal specialization
_ENTRY: dict = {}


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
