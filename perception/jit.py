"""numba's ``njit`` for the compiled kernels (``perception.sim.kernels``, ``perception.tracking.kernels``).

``jit(f)`` compiles ``f`` (cached in ``__pycache__``, no GIL) when numba is installed and the environment
variable ``COURTSIDE_NO_NUMBA`` is not set; otherwise it returns ``f`` unchanged and ``HAVE_NUMBA`` is false,
so the callers take their numpy paths. ``inline_jit`` is ``jit`` inlined into its compiled callers (for a per-ray helper whose call would cost
more than its work); ``fast_jit`` lets float operations be reordered and contracted
(fastmath) to vectorise; ``parallel_jit`` / ``fast_parallel_jit`` run ``prange`` loops on numba's threads (as
many as the command line set, per calling thread). Without numba they are all the identity and ``prange`` is
``range``.
"""

from __future__ import annotations

import os

__all__ = ["HAVE_NUMBA", "jit", "inline_jit", "fast_jit", "parallel_jit", "fast_parallel_jit", "prange"]

try:  # pragma: no cover - exercised by whichever path is installed
    if os.environ.get("COURTSIDE_NO_NUMBA"):
        raise ImportError("COURTSIDE_NO_NUMBA is set")
    import numba

    HAVE_NUMBA = True
    jit = numba.njit(cache=True, nogil=True)
    inline_jit = numba.njit(cache=True, nogil=True, inline="always")
    fast_jit = numba.njit(cache=True, nogil=True, fastmath=True)
    parallel_jit = numba.njit(cache=True, nogil=True, parallel=True)
    fast_parallel_jit = numba.njit(cache=True, nogil=True, fastmath=True, parallel=True)
    prange = numba.prange
except ImportError:  # pragma: no cover
    HAVE_NUMBA = False

    def jit(f):
        return f

    inline_jit = fast_jit = parallel_jit = fast_parallel_jit = jit
    prange = range
