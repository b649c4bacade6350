"""Compiled inner loops of the tracker step (numba): the same maths as the numpy code in
``perception.tracking.affinity`` and ``perception.geometry.boxes``, one call instead of dozens of tiny
numpy operations (a step holds a few dozen box pairs, where numpy's per-call overhead is the whole cost).

- ``diou_pairs``: the paper's 3D DIoU of paired boxes (``affinity.diou_pairs``);
- ``diou_gated``: the (N, M) DIoU matrix inside a per-track BEV gate, -1 outside
  (``affinity.geometry_affinity``);
- ``kalman_update``: the Joseph-form Kalman update of many tracks measured at their box centres
  (``kalman.KalmanModel.update``; equal to its numpy products up to rounding);
- ``topk_affinity``: the memory-bank score of detection-track pairs from their view x bank-slot cosines
  (``affinity.appearance_affinity`` after its matrix product, which stays numpy's).

The footprint intersection is the one of ``perception.geometry.boxes._bev_intersection_pairs`` (Green's
theorem over the edges of each quad clipped to the other, Cyrus-Beck), written per pair. Without numba, or
with ``COURTSIDE_NO_NUMBA=1``, ``HAVE_NUMBA`` is false and the callers use their numpy paths; the tests check
that both agree. Compiled code is cached in ``__pycache__``.
"""

from __future__ import annotations

import math

import numpy as np

from perception.jit import HAVE_NUMBA
from perception.jit import jit as _jit

__all__ = ["HAVE_NUMBA", "diou_pairs", "diou_gated", "topk_affinity", "kalman_update", "warm_up"]

_SX = (-0.5, 0.5, 0.5, -0.5)  # footprint corner signs along l, counter-clockwise
_SY = (-0.5, -0.5, 0.5, 0.5)  # ... along w


@_jit
def _footprints(b, out):
    """Footprint corners (K, 4, 2) of boxes (K, 7) into ``out``."""
    for k in range(b.shape[0]):
        c, s = math.cos(b[k, 6]), math.sin(b[k, 6])
        for i in range(4):
            lx = _SX[i] * b[k, 3]
            ly = _SY[i] * b[k, 4]
            out[k, i, 0] = b[k, 0] + c * lx - s * ly
            out[k, i, 1] = b[k, 1] + s * lx + c * ly


@_jit
def _clipped_edges(p, q, cx, cy, first):
    """Sum over the edges of quad p (4, 2) of the cross product of the part inside quad q (both ccw,
    relative to (cx, cy)); ``first``: a collinear edge pair running the same way counts on this side."""
    s = 0.0
    for i in range(4):
        i1 = (i + 1) % 4
        px, py = p[i, 0] - cx, p[i, 1] - cy
        dx = (p[i1, 0] - cx) - px
        dy = (p[i1, 1] - cy) - py
        t0, t1 = 0.0, 1.0
        ok = True
        for j in range(4):
            j1 = (j + 1) % 4
            qx, qy = q[j, 0] - cx, q[j, 1] - cy
            ex = (q[j1, 0] - cx) - qx
            ey = (q[j1, 1] - cy) - qy
            n = ex * (py - qy) - ey * (px - qx)
            m = ex * dy - ey * dx
            if m != 0.0:
                t = -n / m
                if m > 0.0:
                    if t > t0:
                        t0 = t
                elif t < t1:
                    t1 = t
            elif not (n > 0.0 or (n == 0.0 and first and dx * ex + dy * ey > 0.0)):
                ok = False
        if ok and t1 > t0:
            x0, y0 = px + t0 * dx, py + t0 * dy
            x1, y1 = px + t1 * dx, py + t1 * dy
            s += x0 * y1 - x1 * y0
    return s


@_jit
def _quad_intersection(pa, pb):
    """Intersection area of two convex ccw quads (4, 2)."""
    cx = 0.25 * (pa[0, 0] + pa[2, 0] + pb[0, 0] + pb[2, 0])
    cy = 0.25 * (pa[0, 1] + pa[2, 1] + pb[0, 1] + pb[2, 1])
    s = _clipped_edges(pa, pb, cx, cy, True) + _clipped_edges(pb, pa, cx, cy, False)
    return max(0.5 * s, 0.0)


