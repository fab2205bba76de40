"""The DEM engine: boundary, neighbour list, contact laws, compiled kernels and measurements.

:mod:`~sskt.dem.engine.space` (periodic box), :mod:`~sskt.dem.engine.lees_edwards` (sliding-brick
geometry), :mod:`~sskt.dem.engine.partition` (cell and Verlet lists, contact history),
:mod:`~sskt.dem.engine.contact` (the LSD normal law), :mod:`~sskt.dem.engine.friction` (tangential
law), :mod:`~sskt.dem.engine.simulate` and :mod:`~sskt.dem.engine.simulate_shear` (velocity-Verlet
kernels), :mod:`~sskt.dem.engine.engine` and :mod:`~sskt.dem.engine.engine_shear` (the engines
around the kernels), :mod:`~sskt.dem.engine.quantity` and :mod:`~sskt.dem.engine.quantity_shear`
(measurements), :mod:`~sskt.dem.engine.state` (the saved state).
"""
