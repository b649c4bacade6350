"""Compiled multi-view consistency of the 2D joints (numba), the maths of ``pose2d_consistency``'s numpy path.

``consensus`` takes one checked joint at a time: it builds each seeing view's weighted DLT normal matrix
once, solves every pair of seeing views, reprojects the pair's point into the seeing views only (a view
that did not see the joint can be no inlier), keeps the pair with the most agreeing views (then the least
mean error, then the first pair), refits on its agreeing views and returns each view's error of the joint
and of its left / right partner's label against that consensus.

Each DLT point is the least eigenvector of a 4 x 4 normal matrix M, found by inverse iteration: the first
step from (0, 0, 0, 1) is the inhomogeneous solve (the 3 x 3 normal equations with the fourth coordinate
fixed at 1), and each further step multiplies the error by about lambda_0 / lambda_1 (the least over the
second-least eigenvalue, tiny for two views that see a point from different directions), so two or three
steps reach the eigenvector ``numpy.linalg.eigh`` returns to rounding. The solves use one Cholesky
factorisation of M + s I (s = 1e-12 trace M keeps it definite; a shift by a multiple of the identity does
not move the eigenvectors). No fastmath: the same operations in the same order as the numpy path wherever
the order decides a comparison.

Without numba (or with ``COURTSIDE_NO_NUMBA=1``) ``HAVE_NUMBA`` is false and the caller uses its numpy path;
a test checks that both agree.
"""

from __future__ import annotations

import numpy as np

from perception.jit import HAVE_NUMBA, jit

__all__ = ["HAVE_NUMBA", "consensus", "undistort_views"]

_ITERS = 8  # inverse-iteration steps at most (two or three in practice; then Jacobi rotations)


@jit
def undistort_views(pose2d: np.ndarray, K: np.ndarray, dist: np.ndarray, iterations: int) -> np.ndarray:
    """(P, V, J, 2) undistorted normalised coordinates of the seen joints of pose2d (P, V, J, 3) (zeros where
    the confidence is 0), by the fixed-point iteration of `perception.geometry.camera.Camera.undistort_normalized`
    with each view's K (V, 3, 3) and k1, k2, p1, p2, k3 (V, 5) (the same values: it stops early only where
    a step no longer changes the point)."""
    P, V, J = pose2d.shape[0], pose2d.shape[1], pose2d.shape[2]
    out = np.zeros((P, V, J, 2))
    for v in range(V):
        k1, k2, p1, p2, k3 = dist[v, 0], dist[v, 1], dist[v, 2], dist[v, 3], dist[v, 4]
        for p in range(P):
            for j in range(J):
                if not pose2d[p, v, j, 2] > 0:
                    continue
                yd = (pose2d[p, v, j, 1] - K[v, 1, 2]) / K[v, 1, 1]
                xd = (pose2d[p, v, j, 0] - K[v, 0, 2] - K[v, 0, 1] * yd) / K[v, 0, 0]
                x, y = xd, yd
                for _ in range(iterations):
                    r2 = x * x + y * y
                    radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
                    dx = 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
                    dy = p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
                    xn, yn = (xd - dx) / radial, (yd - dy) / radial
                    if xn == x and yn == y:  # a fixed point: the remaining steps would not move it
                        break
                    x, y = xn, yn
                out[p, v, j, 0], out[p, v, j, 1] = x, y
    return out


@jit
def _add_normal(M: np.ndarray, x: float, y: float, ww: float, Pv: np.ndarray) -> None:
    """M += ww (r1 r1^T + r2 r2^T), r1 = x p3 - p1, r2 = y p3 - p2 of the view's [R | T] Pv (3, 4)."""
    for i in range(4):
        r1i, r2i = x * Pv[2, i] - Pv[0, i], y * Pv[2, i] - Pv[1, i]
        for k in range(4):
            M[i, k] += ww * (r1i * (x * Pv[2, k] - Pv[0, k]) + r2i * (y * Pv[2, k] - Pv[1, k]))


@jit
def _cholesky(M: np.ndarray, L: np.ndarray) -> bool:
    """L[:4] (lower) with L L^T = M + s I, s = 1e-12 trace M, its diagonal stored as the reciprocals;
    False when that is not definite."""
    s = 1e-12 * (M[0, 0] + M[1, 1] + M[2, 2] + M[3, 3])
    for i in range(4):
        for k in range(i + 1):
            acc = M[i, k] + (s if i == k else 0.0)
            for m in range(k):
                acc -= L[i, m] * L[k, m]
            if i == k:
                if not acc > 0.0:
                    return False
                L[i, i] = 1.0 / np.sqrt(acc)
            else:
                L[i, k] = acc * L[k, k]
    return True


