"""The DEM engine: boundary, neighbour list, contact laws, compiled kernels and measurements.

:mod:`~sskt.dem.engine.space` (periodic box), :mod:`~sskt.dem.engine.lees_edwards` (sliding-brick
geometry), :mod:`~sskt.dem.engine.partition` (cell and Verlet lists, contact history),
:mod:`~sskt.dem.engine.contact` (the LSD normal law), :mod:`~sskt.dem.engine.friction` (tangential
law), :mod:`~sskt.dem.engine.simulate` (the velocity-Verlet kernels, compiled once per boundary ×
contact-law combination), :mod:`~sskt.dem.engine.engine` (the engine around them),
:mod:`~sskt.dem.engine.quantity` (measurements), :mod:`~sskt.dem.engine.state` (the saved state).
"""
