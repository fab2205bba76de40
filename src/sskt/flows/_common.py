"""Helpers shared by the flow solvers: model resolution and input checks."""

from __future__ import annotations

import numpy as np

from .. import _validate as v
from ..theory.material import Material
from ..theory.models import KineticModel
from ..theory.models import model as make_model


def resolve_model(model, material: Material | None, default_rdf: str, **model_kwargs) -> KineticModel:
    """A model object as given, or a registered model built from its name and a material.

    ``model_kwargs`` (``rdf``, ``rdf_params``, ``J``, ...) are only accepted with a name; an
    object already carries its closures.
    """
    if isinstance(model, KineticModel):
        if material is not None or model_kwargs:
            raise v.ParameterError("give material/model options only with a model name, not with a model object")
        return model
    if not isinstance(model, str):
        raise v.ParameterError(f"model must be a registered name or a KineticModel, got {type(model).__name__}")
    if material is None:
        raise v.ParameterError(f"model {model!r} given by name needs material=Material(...)")
    model_kwargs.setdefault("rdf", default_rdf)
    return make_model(model, material, **model_kwargs)


def scalar_phi(model: KineticModel, phi) -> float:
    """A scalar φ [-], checked against the model's g0 range (raises ParameterError)."""
    arr = v._as_float_array("phi", phi)
    if arr.ndim != 0:
        raise v.ParameterError("phi must be a single number here")
    model.g0(float(arr))  # validates the range
    return float(arr)


def times(name: str, values) -> np.ndarray:
    """1-d, finite, non-negative, non-decreasing output times."""
    arr = np.atleast_1d(v.non_negative(name, values)).astype(np.float64)
    if arr.ndim != 1 or arr.size == 0:
        raise v.ParameterError(f"{name} must be a non-empty 1-d sequence of times")
    if np.any(np.diff(arr) < 0.0):
        raise v.ParameterError(f"{name} must be non-decreasing")
    return arr