@jit
def _jacobi_least(M: np.ndarray, work: np.ndarray) -> None:
    """work[4] = the unit eigenvector of the symmetric 4 x 4 M's least eigenvalue (cyclic Jacobi rotations;
    for the rare matrices whose two least eigenvalues are too close for inverse iteration)."""
    A = M.copy()
    E = np.eye(4)
    for _ in range(50):
        off = 0.0
        for p in range(3):
            for q in range(p + 1, 4):
                off += A[p, q] * A[p, q]
        if off <= 1e-300 or off <= 1e-32 * (A[0, 0] ** 2 + A[1, 1] ** 2 + A[2, 2] ** 2 + A[3, 3] ** 2):
            break
        for p in range(3):
            for q in range(p + 1, 4):
                if A[p, q] == 0.0:
                    continue
                theta = (A[q, q] - A[p, p]) / (2.0 * A[p, q])
                t = (1.0 if theta >= 0 else -1.0) / (abs(theta) + np.sqrt(theta * theta + 1.0))
                c = 1.0 / np.sqrt(t * t + 1.0)
                s = t * c
                for k in range(4):  # A <- A G, then G^T A; E <- E G
                    akp, akq = A[k, p], A[k, q]
                    A[k, p], A[k, q] = c * akp - s * akq, s * akp + c * akq
                for k in range(4):
                    apk, aqk = A[p, k], A[q, k]
                    A[p, k], A[q, k] = c * apk - s * aqk, s * apk + c * aqk
                for k in range(4):
                    ekp, ekq = E[k, p], E[k, q]
                    E[k, p], E[k, q] = c * ekp - s * ekq, s * ekp + c * ekq
    j = 0
    for k in range(1, 4):
        if A[k, k] < A[j, j]:
            j = k
    for k in range(4):
        work[4, k] = E[k, j]


@jit
def _inverse_steps(work: np.ndarray) -> bool:
    """Inverse iteration with the Cholesky factor in work[:4] from work[4] = (0, 0, 0, 1) (work[5] the
    scratch); True when a step moved the unit vector by less than 1e-14 within ``_ITERS`` steps."""
    for i in range(4):
        work[4, i] = 0.0
    work[4, 3] = 1.0
    for _ in range(_ITERS):
        for i in range(4):  # L z' = y, then L^T z = z'
            acc = work[4, i]
            for m in range(i):
                acc -= work[i, m] * work[5, m]
            work[5, i] = acc * work[i, i]
        for i in range(3, -1, -1):
            acc = work[5, i]
            for m in range(i + 1, 4):
                acc -= work[m, i] * work[5, m]
            work[5, i] = acc * work[i, i]
        norm = np.sqrt(work[5, 0] ** 2 + work[5, 1] ** 2 + work[5, 2] ** 2 + work[5, 3] ** 2)
        dot = work[5, 0] * work[4, 0] + work[5, 1] * work[4, 1] + work[5, 2] * work[4, 2] + work[5, 3] * work[4, 3]
        scale = (1.0 if dot >= 0.0 else -1.0) / norm
        change = 0.0
        for i in range(4):
            zi = work[5, i] * scale
            change = max(change, abs(zi - work[4, i]))
            work[4, i] = zi
        if change < 1e-14:
            return True
    return False


@jit
def least_vector(M: np.ndarray, X: np.ndarray, work: np.ndarray) -> None:
    """X (3,) = the point of the least eigenvector of the 4 x 4 normal matrix M (inverse iteration, see the
    module docstring, or Jacobi rotations when it does not settle; the fourth coordinate floored at 1e-12
    as the numpy path); ``work`` (6, 4) scratch."""
    if not (_cholesky(M, work) and _inverse_steps(work)):
        _jacobi_least(M, work)
    w = work[4, 3] if abs(work[4, 3]) >= 1e-12 else 1e-12
    for i in range(3):
        X[i] = work[4, i] / w


@jit
def _view_error(X: np.ndarray, Pv: np.ndarray, x: float, y: float, dph: float) -> float:
    """The distance in person heights of X's projection in view Pv (3, 4) from (x, y) (inf: behind it)."""
    cx = Pv[0, 0] * X[0] + Pv[0, 1] * X[1] + Pv[0, 2] * X[2] + Pv[0, 3]
    cy = Pv[1, 0] * X[0] + Pv[1, 1] * X[1] + Pv[1, 2] * X[2] + Pv[1, 3]
    z = Pv[2, 0] * X[0] + Pv[2, 1] * X[1] + Pv[2, 2] * X[2] + Pv[2, 3]
    iz = 1.0 / (1e-6 if abs(z) < 1e-6 else z)
    dx, dy = cx * iz - x, cy * iz - y
    e = np.sqrt(dx * dx + dy * dy) * dph
    return e if (z > 0 and np.isfinite(e)) else np.inf


