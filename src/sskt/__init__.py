"""sskt: soft-sphere kinetic theory of granular flow (Duan & Feng) and the models it is judged against.

Layers (see ARCHITECTURE.md): closures (``sskt.theory.material``, ``sskt.theory.rdf``, ``sskt.theory.closures``,
``sskt.theory.models``) → flow solvers (``sskt.flows``) → DEM engine (``sskt.dem``) → reproduction of the
paper (``sskt.reproduce``) → CLI (``sskt.cli``). SI units at every public interface.
"""

from ._validate import ParameterError
from .theory.material import Material

__version__ = "0.1.0"

__all__ = ["Material", "ParameterError", "__version__"]

try:  # the closure layer
    from .theory import rdf
    from .theory.models import SSKT, BerziJenkins, ClassicalKT, model, MODELS

    __all__ += ["rdf", "SSKT", "BerziJenkins", "ClassicalKT", "model", "MODELS"]
except ImportError as _exc:  # pragma: no cover - only while the layer is being built
    if not (getattr(_exc, "name", None) or "sskt").startswith("sskt"):
        raise
