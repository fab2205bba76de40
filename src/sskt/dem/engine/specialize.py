"""Calling kernels that take their boundary and contact-law flags as compile-time literals.

The kernels of :mod:`sskt.dem.engine.simulate` and :func:`sskt.dem.engine.quantity.contact_sums`
take ``le`` (Lees–Edwards boundary) and ``fric`` (tangential law and spins) as their first two
arguments and ask Numba to compile them as literals (``numba.literally``), so that each combination
is its own specialization with the other combinations' branches removed. From Python those flags are
plain ``bool``: Numba's dispatcher finds no overload for ``(bool, bool, ...)``, runs the front end of
the compiler again until it meets ``literally``, and only then takes the literal specialization it
already has — about 0.05–0.1 s on every call, whatever the work. :func:`call` does that look-up once
per flag values and argument types and then calls the compiled specialization directly.
"""

from __future__ import annotations

from numba.core import types

#: (kernel, flags, argument types) -> compiled entry point of the literal specialization
_ENTRY: dict = {}


def call(kernel, *args, n_flags: int = 2):
    """``kernel(*args)``, where the first ``n_flags`` arguments are the kernel's literal flags."""
    flags = tuple(bool(a) for a in args[:n_flags])
    rest = tuple(kernel.typeof_pyval(a) for a in args[n_flags:])
    key = (kernel, flags, rest)
    entry = _ENTRY.get(key)
    if entry is not None:
        return entry(*args)
    out = kernel(*args)  # compiles, or loads from the disk cache, the literal specialization
    want = tuple(types.literal(f) for f in flags) + rest
    for sig, cres in kernel.overloads.items():
        if tuple(sig) == want:
            _ENTRY[key] = cres.entry_point
            break
    return out
