"""The run around the DEM engine: case files, initial state, runners, outputs, checkpoints, sweeps.

:mod:`~sskt.dem.run.case` (validated case files), :mod:`~sskt.dem.run.init` (packings and
Maxwellian velocities), :mod:`~sskt.dem.run.runner` (:func:`sskt.dem.run`, periodic runs) and
:mod:`~sskt.dem.run.runner_shear` (sheared and frictional runs), :mod:`~sskt.dem.run.io` (series,
JSON and trajectory files), :mod:`~sskt.dem.run.sweep` (parameter sweeps).

The entry point is the function ``sskt.dem.run``; this package is reached by its module paths
(``from sskt.dem.run.runner import ...``).
"""
