"""Sphinx configuration of the sskt documentation site.

Build it with ``sphinx-build -W -b html docs site`` (``make docs``); the tests build it with
warnings as errors, so a broken reference fails ``make test``.
"""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))

import sskt  # noqa: E402
import sskt.cli  # noqa: E402

# the commands join the group when `sskt` starts (sskt.cli.main); the command-line page needs them all
sskt.cli._register()

project = "sskt"
author = "sskt developers"
release = sskt.__version__
version = release
copyright = "sskt developers, MIT licence"

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx_click",
    "sskt_docs",
]

source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
# curly quotes and ellipses, but "--" stays two hyphens: option names in docstrings and --help texts
smartquotes_action = "qe"
root_doc = "index"
exclude_patterns = ["_build", "README.md"]

myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 3

# numpydoc-style docstrings with the units in the type field ("phi : float [-]")
napoleon_google_docstring = False
napoleon_numpy_docstring = True
napoleon_use_rtype = False
napoleon_use_ivar = False

autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_default_options = {"members": True, "show-inheritance": True}

# every :func:/:class:/:mod: reference in a docstring must resolve
nitpicky = True
# Type fields of numpydoc docstrings carry units and words ("float or array [m^2/s^2]"): only
# class names (capitalised, or dotted sskt names) are checked there.
nitpick_ignore_regex = [
    (r"py:class", r"(?!sskt\.)[^A-Z].*|.*[^\w.].*"),
    (r"py:class", r"(ArrayLike|NDArray|Path|Callable|Any|Literal|Iterable|Iterator|Sequence|Mapping|BaseModel|Figure|Axes)"),
    (r"py:class", r"(numpy|np|pathlib|typing|collections\.abc|click|pydantic|concurrent|matplotlib)\..*"),
    (r"py:class", r"[A-Z]"),  # array shapes in type fields: "(N, 3) array"
    (r"py:.*", r"(numpy|np|scipy|matplotlib|tomllib|json|os)\..*"),
]

html_theme = "furo"
html_title = f"sskt {release}"
html_static_path: list[str] = []
