"""Keep Numba's on-disk kernel cache consistent with the engine's source.

Numba (``@njit(cache=True)``) invalidates a cached kernel only when the file that *defines* it
changes, not when a function it inlines from another module does (e.g. ``contact.lsd_normal``
inside the kernels of ``engine/simulate.py``): after an edit or an upgrade such a kernel would
silently run the old contact law. On import of :mod:`sskt.dem` we hash every source file of the
package (all its subpackages) and, when the hash differs from the one recorded beside the cache,
delete the cached kernels in every ``__pycache__`` below the package so that they are recompiled
from the current source.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

_STAMP = "sskt-dem-source.sha256"


def source_digest(package_dir: Path | None = None) -> str:
    """SHA-256 over every source file of the DEM package (paths and contents): the engine's version."""
    pkg = Path(package_dir or Path(__file__).parent)
    digest = hashlib.sha256()
    for src in sorted(pkg.rglob("*.py")):
        digest.update(src.relative_to(pkg).as_posix().encode())
        digest.update(src.read_bytes())
    return digest.hexdigest()


def refresh(package_dir: Path | None = None) -> bool:
    """Drop cached kernels in every ``__pycache__`` below ``package_dir`` if the sources changed.

    The stamp (the :func:`source_digest` the cache was built from) lives in
    ``package_dir/__pycache__``. Returns True if any cached kernel was dropped.
    """
    pkg = Path(package_dir or Path(__file__).parent)
    cache = pkg / "__pycache__"
    current = source_digest(pkg)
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