@_jit
def _diou(a, b, fa, fb):
    """DIoU G of boxes a, b (7,) with footprints fa, fb (4, 2), in [0, 1]."""
    rho_bev = 0.0
    for i in range(4):
        for j in range(4):
            dx, dy = fa[i, 0] - fb[j, 0], fa[i, 1] - fb[j, 1]
            d = dx * dx + dy * dy
            if d > rho_bev:
                rho_bev = d
    za0, za1 = a[2] - a[5] / 2, a[2] + a[5] / 2
    zb0, zb1 = b[2] - b[5] / 2, b[2] + b[5] / 2
    rho_d = rho_bev + max(za1 - zb0, zb1 - za0) ** 2
    dcx, dcy, dcz = a[0] - b[0], a[1] - b[1], a[2] - b[2]
    rho_c = dcx * dcx + dcy * dcy + dcz * dcz
    pen = rho_c / rho_d if rho_d > 0 else 0.0
    zo = min(za1, zb1) - max(za0, zb0)
    reach = 0.5 * (math.hypot(a[3], a[4]) + math.hypot(b[3], b[4]))
    iou = 0.0
    if zo > 0 and math.hypot(dcx, dcy) < reach:
        inter = _quad_intersection(fa, fb) * zo
        union = a[3] * a[4] * a[5] + b[3] * b[4] * b[5] - inter
        if union > 0:
            iou = inter / union
    return min(max(0.5 * (iou - pen + 1.0), 0.0), 1.0)


@_jit
def _diou_pairs(a, b, out):
    k = a.shape[0]
    fa = np.empty((k, 4, 2))
    fb = np.empty((k, 4, 2))
    _footprints(a, fa)
    _footprints(b, fb)
    for i in range(k):
        out[i] = _diou(a[i], b[i], fa[i], fb[i])


@_jit
def _diou_gated(a, b, gate, out):
    n, m = a.shape[0], b.shape[0]
    fa = np.empty((n, 4, 2))
    fb = np.empty((m, 4, 2))
    _footprints(a, fa)
    _footprints(b, fb)
    for i in range(n):
        for j in range(m):
            dx, dy = a[i, 0] - b[j, 0], a[i, 1] - b[j, 1]
            if math.sqrt(dx * dx + dy * dy) <= gate[j]:
                out[i, j] = _diou(a[i], b[j], fa[i], fb[j])
            else:
                out[i, j] = -1.0


