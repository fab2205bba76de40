"""The theory layer: contact mechanics of a material, g0(φ), the closures, the kinetic models and
the scales derived from them. It imports nothing from the flow solvers, the DEM or the reproduction.

Modules: :mod:`~sskt.theory.material` (LSD contact mechanics of one material),
:mod:`~sskt.theory.rdf` (radial distribution functions g0(φ) and their registry),
:mod:`~sskt.theory.closures` (one function per closure), :mod:`~sskt.theory.models` (the model
classes and the ``model(name, material)`` registry), :mod:`~sskt.theory.scales` (t_c/t_f, the
temperature or stiffness that gives it, the Haff rate and the reduced units T*, p*, τ*, k*).
"""
