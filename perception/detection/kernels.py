"""Compiled inner loops of the geometric detector (numba), the same maths as the numpy code they replace.

- ``transform_points``: node-frame points to the court frame (``p R^T + t``, extra columns kept);
- ``court_points_into``: the same for one node's cloud written into the merged cloud, counting the points
  with a NaN / inf coordinate on the way (one pass instead of a check, a transform and a concatenation);
- ``roi_heights``: every point's height above the floor plane and whether it is in the detector's region
  of interest (height band, court box, away from the posts), in float32 as numpy computes it.

The last two are parallel loops (numba's threads, as many as the command line set; the values do not
depend on how the points are split).

Without numba (or with ``COURTSIDE_NO_NUMBA=1``) ``HAVE_NUMBA`` is false and the callers use numpy; a test
checks that both agree. (numpy's ``@`` on a few hundred thousand points calls multi-threaded BLAS, which on a
loaded CPU costs tens of times the arithmetic.)
"""

from __future__ import annotations

import numpy as np

from perception.jit import HAVE_NUMBA, prange
from perception.jit import jit as _jit
from perception.jit import parallel_jit as _parallel  # no fastmath: numpy's float32 operations, in order

__all__ = ["HAVE_NUMBA", "transform_points", "to_court", "court_points_into", "roi_heights"]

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


@_parallel
def court_points_into(pts, rot, trans, transform, out, row0):
    """``out[row0 + i, :3]`` = point i of ``pts`` (N, C >= 3) in the court frame (``p R^T + t`` with
    ``transform``, else as it is), ``out[row0 + i, 3]`` its fourth column (0 when C is 3); returns how many
    points have a NaN or infinite coordinate."""
    n, c = pts.shape
    zero = np.float32(0.0)
    bad = 0
    for i in prange(n):
        x, y, z = pts[i, 0], pts[i, 1], pts[i, 2]
        bad += 0 if (np.isfinite(x) and np.isfinite(y) and np.isfinite(z)) else 1
        o = row0 + i
        if transform:
            for k in range(3):
                out[o, k] = rot[k, 0] * x + rot[k, 1] * y + rot[k, 2] * z + trans[k]
        else:
            out[o, 0], out[o, 1], out[o, 2] = x, y, z
        out[o, 3] = pts[i, 3] if c > 3 else zero
    return bad


@_parallel
def roi_heights(pts, a, b, c, lo, hi, use_court, lx, ly, posts, h, keep):
    """Per point of ``pts`` (N, >=3) float32: ``h = z - ((a x + b y) + c)`` and ``keep = lo < h < hi`` and,
    with ``use_court``, ``|x| <= lx``, ``|y| <= ly`` and outside every post (``posts`` (P, 3): x, y, squared
    clear radius); all scalars float32."""
    for i in prange(pts.shape[0]):
        x, y = pts[i, 0], pts[i, 1]
        hh = pts[i, 2] - ((a * x + b * y) + c)
        h[i] = hh
        k = (hh > lo) and (hh < hi)
        if use_court and k:
            k = (abs(x) <= lx) and (abs(y) <= ly)
            for p in range(posts.shape[0]):
                dx, dy = x - posts[p, 0], y - posts[p, 1]
                k = k and (dx * dx + dy * dy > posts[p, 2])
        keep[i] = k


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
    """Compile (or load from numba's cache) every kernel now, with the argument types the detector passes (a
    fresh install compiles them on first use: seconds of stall on a live stream's first frames)."""
    if not HAVE_NUMBA:
        return
    f32 = np.float32
    pts, eye, zero = np.zeros((1, 4), f32), np.eye(3, dtype=f32), np.zeros(3, f32)
    to_court(pts, np.eye(3), np.zeros(3))
    court_points_into(pts, eye, zero, True, np.empty((1, 4), f32), 0)  # cloud.py's merged cloud
    xyz = np.zeros((2, 4), f32)[:, :3]  # the detector's slice of the cloud: layout "A" (with one row it is "C")
    roi_heights(xyz, f32(0), f32(0), f32(0), f32(0), f32(1), True, f32(1), f32(1), np.zeros((0, 3), f32),
                np.empty(2, f32), np.empty(2, np.bool_))
