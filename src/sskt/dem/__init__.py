"""Soft-sphere DEM engine (Numba): periodic homogeneous gases, Lees–Edwards simple shear, friction.

Modules, one per concern: :mod:`~sskt.dem.space` (periodic box), :mod:`~sskt.dem.partition`
(cell and Verlet lists, contact history), :mod:`~sskt.dem.contact` (the LSD law),
:mod:`~sskt.dem.simulate` (velocity-Verlet kernels), :mod:`~sskt.dem.quantity` (measurements),
:mod:`~sskt.dem.state`, :mod:`~sskt.dem.init` (packings), :mod:`~sskt.dem.engine`,
:mod:`~sskt.dem.runner` (:func:`run`), :mod:`~sskt.dem.io`. Shear and friction (``[flow] kind =
"shear"`` or ``mu > 0``): :mod:`~sskt.dem.lees_edwards` (sliding-brick geometry),
:mod:`~sskt.dem.friction` (tangential law), both options of the one set of kernels, and
:mod:`~sskt.dem.runner_shear`.
"""

import os as _os

# OpenMP threads of the Numba kernels spin at most ~10k iterations before sleeping at a barrier
# (libgomp's default is 300k, or 30 billion with OMP_WAIT_POLICY=active). Two parallel regions per
# time step on a machine shared with other jobs otherwise burn the CPU a descheduled partner
# needs; measured here 1.8e7 vs 5e6 particle-steps/s (2 threads, N = 1e5, load average 5).
# A user's own setting wins; it must be set before the OpenMP runtime loads.
_os.environ.setdefault("GOMP_SPINCOUNT", "10000")

from . import _numba_cache  # noqa: E402

_numba_cache.refresh()  # before any kernel module is imported (see its docstring)

from .case import Case, case_from_dict, load_case  # noqa: E402
from .init import initial_state  # noqa: E402
from .runner import Result, run  # noqa: E402
from .state import State  # noqa: E402

#: Flow kinds the built-in engine runs (``[flow] kind``); "shear" is Lees–Edwards simple shear.
FLOW_KINDS = ("periodic", "shear")

__all__ = ["FLOW_KINDS", "Case", "Result", "State", "case_from_dict", "initial_state", "load_case", "run"]
