"""Compiled back-projection of 2D-pose heatmaps (numba), the maths of ``backprojection.backproject_heatmaps``.

``backproject`` projects every voxel of a (player, view) pair into the view (pinhole + k1, k2, p1, p2, k3),
counts the views it lands inside, and adds the bilinearly sampled heatmap of each joint. The heatmaps are
Gaussian, so each is the outer product of a row factor ``gy`` and a column factor ``gx``
(`backprojection.heatmap_factors`); bilinear sampling of an outer product with zero padding is the product of
the 1D linear samples of the two factors, so no S x S heatmap is rendered and the 15 joints share one
projection and one set of weights per voxel.

Without numba (or with ``COURTSIDE_NO_NUMBA=1``) ``HAVE_NUMBA`` is false and the caller uses its torch path;
a test checks that both agree.
"""

from __future__ import annotations

import math

import numpy as np

from perception.jit import HAVE_NUMBA
from perception.jit import jit as _jit

if HAVE_NUMBA:  # the accumulation loop may reorder float operations (fastmath) to vectorise
    import numba

    _fast = numba.njit(cache=True, nogil=True, fastmath=True)
else:  # pragma: no cover
    def _fast(f):
        return f

__all__ = ["HAVE_NUMBA", "backproject"]


@_jit
def _project_pair(rg, off, K, dist, size, b, v, win, s1, col, frac_x, row, frac_y, ok):
    """Crop pixel of every voxel of one (player, view) pair: column / row index (+1 for the padding),
    fractions, and whether it lands inside the image (``ok``); returns the number inside."""
    k1, k2, p1, p2, k3 = dist[v, 0], dist[v, 1], dist[v, 2], dist[v, 3], dist[v, 4]
    fx, sk, cx, fy, cy = K[v, 0, 0], K[v, 0, 1], K[v, 0, 2], K[v, 1, 1], K[v, 1, 2]
    w, h = size[v, 0], size[v, 1]
    ox, oy, oz = off[b, v, 0], off[b, v, 1], off[b, v, 2]
    x0, y0 = win[0], win[1]
    sx = s1 / (win[2] - win[0])
    sy = s1 / (win[3] - win[1])
    inside = 0
    for n in range(rg.shape[2]):
        ok[n] = False
        col[n] = 0
        row[n] = 0
        frac_x[n] = 0.0
        frac_y[n] = 0.0
        z = rg[2, v, n] + oz
        if z <= 1e-3:
            continue
        x = (rg[0, v, n] + ox) / z
        y = (rg[1, v, n] + oy) / z
        r2 = x * x + y * y
        radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
        xd = x * radial + p1 * 2.0 * x * y + p2 * (r2 + 2.0 * x * x)
        yd = y * radial + p1 * (r2 + 2.0 * y * y) + p2 * 2.0 * x * y
        u = xd * fx + sk * yd + cx
        vv = yd * fy + cy
        if u < 0.0 or vv < 0.0 or u >= w or vv >= h:
            continue
        ok[n] = True
        inside += 1
        # crop pixel, clipped to [-1, S]: both taps are then padding (0) or inside the padded factor
        px = min(max((u - x0) * sx, -1.0), s1 + 1.0)
        py = min(max((vv - y0) * sy, -1.0), s1 + 1.0)
        i0 = int(math.floor(px))
        j0 = int(math.floor(py))
        col[n] = i0 + 1
        row[n] = j0 + 1
        frac_x[n] = px - i0
        frac_y[n] = py - j0
    return inside


@_jit
def backproject(rg, off, K, dist, size, pair_b, pair_v, seen, win, gx, gy, vol, count):
    """Accumulate heatmap samples into ``vol`` (B, J, N) and inside counts into ``count`` (B, N), in place.

    Args:
        rg: (3, V, N) float32 rotated voxel offsets (``CameraTensors.rotated_grid``).
        off: (B, V, 3) float32 the cube centre in each camera frame.
        K, dist, size: (V, 3, 3), (V, 5), (V, 2) float32 intrinsics, distortion, image width / height.
        pair_b, pair_v: (M,) int64 the player and view of each pair to project.
        seen: (M,) bool whether the pair's view detected any joint (else it only counts).
        win: (M, 4) float32 crop windows x0, y0, x1, y1.
        gx, gy: (M, J, S + 3) float32 column / row heatmap factors padded with one zero before and two
            after (pixel i of the crop, at ``x0 + i (x1 - x0) / (S - 1)``, is entry i + 1).
        vol: (B, J, N) float32 sums, zeroed by the caller.
        count: (B, N) float32 inside counts, zeroed by the caller.
    """
    n_vox = rg.shape[2]
    n_j = gx.shape[1]
    s1 = float(gx.shape[2] - 4)
    col = np.zeros(n_vox, np.int32)
    row = np.zeros(n_vox, np.int32)
    frac_x = np.zeros(n_vox, np.float32)
    frac_y = np.zeros(n_vox, np.float32)
    ok = np.zeros(n_vox, np.bool_)
    for m in range(pair_b.shape[0]):
        b, v = pair_b[m], pair_v[m]
        if _project_pair(rg, off, K, dist, size, b, v, win[m], s1, col, frac_x, row, frac_y, ok) == 0:
            continue
        for n in range(n_vox):
            if ok[n]:
                count[b, n] += 1.0
        if not seen[m]:
            continue
        for j in range(n_j):
            fxj = gx[m, j]
            fyj = gy[m, j]
            if fxj.max() == 0.0:  # a joint this view did not detect
                continue
            _accumulate(vol[b, j], fxj, fyj, col, frac_x, row, frac_y)


@_fast
def _accumulate(out, fx, fy, col, frac_x, row, frac_y):
    """``out[n] += lerp(fx, col[n] + frac_x[n]) * lerp(fy, row[n] + frac_y[n])`` (outside voxels index the
    zero padding; a product below 1e-30 adds 0, as the torch path's heatmaps have no value below it), written
    without branches on the data so that it vectorises."""
    for n in range(out.shape[0]):
        i = col[n]
        r = row[n]
        x0 = fx[i]
        y0 = fy[r]
        v = (x0 + frac_x[n] * (fx[i + 1] - x0)) * (y0 + frac_y[n] * (fy[r + 1] - y0))
        out[n] += v if v >= 1e-30 else 0.0  # no float32 denormals downstream (they slow the CPU ~10x)
