"""Detection-track affinities: geometry (3D DIoU, S_ge), appearance (memory-bank cosine, S_ap), fused.

Geometry: ``S_ge[i, j] = DIoU(det_i, pred_j)`` (``perception.geometry.boxes``), computed only for pairs
inside the BEV gate (others are -1, never matched).

Appearance: detection i has a feature per camera view c (``F[i, c]``, unit length) with a validity flag;
track j has a memory bank of its last K valid features ``B[j, k]``. For the pair the C x K cosine matrix
``F[i] B[j]^T``, the top-k per valid view, averaged over k and views::

    S_ap[i, j] = mean_{c valid} mean(top_k_k cos(F[i, c], B[j, k]))

falling back to ``S_ge[i, j]`` where the bank holds fewer than k features or the detection has no valid
view. Fused: ``S = alpha * S_ge + (1 - alpha) * S_ap``.
"""

from __future__ import annotations

import numpy as np

from perception.geometry.boxes import _bev_intersection_pairs  # the shared exact quad intersection
from perception.tracking import kernels

__all__ = ["geometry_affinity", "appearance_affinity", "fuse", "bev_distance", "diou_pairs"]

_CORNER_SIGNS = np.array([[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]])  # footprint corners / (l, w)


def _footprints(b: np.ndarray) -> np.ndarray:
    """Footprint corners (K, 4, 2) of boxes (K, 7)."""
    c, s = np.cos(b[:, 6:7]), np.sin(b[:, 6:7])
    lx = _CORNER_SIGNS[None, :, 0] * b[:, 3:4]
    ly = _CORNER_SIGNS[None, :, 1] * b[:, 4:5]
    return np.stack([b[:, 0:1] + c * lx - s * ly, b[:, 1:2] + s * lx + c * ly], axis=2)


