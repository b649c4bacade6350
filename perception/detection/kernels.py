"""Compiled inner loops of the geometric detector (numba), the same maths as the numpy code they replace.

- ``transform_points``: node-frame points to the court frame (``p R^T + t``, extra columns kept).

Without numba (or with ``COURTSIDE_NO_NUMBA=1``) ``HAVE_NUMBA`` is false and the callers use numpy; a test
checks that both agree. (numpy's ``@`` on a few hundred thousand points calls multi-threaded BLAS, which on a
loaded CPU costs tens of times the arithmetic.)
"""

from __future__ import annotations

import numpy as np

from perception.jit import HAVE_NUMBA
from perception.jit import jit as _jit

__all__ = ["HAVE_NUMBA", "transform_points", "to_court"]


@_jit
def transform_points(pts, rot, trans, out):
    """``out[:, :3] = pts[:, :3] @ rot.T + trans``, ``out[:, 3:] = pts[:, 3:]`` (float32, in place)."""
    n, c = pts.shape
    for i in range(n):
        x, y, z = pts[i, 0], pts[i, 1], pts[i, 2]
        for k in range(3):
            out[i, k] = rot[k, 0] * x + rot[k, 1] * y + rot[k, 2] * z + trans[k]
        for k in range(3, c):
            out[i, k] = pts[i, k]


def to_court(pts: np.ndarray, rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    """(N, C >= 3) float32 node-frame points in the court frame (sensor -> court ``rotation``, ``translation``)."""
    pts = np.ascontiguousarray(pts, dtype=np.float32)
    rot = np.ascontiguousarray(rotation, dtype=np.float32)
    trans = np.ascontiguousarray(translation, dtype=np.float32)
    if not HAVE_NUMBA:
        out = pts.copy()
        out[:, :3] = pts[:, :3] @ rot.T + trans
        return out
    out = np.empty_like(pts)
    transform_points(pts, rot, trans, out)
    return out


def warm_up() -> None:
    """Compile ``transform_points`` now (a fresh install compiles it on first use, seconds of stall)."""
    if HAVE_NUMBA:
        to_court(np.zeros((1, 4), np.float32), np.eye(3), np.zeros(3))
