"""Keep Numba's on-disk kernel cache consistent with the engine's source.

Numba (``@njit(cache=True)``) invalidates a cached kernel only when the file that *defines* it
changes, not when a function it inlines from another module does (e.g. ``contact.lsd_normal``
inside the kernels of ``engine/simulate.py``): after an edit or an upgrade such a kernel would
silently run the old contact law. On import of :mod:`sskt.dem` we hash every kernel module of the
package (each source file that defines an ``@njit`` function, in all its subpackages: the kernels,
what they inline and the module constants they freeze) and, when the hash differs from the one
recorded beside the cache, delete the cached kernels in every ``__pycache__`` below the package so
that they are recompiled from the current source. Edits to the Python around the kernels (the
engine class, the runners, the CLI) leave the cache alone.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

_STAMP = "sskt-dem-source.sha256"


def source_digest(package_dir: Path | None = None, *, kernels_only: bool = False) -> str:
    """SHA-256 over the source files of the DEM package (paths and contents): the engine's version.

    ``kernels_only``: only the files that define a compiled kernel (``@njit``), which is what the
    on-disk cache depends on.
    """
    pkg = Path(package_dir or Path(__file__).parent)
    digest = hashlib.sha256()
    for src in sorted(pkg.rglob("*.py")):
        text = src.read_bytes()
        if kernels_only and b"@njit" not in text:
            continue
        digest.update(src.relative_to(pkg).as_posix().encode())
        digest.update(text)
    return digest.hexdigest()


def refresh(package_dir: Path | None = None) -> bool:
    """Drop cached kernels in every ``__pycache__`` below ``package_dir`` if a kernel module changed.

    The stamp (the kernel modules' :func:`source_digest` the cache was built from) lives in
    ``package_dir/__pycache__``. Returns True if any cached kernel was dropped.
    """
    pkg = Path(package_dir or Path(__file__).parent)
    cache = pkg / "__pycache__"
    current = source_digest(pkg, kernels_only=True)
    stamp = cache / _STAMP
    try:
        if stamp.read_text().strip() == current:
            return False
    except OSError:
        pass
    dropped = False
    try:
        for sub in sorted(pkg.rglob("__pycache__")):
            for f in list(sub.glob("*.nbi")) + list(sub.glob("*.nbc")):
                f.unlink(missing_ok=True)
                dropped = True
        cache.mkdir(exist_ok=True)
        stamp.write_text(current + "\n")
    except OSError:  # a read-only install: Numba then caches elsewhere or not at all
        pass
    return dropped