def diou_pairs(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The paper's 3D DIoU affinity G of paired boxes a[k], b[k] (K, 7), (K,) in [0, 1].

    Equal to ``perception.geometry.boxes.diou3d_pairs`` (the tests check it to 1e-12), about twice as fast:
    the squared farthest-corner distance of the two boxes is the farthest footprint-corner distance (4 x 4
    pairs) plus the farthest height difference, because a box's 8 corners are its footprint at two heights.

    Args:
        a, b: (K, 7) boxes (cx, cy, cz, l, w, h, yaw).

    Returns:
        (K,) float64.
    """
    a = np.asarray(a, dtype=np.float64).reshape(-1, 7)
    b = np.asarray(b, dtype=np.float64).reshape(-1, 7)
    k = len(a)
    if k == 0:
        return np.zeros(0)
    if kernels.HAVE_NUMBA:  # the same maths compiled (perception.tracking.kernels)
        return kernels.diou_pairs(a, b)
    f = _footprints(np.concatenate([a, b]))
    fa, fb = f[:k], f[k:]
    d = fa[:, :, None, :] - fb[:, None, :, :]  # (K, 4, 4, 2)
    rho_bev = np.max((d * d).sum(axis=3).reshape(k, 16), axis=1)
    za0, za1 = a[:, 2] - a[:, 5] / 2, a[:, 2] + a[:, 5] / 2
    zb0, zb1 = b[:, 2] - b[:, 5] / 2, b[:, 2] + b[:, 5] / 2
    # the farthest pair of heights is top of one against bottom of the other
    rho_d = rho_bev + np.maximum(za1 - zb0, zb1 - za0) ** 2
    dc = a[:, :3] - b[:, :3]
    rho_c = (dc * dc).sum(axis=1)
    pen = rho_c / np.where(rho_d > 0, rho_d, np.inf)  # rho_d = 0 only for two empty boxes at one point: 0
    # 3D IoU as perception.geometry.boxes.iou3d_pairs, reusing the footprints: height overlap x footprint
    # intersection, only where the heights overlap and the circumscribed circles touch
    zo = np.minimum(za1, zb1) - np.maximum(za0, zb0)
    reach = 0.5 * (np.hypot(a[:, 3], a[:, 4]) + np.hypot(b[:, 3], b[:, 4]))
    cand = np.nonzero((zo > 0) & (np.hypot(dc[:, 0], dc[:, 1]) < reach))[0]
    iou = np.zeros(k)
    if len(cand):
        inter = _bev_intersection_pairs(fa[cand], fb[cand]) * zo[cand]
        ac, bc = a[cand], b[cand]
        union = ac[:, 3] * ac[:, 4] * ac[:, 5] + bc[:, 3] * bc[:, 4] * bc[:, 5] - inter
        iou[cand] = inter / np.where(union > 0, union, np.inf)
    return np.minimum(np.maximum(0.5 * (iou - pen + 1.0), 0.0), 1.0)  # (np.clip's overhead is 5x this)


def bev_distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """BEV centre distances of boxes/points a (N, >=2) and b (M, >=2), (N, M) metres."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    d = a[:, None, :2] - b[None, :, :2]
    return np.sqrt(np.einsum("nmk,nmk->nm", d, d))


def geometry_affinity(det_boxes: np.ndarray, trk_boxes: np.ndarray, gate_m: np.ndarray | float) -> np.ndarray:
    """DIoU affinity S_ge (N, M) of detections vs predicted track boxes; -1 outside the gate.

    Args:
        det_boxes: (N, 7) detection boxes.
        trk_boxes: (M, 7) predicted track boxes.
        gate_m: scalar or (M,) per-track gate radius on the BEV centre distance.

    Returns:
        (N, M) float64, DIoU in [0, 1] inside the gate, -1 outside.
    """
    n, m = len(det_boxes), len(trk_boxes)
    if n and m and kernels.HAVE_NUMBA:  # the same maths compiled (perception.tracking.kernels)
        gate = np.broadcast_to(np.asarray(gate_m, dtype=np.float64), (m,))
        return kernels.diou_gated(np.asarray(det_boxes, dtype=np.float64).reshape(n, 7),
                                  np.asarray(trk_boxes, dtype=np.float64).reshape(m, 7), gate)
    out = np.full((n, m), -1.0)
    if n == 0 or m == 0:
        return out
    dist = bev_distance(det_boxes, trk_boxes)
    ii, jj = np.nonzero(dist <= np.broadcast_to(np.asarray(gate_m, dtype=np.float64), (m,))[None, :])
    if len(ii):
        out[ii, jj] = diou_pairs(det_boxes[ii], trk_boxes[jj])
    return out


def appearance_affinity(features: np.ndarray, valid: np.ndarray, banks: np.ndarray, bank_valid: np.ndarray,
                        top_k: int, fallback: np.ndarray, pairs: np.ndarray | None = None,
                        floor: float = -1.0) -> np.ndarray:
    """Memory-bank appearance affinity S_ap (N, M): the averaged top-k cosine c mapped linearly from
    [floor, 1] to [0, 1] (``floor = -1``: ``(c + 1) / 2``; a higher floor stretches the narrow range that
    colour features of people on one court occupy).

    Args:
        features: (N, C, D) unit-length detection features per view.
        valid: (N, C) bool, the view sees the detection unhidden.
        banks: (M, K, D) unit-length bank features of the tracks.
        bank_valid: (M, K) bool, which bank slots hold a (recent enough) feature.
        top_k: k of the top-k average.
        fallback: (N, M) values used where appearance is undefined (the DIoU values).
        pairs: optional (N, M) bool, compute only these pairs (e.g. inside the gate); others keep the fallback.
        floor: the cosine that maps to 0.

    Returns:
        (N, M) float64.
    """
    n, c, d = features.shape
    m, k, _ = banks.shape
    out = np.array(fallback, dtype=np.float64, copy=True)
    if n == 0 or m == 0 or k == 0:
        return out
    kk = min(top_k, k)
    nv = valid.sum(axis=1)  # (N,)
    ok = (nv[:, None] > 0) & (bank_valid.sum(axis=1)[None, :] >= kk)
    if pairs is not None:
        ok &= pairs
    ii, jj = np.nonzero(ok)
    if len(ii) == 0:
        return out
    # per pair the C x K cosine matrix (a batched matmul: 5x faster than einsum's own loops here)
    cos = features[ii].astype(np.float32, copy=False) @ banks[jj].astype(np.float32, copy=False).transpose(0, 2, 1)
    if kernels.HAVE_NUMBA:  # the same top-k means compiled (perception.tracking.kernels)
        out[ii, jj] = kernels.topk_affinity(cos, bank_valid[jj], valid[ii], kk, floor)
        return out
    cos = np.where(bank_valid[jj][:, None, :], cos, -np.inf)
    top = -np.partition(-cos, kk - 1, axis=2)[..., :kk] if kk < k else cos
    per_view = top.sum(axis=2, dtype=np.float64) / kk  # (P, C), the mean (as np.mean computes it)
    per_view = np.where(valid[ii], per_view, 0.0)
    s_ap = (per_view.sum(axis=1) / nv[ii] - floor) / (1.0 - floor)
    out[ii, jj] = np.minimum(np.maximum(s_ap, 0.0), 1.0)
    return out


def fuse(s_ge: np.ndarray, s_ap: np.ndarray, alpha: float, mode: str) -> np.ndarray:
    """The association score for a Table-1 mode ("3d", "2d", "2d+3d"); gated pairs (S_ge < 0) stay -1."""
    if mode == "3d":
        s = s_ge.copy()
    elif mode == "2d":
        s = s_ap.copy()
    else:
        s = alpha * s_ge + (1.0 - alpha) * s_ap
    s[s_ge < 0] = -1.0
    return s