@jit
def _in_box(X: np.ndarray, box: np.ndarray, c: float, s: float, margin: float) -> bool:
    """Whether X lies in the box (7,) of yaw cosine c and sine s grown by ``margin`` (the top by 0.9 m
    more), as the numpy path."""
    d0, d1, d2 = X[0] - box[0], X[1] - box[1], X[2] - box[2]
    u = d0 * c + d1 * s
    v = -d0 * s + d1 * c
    hl, hw, hh = 0.5 * box[3], 0.5 * box[4], 0.5 * box[5]
    return (abs(u) <= hl + margin) and (abs(v) <= hw + margin) and (d2 >= -hh - margin) and (
        d2 <= hh + 0.9 + margin)


@jit
def _best_pair(xy: np.ndarray, dph: np.ndarray, P: np.ndarray, box: np.ndarray, Mv: np.ndarray,
               seen: np.ndarray, m: int, inlier: float, margin: float, best: np.ndarray) -> int:
    """The agreeing views (``best``, over ``seen[:m]``) of the pair of seen views with the most agreeing
    views, then the least mean error, then the first; returns their count."""
    M = np.empty((4, 4))
    X = np.empty(3)
    work = np.zeros((6, 4))
    inl = np.zeros(m, np.bool_)
    c, s = np.cos(box[6]), np.sin(box[6])
    bc, bm = 0, 0.0
    for ia in range(m):
        for ib in range(ia + 1, m):
            for i in range(4):
                for k in range(4):
                    M[i, k] = Mv[seen[ia], i, k] + Mv[seen[ib], i, k]
            count, total = 0, 0.0
            least_vector(M, X, work)
            if _in_box(X, box, c, s, margin):
                for k in range(m):
                    v = seen[k]
                    e = _view_error(X, P[v], xy[v, 0], xy[v, 1], dph[v])
                    inl[k] = e < inlier
                    if inl[k]:
                        count += 1
                        total += e
            mean = total / max(count, 1)
            if count > bc or (count == bc and mean < bm):
                bc, bm = count, mean
                best[:m] = inl[:m]
            inl[:] = False
    return bc


@jit
def consensus(xy: np.ndarray, w: np.ndarray, xy_sw: np.ndarray, w_sw: np.ndarray, P: np.ndarray,
              dph: np.ndarray, boxes: np.ndarray, inlier: float, margin: float
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The consensus of N joints seen at xy (N, V, 2) with confidences w (N, V) in views P (V, 3, 4)
    (``dph`` (N, V): each view's depth over the person height; ``boxes`` (N, 7) the players'): the
    agreeing views (N, V), each seeing view's error against the consensus (N, V; NaN where the view did
    not see the joint or fewer than two views agree), and the same of the partner's label, seen at
    ``xy_sw`` with ``w_sw``."""
    N, V = w.shape
    agree = np.zeros((N, V), np.bool_)
    err = np.full((N, V), np.nan)
    err_sw = np.full((N, V), np.nan)
    Mv = np.zeros((V, 4, 4))
    seen = np.empty(V, np.int64)
    best = np.zeros(V, np.bool_)
    M = np.empty((4, 4))
    X = np.empty(3)
    work = np.zeros((6, 4))
    for n in range(N):
        m = 0
        for v in range(V):
            if w[n, v] > 0:
                Mv[v] = 0.0
                _add_normal(Mv[v], xy[n, v, 0], xy[n, v, 1], w[n, v] * w[n, v], P[v])
                seen[m] = v
                m += 1
        best[:] = False
        if _best_pair(xy[n], dph[n], P, boxes[n], Mv, seen, m, inlier, margin, best) < 2:
            continue
        M[:, :] = 0.0
        for k in range(m):
            if best[k]:
                M += Mv[seen[k]]
                agree[n, seen[k]] = True
        least_vector(M, X, work)
        for v in range(V):
            if w[n, v] > 0:
                err[n, v] = _view_error(X, P[v], xy[n, v, 0], xy[n, v, 1], dph[n, v])
            if w_sw[n, v] > 0:
                err_sw[n, v] = _view_error(X, P[v], xy_sw[n, v, 0], xy_sw[n, v, 1], dph[n, v])
    return agree, err, err_sw
