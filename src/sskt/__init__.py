"""sskt: soft-sphere kinetic theory of granular flow (Duan & Feng) and the models it is judged against.

Layers (see ARCHITECTURE.md): closures (``sskt.theory.material``, ``sskt.theory.rdf``, ``sskt.theory.closures``,
``sskt.theory.models``) → flow solvers (``sskt.flows``) → DEM engine (``sskt.dem``) → reproduction of the
paper (``sskt.reproduce``) → CLI (``sskt.cli``). SI units at every public interface.

The names below are imported on first use, so that ``import sskt`` (and the ``sskt`` command's
entry point, :mod:`sskt._entry`) loads nothing heavy before it can handle Ctrl-C.
"""

from __future__ import annotations

import importlib

#: The version of the installed package.
__version__ = "0.1.0"

# public name -> (module, attribute in it; None: the module itself)
_LAZY: dict[str, tuple[str, str | None]] = {
    "ParameterError": ("sskt._validate", "ParameterError"),
    "rdf": ("sskt.theory.rdf", None),
    "Material": ("sskt.theory.material", "Material"),
    "MODELS": ("sskt.theory.models", "MODELS"),
    "SSKT": ("sskt.theory.models", "SSKT"),
    "BerziJenkins": ("sskt.theory.models", "BerziJenkins"),
    "ClassicalKT": ("sskt.theory.models", "ClassicalKT"),
    "model": ("sskt.theory.models", "model"),
}

__all__ = ["MODELS", "BerziJenkins", "ClassicalKT", "Material", "ParameterError", "SSKT", "__version__", "model", "rdf"]


def __getattr__(name: str):
    try:
        modname, attr = _LAZY[name]
    except KeyError:
        raise AttributeError(f"module 'sskt' has no attribute {name!r}") from None
    module = importlib.import_module(modname)
    value = module if attr is None else getattr(module, attr)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
