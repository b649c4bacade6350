"""numba's ``njit`` for the compiled kernels (``perception.sim.kernels``, ``perception.tracking.kernels``).

``jit(f)`` compiles ``f`` (cached in ``__pycache__``, no GIL) when numba is installed and the environment
variable ``COURTSIDE_NO_NUMBA`` is not set; otherwise it returns ``f`` unchanged and ``HAVE_NUMBA`` is false,
so the callers take their numpy paths.
"""

from __future__ import annotations

import os

__all__ = ["HAVE_NUMBA", "jit"]

try:  # pragma: no cover - exercised by whichever path is installed
    if os.environ.get("COURTSIDE_NO_NUMBA"):
        raise ImportError("COURTSIDE_NO_NUMBA is set")
    import numba

    HAVE_NUMBA = True
    jit = numba.njit(cache=True, nogil=True)
except ImportError:  # pragma: no cover
    HAVE_NUMBA = False

    def jit(f):
        return f
