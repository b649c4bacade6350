"""``np.cov`` and ``np.percentile`` for the detector's small per-person arrays, without their wrappers' cost.

The box fit (`perception.detection.geometric`) calls both a few times per person, tens of times a frame, on
arrays of a few hundred points, where the wrappers' argument handling costs more than the arithmetic. These
do the same floating-point operations in the same order (numpy 2's ``cov`` with ``rowvar`` and ``ddof`` 1;
``percentile``'s default ``linear`` method on a 1-D array of finite values), so their results are the same
to the bit: `tests/perception/detection/test_quick_stats.py` compares them to numpy's.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["cov_rows", "percentiles"]


def cov_rows(m: np.ndarray) -> np.ndarray:
    """``np.cov(m)`` of a (D, n) array of D variables with n >= 2 observations each (as float64)."""
    x = np.array(m, ndmin=2, dtype=np.float64)  # a copy in ``m``'s memory order, as ``np.cov`` makes
    x -= x.mean(axis=1)[:, None]
    c = np.dot(x, x.T)
    c *= np.true_divide(1, x.shape[1] - 1)
    return c.squeeze()


def percentiles(u: np.ndarray, q: tuple[float, ...]) -> list[float]:
    """``np.percentile(u, q)`` of a 1-D array of finite values (``q`` in percent), as a list of floats."""
    n = int(u.size)
    if n == 0:
        raise ValueError("percentiles of an empty array")
    fracs = np.true_divide(np.asarray(q, np.float64), 100)
    virtual = [float(v) for v in (n - 1) * fracs]
    below = [-1 if v >= n - 1 else math.floor(v) for v in virtual]
    kth = sorted({0, n - 1} | {b for b in below if b >= 0} | {b + 1 for b in below if b >= 0})
    part = np.partition(u, kth)
    out = []
    for v, b in zip(virtual, below, strict=True):
        lo = float(part[b])
        hi = float(part[b + 1]) if b >= 0 else lo
        t = v - b  # numpy's gamma: the index's fraction (1.0 at the last element)
        diff = hi - lo
        out.append(hi - diff * (1 - t) if t >= 0.5 else lo + diff * t)
    return out
