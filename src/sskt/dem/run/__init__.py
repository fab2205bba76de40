"""The run around the DEM engine: case files, initial state, runners, outputs, checkpoints, sweeps.

:mod:`~sskt.dem.run.case` (validated case files), :mod:`~sskt.dem.run.init` (packings and
Maxwellian velocities), :mod:`~sskt.dem.run.runner` (:func:`sskt.dem.run`: one loop for every case),
:mod:`~sskt.dem.run.sheared` (what sheared and frictional runs add), :mod:`~sskt.dem.run.stepper`
(the runner's interface to the engine), :mod:`~sskt.dem.run.checkpoint` (checkpoints),
:mod:`~sskt.dem.run.files` (atomic and appended files, the folder lock), :mod:`~sskt.dem.run.columns`
(the series columns and their units), :mod:`~sskt.dem.run.io` (series,
JSON and trajectory files), :mod:`~sskt.dem.run.sweep` (parameter sweeps),
:mod:`~sskt.dem.run.combination` and :mod:`~sskt.dem.run.compile` (the kernel combinations, compiled ahead).

The entry point is the function ``sskt.dem.run``; this package is reached by its module paths
(``from sskt.dem.run.runner import ...``).
"""
