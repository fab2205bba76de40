"""Soft-sphere DEM engine (Numba): periodic homogeneous gases, Lees–Edwards simple shear, friction.

Three parts: :mod:`sskt.dem.engine` (boundary, neighbour list, contact laws, compiled kernels,
measurements), :mod:`sskt.dem.run` (case files, initial state, runners, outputs, checkpoints,
sweeps) and :mod:`sskt.dem.lammps` (the LAMMPS backend). The public names (:func:`run`,
:class:`Case`, :func:`load_case`, :func:`initial_state`, :class:`State`, :class:`Result`) are
importable from here.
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

from .run.case import Case, case_from_dict, load_case  # noqa: E402
from .run.init import initial_state  # noqa: E402
from .run.common import Result  # noqa: E402
from .run.runner import run  # noqa: E402
from .engine.state import State  # noqa: E402

#: Flow kinds the built-in engine runs (``[flow] kind``); "shear" is Lees–Edwards simple shear.
FLOW_KINDS = ("periodic", "shear")

__all__ = ["FLOW_KINDS", "Case", "Result", "State", "case_from_dict", "initial_state", "load_case", "run"]
