"""The fast network's inference with its big per-voxel passes compiled (numba): ``PoseModel.predict``'s path.

``PlaneNet``'s 3D logits are ``V_j = A_j(x, y) + B_j(x, z) + C_j(y, z) + g H_j(x, y, z)`` (the heat-map skip),
and ``soft_argmax`` reads them once scaled by beta. In torch that is about a dozen passes over a
(B, 15, R, R, R) volume, each allocating one (the broadcast sum, the skip, the scaling, the maximum, the
shift, the exponential, the entropy's product, the marginals). Here:

1. ``max_planes``: the xy, xz, yz max-projections of the input volumes in one pass (each voxel read once);
2. ``shifted_logits``: per joint, ``d = max(beta V - max(beta V), -87)`` in two passes over one joint's
   volume (it stays in the cache), written once;
3. ``torch.exp`` of ``d`` (vectorised);
4. ``moments``: per joint the sum of ``e``, of ``e d`` and the three marginals in one pass (float64 sums).

The joint is the marginals' expectation and the entropy ``H = log s - sum(e d) / s``, as ``soft_argmax``
computes them (its clamp at -87 included); the result agrees with the torch path to float rounding (tested).
Without numba the caller keeps the torch path.
"""

from __future__ import annotations

import numpy as np
import torch

from perception.jit import HAVE_NUMBA, prange
from perception.jit import fast_parallel_jit as _fast  # parallel loops over (player, channel)

__all__ = ["HAVE_NUMBA", "max_planes", "plane_soft_argmax"]


@_fast
def _max_planes(vol, xy, xz, yz, lo, hx, hy):
    """xy (B, C, X, Y), xz (B, C, X, Z), yz (B, C, Y, Z) maxima of vol (B, C, X, Y, Z), in place, read over the
    columns x in [lo, hx), y in [lo, hy) only: the planes are 0 outside them (exact when vol is 0 there and >= 0
    inside, as the heatmaps of inner columns are; lo = 0, hx = X, hy = Y: the whole volume). One pass: each
    voxel is read once and goes into all three maxima (a maximum does not depend on the order it is taken in)."""
    B, C, X, Y, Z = vol.shape
    for bc in prange(B * C):
        b, c = bc // C, bc % C
        if lo > 0 or hx < X or hy < Y:
            xy[b, c] = 0.0
            xz[b, c] = 0.0
            yz[b, c] = 0.0
        for y in range(lo, hy):
            for z in range(Z):
                yz[b, c, y, z] = vol[b, c, lo, y, z]
        for x in range(lo, hx):
            for z in range(Z):
                xz[b, c, x, z] = vol[b, c, x, lo, z]
            for y in range(lo, hy):
                m = vol[b, c, x, y, 0]
                for z in range(Z):
                    w = vol[b, c, x, y, z]
                    m = max(m, w)
                    yz[b, c, y, z] = max(yz[b, c, y, z], w)
                    xz[b, c, x, z] = max(xz[b, c, x, z], w)
                xy[b, c, x, y] = m


def max_planes(vol: torch.Tensor, columns: int = 0) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """The max-projections of a (B, C, X, Y, Z) float32 volume on the xy, xz and yz planes (``amax`` over
    z, y and x), exactly (``columns``: read only the inner C x C columns, as `backprojection.inner_columns`
    keeps them, for a volume that is 0 outside them and >= 0 inside: the heatmaps of ``pose.cube_columns``)."""
    from perception.pose.backprojection import inner_columns

    B, C, X, Y, Z = vol.shape
    xy, xz, yz = torch.empty((B, C, X, Y)), torch.empty((B, C, X, Z)), torch.empty((B, C, Y, Z))
    n = inner_columns(X, columns) if X == Y else X
    lo = (X - n) // 2
    if vol.numel():
        _max_planes(vol.contiguous().numpy(), xy.numpy(), xz.numpy(), yz.numpy(), lo, lo + n, lo + n if n < X else Y)
    return xy, xz, yz


@_fast
def _shifted_logits(a, b, c, heat, gain, beta, has_heat, out, top):
    """``out[b, j] = max(beta V - top, -87)`` with ``V = (A + B) + C + gain H`` and ``top[b, j]`` its maximum."""
    n_b, n_j, X, Y = a.shape
    Z = b.shape[3]
    lo = np.float32(-87.0)
    for pj in prange(n_b * n_j):
        p, j = pj // n_j, pj % n_j
        o = out[p, j]
        m = -np.inf
        for x in range(X):
            for y in range(Y):
                axy = a[p, j, x, y]
                bx, cy, oxy = b[p, j, x], c[p, j, y], o[x, y]
                for z in range(Z):
                    v = axy + bx[z] + cy[z]
                    if has_heat:
                        v += gain * heat[p, j, x, y, z]
                    v *= beta
                    oxy[z] = v
                    m = max(m, v)
        top[p, j] = m
        for x in range(X):
            for y in range(Y):
                oxy = o[x, y]
                for z in range(Z):
                    oxy[z] = max(oxy[z] - m, lo)


@_fast
def _moments(e, d, sums, mx, my, mz):
    """Per (player, joint): sums[.., 0] = sum e, sums[.., 1] = sum e d, and the x, y, z marginals of e."""
    n_b, n_j, X, Y, Z = e.shape
    for pj in prange(n_b * n_j):
        p, j = pj // n_j, pj % n_j
        s = 0.0
        sd = 0.0
        for x in range(X):
            sx = 0.0
            for y in range(Y):
                ev, dv = e[p, j, x, y], d[p, j, x, y]
                sy = 0.0
                for z in range(Z):
                    sy += ev[z]
                    sd += ev[z] * dv[z]
                    mz[p, j, z] += ev[z]
                my[p, j, y] += sy
                sx += sy
            mx[p, j, x] = sx
            s += sx
        sums[p, j, 0] = s
        sums[p, j, 1] = sd


def plane_soft_argmax(a: torch.Tensor, b: torch.Tensor, c: torch.Tensor, heat: torch.Tensor | None,
                      gain: float, cube_m: float, beta: float) -> tuple[torch.Tensor, torch.Tensor]:
    """``soft_argmax(beta, A + B + C + gain H)`` of the plane maps a (B, J, X, Y), b (B, J, X, Z),
    c (B, J, Y, Z) and the heatmaps (B, J, X, Y, Z) or None: joints (B, J, 3) relative to the cube centre
    and entropies (B, J), float32."""
    n_b, n_j, R = a.shape[0], a.shape[1], a.shape[2]
    has_heat = heat is not None
    h = heat.contiguous().numpy() if has_heat else np.zeros((1, 1, 1, 1, 1), np.float32)
    d = torch.empty((n_b, n_j, R, R, R))
    top = np.zeros((n_b, n_j), np.float32)
    _shifted_logits(a.contiguous().numpy(), b.contiguous().numpy(), c.contiguous().numpy(), h, np.float32(gain),
                    np.float32(beta), has_heat, d.numpy(), top)
    e = torch.exp(d)
    sums = np.zeros((n_b, n_j, 2))
    marg = np.zeros((3, n_b, n_j, R))
    _moments(e.numpy(), d.numpy(), sums, marg[0], marg[1], marg[2])
    axis = torch.linspace(-cube_m / 2, cube_m / 2, R, dtype=torch.float32).double().numpy()
    s = sums[..., 0]
    joints = (marg @ axis) / s[None]  # (3, B, J)
    entropy = np.log(s) - sums[..., 1] / s
    return (torch.from_numpy(np.ascontiguousarray(joints.transpose(1, 2, 0), np.float32)),
            torch.from_numpy(entropy.astype(np.float32)))