def diou_pairs(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """DIoU G (K,) of paired float64 boxes a[k], b[k] (K, 7)."""
    out = np.empty(len(a))
    _diou_pairs(np.ascontiguousarray(a, dtype=np.float64), np.ascontiguousarray(b, dtype=np.float64), out)
    return out


def diou_gated(a: np.ndarray, b: np.ndarray, gate: np.ndarray) -> np.ndarray:
    """DIoU (N, M) of boxes a (N, 7) vs b (M, 7) where the BEV centre distance is at most ``gate`` (M,) of
    the column, -1 elsewhere."""
    out = np.empty((len(a), len(b)))
    _diou_gated(np.ascontiguousarray(a, dtype=np.float64), np.ascontiguousarray(b, dtype=np.float64),
                np.ascontiguousarray(gate, dtype=np.float64), out)
    return out


@_jit
def _topk_affinity(cos, bank_valid, valid, kk, floor, out):
    p_n, c_n, k_n = cos.shape
    top = np.empty(kk)
    for p in range(p_n):
        total = 0.0
        views = 0
        for c in range(c_n):
            if not valid[p, c]:
                continue
            views += 1
            # the kk largest cosines of valid slots, largest first (a selection: kk is small)
            got = 0
            for k in range(k_n):
                if not bank_valid[p, k]:
                    continue
                v = np.float64(cos[p, c, k])
                if got < kk:
                    got += 1
                    i = got - 1
                elif v > top[kk - 1]:
                    i = kk - 1
                else:
                    continue
                while i > 0 and top[i - 1] < v:
                    top[i] = top[i - 1]
                    i -= 1
                top[i] = v
            acc = 0.0
            for i in range(got):
                acc += top[i]
            total += (acc if got == kk else -np.inf) / kk
        s = (total / views - floor) / (1.0 - floor)
        out[p] = min(max(s, 0.0), 1.0)


def topk_affinity(cos: np.ndarray, bank_valid: np.ndarray, valid: np.ndarray, kk: int, floor: float) -> np.ndarray:
    """Per pair (P,) the mean over valid views of the mean of the ``kk`` largest cosines over valid bank
    slots, mapped linearly from [floor, 1] to [0, 1] and clipped; ``cos`` (P, C, K) float32, ``bank_valid``
    (P, K), ``valid`` (P, C) bool, every pair with at least one valid view."""
    out = np.empty(len(cos))
    _topk_affinity(np.ascontiguousarray(cos), np.ascontiguousarray(bank_valid), np.ascontiguousarray(valid),
                   int(kk), float(floor), out)
    return out


@_jit
def _inverse3(S, Si):
    """Si = S^-1 of a 3 x 3 matrix (the innovation covariance) by cofactors."""
    c00 = S[1, 1] * S[2, 2] - S[1, 2] * S[2, 1]
    c01 = S[1, 2] * S[2, 0] - S[1, 0] * S[2, 2]
    c02 = S[1, 0] * S[2, 1] - S[1, 1] * S[2, 0]
    det = S[0, 0] * c00 + S[0, 1] * c01 + S[0, 2] * c02
    Si[0, 0], Si[1, 0], Si[2, 0] = c00 / det, c01 / det, c02 / det
    Si[0, 1] = (S[0, 2] * S[2, 1] - S[0, 1] * S[2, 2]) / det
    Si[1, 1] = (S[0, 0] * S[2, 2] - S[0, 2] * S[2, 0]) / det
    Si[2, 1] = (S[0, 1] * S[2, 0] - S[0, 0] * S[2, 1]) / det
    Si[0, 2] = (S[0, 1] * S[1, 2] - S[0, 2] * S[1, 1]) / det
    Si[1, 2] = (S[0, 2] * S[1, 0] - S[0, 0] * S[1, 2]) / det
    Si[2, 2] = (S[0, 0] * S[1, 1] - S[0, 1] * S[1, 0]) / det


@_jit
def _joseph(A, P, K, R, T, P_out):
    """P_out = A P A^T + K R K^T (the Joseph form; ``T`` is scratch space for A P)."""
    n = P.shape[0]
    for i in range(n):  # T = A P
        for j in range(n):
            acc = 0.0
            for q in range(n):
                acc += A[i, q] * P[q, j]
            T[i, j] = acc
    for i in range(n):  # P = T A^T + K R K^T
        for j in range(n):
            acc = 0.0
            for q in range(n):
                acc += T[i, q] * A[j, q]
            kr = 0.0
            for a in range(3):
                for b in range(3):
                    kr += K[i, a] * R[a, b] * K[j, b]
            P_out[i, j] = acc + kr


@_jit
def _kalman_update(x, P, z, R, x_out, P_out):
    m, n = x.shape
    S = np.empty((3, 3))
    Si = np.empty((3, 3))
    K = np.empty((n, 3))
    A = np.empty((n, n))  # I - K H
    T = np.empty((n, n))
    for t in range(m):
        for i in range(3):
            for j in range(3):
                S[i, j] = P[t, i, j] + R[i, j]
        _inverse3(S, Si)
        for i in range(n):  # K = P H^T S^-1 (H = [I 0]: the first three columns of P)
            for j in range(3):
                acc = 0.0
                for q in range(3):
                    acc += P[t, i, q] * Si[q, j]
                K[i, j] = acc
        y0, y1, y2 = z[t, 0] - x[t, 0], z[t, 1] - x[t, 1], z[t, 2] - x[t, 2]
        for i in range(n):
            x_out[t, i] = x[t, i] + (K[i, 0] * y0 + K[i, 1] * y1 + K[i, 2] * y2)
            for j in range(n):
                A[i, j] = (1.0 if i == j else 0.0) - (K[i, j] if j < 3 else 0.0)
        _joseph(A, P[t], K, R, T, P_out[t])


def kalman_update(x: np.ndarray, P: np.ndarray, z: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Joseph-form update of states (M, n) and covariances (M, n, n) with measured centres z (M, 3) and
    measurement noise R (3, 3), for the measurement matrix H = [I 0]."""
    x = np.ascontiguousarray(x, dtype=np.float64)
    P = np.ascontiguousarray(P, dtype=np.float64)
    x_out, P_out = np.empty_like(x), np.empty_like(P)
    _kalman_update(x, P, np.ascontiguousarray(z, dtype=np.float64), np.ascontiguousarray(R, dtype=np.float64),
                   x_out, P_out)
    return x_out, P_out


def warm_up() -> None:
    """Compile every kernel now, on stand-in inputs of the real types (a fresh install compiles them on
    first use: seconds of stall on a live stream's first frames)."""
    if not HAVE_NUMBA:
        return
    box = np.zeros((1, 7))
    box[0, 3:6] = 1.0
    diou_pairs(box, box)
    diou_gated(box, box, np.ones(1))
    diou_gated(box, box, np.broadcast_to(np.ones(1), (1,)))  # the affinity's gate: read-only, its own variant
    topk_affinity(np.ones((1, 1, 1), np.float32), np.ones((1, 1), bool), np.ones((1, 1), bool), 1, 0.0)
    kalman_update(np.zeros((1, 6)), np.eye(6)[None].copy(), np.zeros((1, 3)), np.eye(3))
