"""The runner's one interface to the engine: build it from a case and a state, advance, measure,
save and restore what a checkpoint needs.

:class:`Stepper` is all the runner (:mod:`sskt.dem.run.runner`) knows of the engine. The choice of
engine for a case (boundary and contact law) is made here and
nowhere else.
"""

from __future__ import annotations

import numpy as np

from ..engine.contact import ContactParams
from ..engine.engine import Engine
from ..engine.friction import FrictionParams
from ..engine.state import State


def extended(case) -> bool:
    """A sheared or frictional case (more series columns, spins, the shear summary)."""
    return case.flow.kind == "shear" or case.material.mu > 0


def contact_laws(case) -> tuple[ContactParams, FrictionParams | None]:
    """The normal contact law of ``case`` and its tangential one (None when ``[material] mu`` = 0)."""
    mat = case.material_obj()
    params = ContactParams.from_material(mat, case.contact.clip_attractive)
    friction = (FrictionParams.from_material(mat, case.contact.kt_over_kn, case.contact.etat_over_etan)
                if mat.mu > 0 else None)
    return params, friction


class Stepper:
    """The engine of a case, seen through what a run needs.

    Parameters
    ----------
    case : Case
    state : State
        The initial state, or a checkpoint's (which continues bit for bit).
    log : callable
        Receives the engine's one-line messages.
    t0 : float, optional
        The time [s] of step 0 (default from the state; a resumed run gives its run's, see
        :class:`sskt.dem.engine.engine.Engine`).
    """

    def __init__(self, case, state: State, log, t0: float | None = None):
        mat = case.material_obj()
        params, friction = contact_laws(case)
        skin = case.neighbor.skin * mat.d
        self.extended = extended(case)
        self.shear_rate = float(case.flow.shear_rate) if case.flow.kind == "shear" else 0.0
        self.d, self.rho = mat.d, mat.rho
        if self.extended:
            self.engine = Engine(state, params, case.dt, skin, case.run.dt_per_contact, log=log,
                                 shear_rate=self.shear_rate, friction=friction, t0=t0)
        else:
            self.engine = Engine(state, params, case.dt, skin, case.run.dt_per_contact, log=log, t0=t0)

    # ------------------------------------------------------------------ stepping
    @property
    def n(self) -> int:
        """Number of particles."""
        return self.engine.n

    @property
    def step(self) -> int:
        return self.engine.step

    @property
    def t(self) -> float:
        """Simulated time [s]."""
        return self.engine.t

    @property
    def offset(self) -> float:
        """Lees–Edwards image offset δ [m] (0 without shear)."""
        return self.engine.offset if self.extended else 0.0

    @property
    def box(self) -> np.ndarray:
        """Box edges [m]."""
        return self.engine.box

    def advance(self, n_steps: int) -> None:
        self.engine.advance(n_steps)

    # ------------------------------------------------------------------ measuring
    def measure(self) -> dict:
        """Instantaneous series values at the current step (SI; reduced ones under shear)."""
        if self.extended:
            return self.engine.measure(self.d, self.rho)
        return self.engine.measure()

    def take_events(self) -> np.ndarray:
        """Contact events since the last call [begun, ended, ended binary, Σ duration, Σ binary duration] (steps)."""
        return self.engine.take_events()

    def take_dissipation(self) -> np.ndarray:
        """Energy dissipated since the last call [J]: normal dashpot, tangential dashpot, sliding."""
        return self.engine.take_dissipation()

    def velocity_profile(self, nbins: int) -> np.ndarray:
        """[count, Σ v_x] in ``nbins`` slabs of y."""
        return self.engine.velocity_profile(nbins)

    @property
    def net_crossings(self) -> int:
        """Net crossings of y = L_y (up minus down) since the start."""
        return self.engine.net_crossings

    def duration_histogram(self) -> tuple[np.ndarray, np.ndarray]:
        return self.engine.duration_histogram()

    def facts(self) -> dict:
        """Counts for the summary and the log: list builds and prunes, overflows, list capacity, skin, mean
        diameter."""
        e = self.engine
        return {"list_builds": e.n_rebuilds, "list_prunes": e.n_prunes, "overflows": e.n_overflows,
                "capacity": e.capacity, "skin": e.skin, "d_mean": 2.0 * float(np.mean(e.radius))}

    # ------------------------------------------------------------------ checkpoints
    def settle(self) -> None:
        """Rebuild the neighbour list now, so that the state alone reproduces what follows."""
        self.engine.rebuild()

    def state(self) -> State:
        """The current state, with everything needed to resume."""
        return self.engine.to_state()

    def save(self) -> dict[str, np.ndarray]:
        """What a checkpoint keeps besides the state (accumulators and counters)."""
        e = self.engine
        out = {"dur_hist": e.duration_histogram()[0], "n_rebuilds": np.int64(e.n_rebuilds),
               "n_overflows": np.int64(e.n_overflows), "prune": e.prune.copy()}
        if self.extended:
            out["cross"] = e.cross_chunk.copy()
        return out

    def restore(self, saved: dict) -> None:
        """Put back what :meth:`save` kept (the engine was built from the checkpoint's state)."""
        e = self.engine
        e.dur_hist[0] += saved["dur_hist"]
        e.n_rebuilds = int(saved["n_rebuilds"])
        e.n_overflows = int(saved["n_overflows"])
        if "prune" in saved and saved["prune"].shape == e.prune.shape:  # the pruning goes on as it would have
            e.prune[:] = saved["prune"]
            e.select_entries(float(e.prune[1]))
        if self.extended and saved["cross"].shape == e.cross_chunk.shape:
            e.cross_chunk[:] = saved["cross"]


__all__ = ["Stepper", "extended"]
