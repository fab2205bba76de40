"""Boundary conditions: the periodic cube (displacement and shift), written once.

Every kernel that needs a pair separation calls :func:`min_image`; every kernel that moves
particles calls :func:`wrap`. A sheared (Lees–Edwards) box will add its own pair of functions
here with the same signatures plus the shear offset.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(inline="always", cache=True)
def min_image(d: float, length: float, inv_length: float) -> float:
    """Minimum-image component of a separation d [m] in a periodic box of edge ``length`` [m].

    .. math:: d' = d - L\\,\\mathrm{rint}(d/L)

    ``rint`` rounds half to even, so ``min_image(-d) == -min_image(d)`` exactly: the two copies
    of a pair in a full neighbour list see bit-identical (antisymmetric) separations.
    """
    return d - length * np.rint(d * inv_length)


@njit(inline="always", cache=True)
def wrap(x: float, length: float) -> float:
    """Position x [m] shifted into [0, L).

    After a resolved time step x is at most one box length outside, and one shift does it; a state too
    fast for its step (which the engine then stops, :mod:`sskt.dem.engine.guard`) is wrapped by any
    number of box lengths, so that no cell index computed from x can fall outside the cell grid.
    """
    if x >= length:
        x -= length
        if x >= length:  # more than one box length (a state too fast for its step), or x == L after rounding
            x -= length * math.floor(x / length)
            if x >= length or x < 0.0:
                x = 0.0
    elif x < 0.0:
        x += length
        if x < 0.0:  # more than one box length
            x -= length * math.floor(x / length)
        if x >= length or x < 0.0:  # -tiny + L rounds to L
            x = 0.0
    return x


def wrap_array(x: np.ndarray, box: np.ndarray) -> np.ndarray:
    """All positions (N,3) [m] wrapped into [0, L) (any number of box lengths)."""
    y = np.mod(x, box)
    y[y >= box] = 0.0
    return y
