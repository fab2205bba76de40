"""sskt: soft-sphere kinetic theory of granular flow (Duan & Feng) and the models it is judged against.

Layers (see ARCHITECTURE.md): closures (``sskt.theory.material``, ``sskt.theory.rdf``, ``sskt.theory.closures``,
``sskt.theory.models``) → flow solvers (``sskt.flows``) → DEM engine (``sskt.dem``) → reproduction of the
paper (``sskt.reproduce``) → CLI (``sskt.cli``). SI units at every public interface.
"""

from ._validate import ParameterError
from .theory import rdf
from .theory.material import Material
from .theory.models import MODELS, SSKT, BerziJenkins, ClassicalKT, model

__version__ = "0.1.0"

__all__ = ["MODELS", "BerziJenkins", "ClassicalKT", "Material", "ParameterError", "SSKT", "__version__", "model", "rdf"]
