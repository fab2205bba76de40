"""``sskt.analyze``: judge every kinetic-theory model against anyone's DEM trajectory.

:func:`analyze` reads a LAMMPS/LIGGGHTS text dump or an extended XYZ file frame by frame
(:mod:`~sskt.analyze.reader`), measures each frame with the DEM engine's own kernels
(:mod:`~sskt.analyze.measure`, contact events in :mod:`~sskt.analyze.events`), averages over a
steady window and sets every registered model beside the measurement (:mod:`~sskt.analyze.compare`).
The command line is ``sskt analyze`` (:mod:`~sskt.analyze.cli`).
"""

from .core import Analysis, analyze
from .measure import Units
from .reader import Frame, TrajectoryError, read_frames

__all__ = ["Analysis", "Frame", "TrajectoryError", "Units", "analyze", "read_frames"]
