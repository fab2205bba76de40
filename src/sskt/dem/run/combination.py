"""The engine's boundary × contact-law combinations, by name (``summary.json``'s ``run.kernel``,
``sskt dem compile --only``)."""

from __future__ import annotations

#: The four boundary × contact-law combinations, by name: (sheared, frictional).
COMBINATIONS = {
    "periodic/frictionless": (False, False),
    "periodic/frictional": (False, True),
    "lees-edwards/frictionless": (True, False),
    "lees-edwards/frictional": (True, True),
}


def combination(case) -> str:
    """The name (a key of :data:`COMBINATIONS`) of the kernels a built-in run of ``case`` uses."""
    sheared = case.flow.kind == "shear"
    return ("lees-edwards" if sheared else "periodic") + "/" + ("frictional" if case.material.mu > 0 else
                                                                "frictionless")
