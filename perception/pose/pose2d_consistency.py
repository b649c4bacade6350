"""Multi-view consistency of the 2D joints before the network: a joint one view places where the other
views cannot have seen it is swapped with its left / right partner or loses confidence.

For every player and joint seen in at least three views, each pair of views is triangulated (DLT) and
reprojected into every view; the pair whose reprojections agree with the most confidence (within
``inlier`` person heights, the person height being the track box's at the view's depth) gives the
consensus, refitted on its agreeing views. A view's error e is its joint's distance from the consensus
reprojection, in person heights. A left / right joint pair of a view is swapped when the swapped labels
lie within the inlier distance of both consensus points, at least one of the labels as given does not,
and the sum of the pair's errors falls by at least half (a single-view estimator's limb swap; whole-body mirrors are undone before, `pose2d_flips`). Then
each joint's confidence is multiplied by

    g(e) = 1 for e <= inlier,  falling linearly to ``floor`` at e = ``drop``

so a confident gross error (MediaPipe on a small or occluded player) stops pulling the network's heatmaps.
A joint seen in fewer than three views, or whose views agree on nothing, is left as it is: two views
cannot tell which one is wrong.

With numba the consensus, the errors and the undistortion run compiled (`perception.pose.consistency_kernels`,
the same decisions and values to rounding); without it, in numpy here.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from itertools import combinations

import numpy as np

from perception.geometry.camera import Camera
from perception.pose.consistency_kernels import HAVE_NUMBA, consensus, undistort_views
from perception.skeleton import FLIP_PAIRS, NUM_JOINTS

__all__ = ["ConsistencyResult", "consistency_scale", "make_consistent", "disagreement_2d"]

_PARTNER = np.arange(NUM_JOINTS)
for _a, _b in FLIP_PAIRS:
    _PARTNER[_a], _PARTNER[_b] = _b, _a


@dataclass
class ConsistencyResult:
    """What ``make_consistent`` did to a batch of players' 2D poses."""

    pose2d: np.ndarray  # (P, V, 15, 3) the poses, pairs swapped and confidences scaled
    error: np.ndarray  # (P, V, 15) distance from the consensus, person heights (NaN: not checked)
    agree: np.ndarray  # (P, 15) views within the inlier distance of the consensus (0: not checked)
    swapped: int  # left / right pairs swapped, all views together
    lowered: int  # joints whose confidence was scaled down


def consistency_scale(error: np.ndarray, inlier: float, drop: float, floor: float) -> np.ndarray:
    """The confidence factor g(e) of errors (person heights): 1 up to ``inlier``, linearly down to
    ``floor`` at ``drop`` and beyond; NaN (not checked) -> 1."""
    e = np.nan_to_num(np.asarray(error, np.float64), nan=0.0)
    t = np.clip((e - inlier) / max(drop - inlier, 1e-9), 0.0, 1.0)
    return 1.0 - (1.0 - floor) * t


def _reproject(X: np.ndarray, P: np.ndarray, xy: np.ndarray, depth_per_h: np.ndarray) -> np.ndarray:
    """Errors (..., V) in person heights of points X (..., 3) against xy (..., V, 2) in views P (V, 3, 4);
    ``depth_per_h`` (..., V): each view's depth over the person height (normalised -> person heights)."""
    cam = np.einsum("vij,...j->...vi", P[:, :, :3], X) + P[:, :, 3]
    z = cam[..., 2]
    proj = cam[..., :2] / np.where(np.abs(z) < 1e-6, 1e-6, z)[..., None]
    err = np.linalg.norm(proj - xy, axis=-1) * depth_per_h
    return np.where((z > 0) & np.isfinite(err), err, np.inf)


_BOX_MARGIN = 0.5  # m a consensus point may lie outside its player's box


def _in_box(X: np.ndarray, boxes: np.ndarray, margin: float = _BOX_MARGIN) -> np.ndarray:
    """(N, K) whether points X (N, K, 3) lie in their boxes (N, 7) grown by ``margin`` (the top by the arm
    reach, 0.9 m more, as `perception.pose.plausibility.outside_box`)."""
    d = X - boxes[:, None, :3]
    c, s = np.cos(boxes[:, 6:7]), np.sin(boxes[:, 6:7])
    u = d[..., 0] * c + d[..., 1] * s
    v = -d[..., 0] * s + d[..., 1] * c
    hl, hw, hh = 0.5 * boxes[:, 3:4], 0.5 * boxes[:, 4:5], 0.5 * boxes[:, 5:6]
    return ((np.abs(u) <= hl + margin) & (np.abs(v) <= hw + margin) & (d[..., 2] >= -hh - margin)
            & (d[..., 2] <= hh + 0.9 + margin))


def _normal_rows(xy: np.ndarray, P: np.ndarray) -> np.ndarray:
    """(..., V, 4, 4) each view's DLT normal matrix r1 r1^T + r2 r2^T of points xy (..., V, 2) in views
    P (V, 3, 4) (r1 = x p3 - p1, r2 = y p3 - p2, as `perception.pose.triangulation.dlt`)."""
    r1 = xy[..., 0:1] * P[:, 2, :] - P[:, 0, :]
    r2 = xy[..., 1:2] * P[:, 2, :] - P[:, 1, :]
    return r1[..., :, None] * r1[..., None, :] + r2[..., :, None] * r2[..., None, :]


def _solve(M: np.ndarray) -> np.ndarray:
    """(..., 3) the points of weighted DLT normal matrices M (..., 4, 4) (the least eigenvector; the same
    solution as the SVD of the stacked rows, several times cheaper for many small systems)."""
    _, vec = np.linalg.eigh(M)
    X = vec[..., :, 0]
    w = X[..., 3:4]
    return X[..., :3] / np.where(np.abs(w) < 1e-12, 1e-12, w)


def _consensus(xy: np.ndarray, w: np.ndarray, P: np.ndarray, dph: np.ndarray, boxes: np.ndarray,
               inlier: float) -> tuple[np.ndarray, np.ndarray]:
    """Consensus points (N, 3) and their agreeing views (N, V) of N joints seen in views P (V, 3, 4)
    at xy (N, V, 2) with confidences w (N, V), each inside its player's box (N, 7) (RANSAC over view
    pairs: the most agreeing views, then the least mean error; confidences weigh only the refit, so a
    confident wrong view does not outvote two that agree)."""
    N, V = w.shape
    pairs = np.array(list(combinations(range(V), 2)))  # (K, 2)
    K = len(pairs)
    Mv = _normal_rows(xy, P) * (w * w)[..., None, None]  # (N, V, 4, 4)
    # only the pairs of views that both saw the joint are solved (a big rig sees each player in a few views)
    n_i, k_i = np.nonzero((w[:, pairs[:, 0]] > 0) & (w[:, pairs[:, 1]] > 0))
    Xs = _solve(Mv[n_i, pairs[k_i, 0]] + Mv[n_i, pairs[k_i, 1]])  # (m, 3)
    err = _reproject(Xs, P, xy[n_i], dph[n_i])  # (m, V)
    inl_m = (err < inlier) & (w[n_i] > 0) & _in_box(Xs[:, None], boxes[n_i])
    inl = np.zeros((N, K, V), bool)
    inl[n_i, k_i] = inl_m
    count = inl.sum(-1)
    mean = np.zeros((N, K))
    mean[n_i, k_i] = np.where(inl_m, err, 0.0).sum(-1) / np.maximum(inl_m.sum(-1), 1)
    best = np.lexsort((mean, -count), axis=-1)[:, 0] if N else np.zeros(0, int)
    agree = inl[np.arange(N), best]
    X = _solve((Mv * agree[..., None, None]).sum(1))
    return X, agree


def _normalised(pose2d: np.ndarray, cameras: Sequence[Camera], boxes: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Undistorted normalised coordinates (P, V, 15, 2) of the seen joints (zeros elsewhere), the views'
    [R | T] (V, 3, 4) and each view's depth over the person height at the box (P, V)."""
    P, V = pose2d.shape[:2]
    Pm = np.stack([c.extrinsic_matrix() for c in cameras])
    if HAVE_NUMBA:
        xy = undistort_views(np.ascontiguousarray(pose2d, np.float64), np.stack([c.K for c in cameras]),
                             np.stack([c.dist for c in cameras]), 20)
    else:
        xy = np.zeros((P, V, NUM_JOINTS, 2))
        for v in range(V):
            seen = pose2d[:, v, :, 2] > 0
            if seen.any():
                xy[:, v][seen] = cameras[v].undistort_normalized(pose2d[:, v][seen][:, :2])
    b = np.asarray(boxes, np.float64).reshape(P, 7)
    depth = np.einsum("vj,pj->pv", Pm[:, 2, :3], b[:, :3]) + Pm[None, :, 2, 3]
    return xy, Pm, np.maximum(depth, 0.1) / np.clip(b[:, 5:6], 1.2, 2.2)


def disagreement_2d(joints: np.ndarray, pose2d: np.ndarray, cameras: Sequence[Camera], boxes: np.ndarray,
                    cap: float = 0.5) -> np.ndarray:
    """(P, 15) how far each 3D joint (P, 15, 3) projects from the 2D joints (P, V, 15, 3) that saw it:
    the confidence-weighted mean over views of the distance in person heights, each capped at ``cap``
    (NaN: no view has the joint, or the joint is unplaced)."""
    pose2d = np.asarray(pose2d, np.float64)
    P = len(pose2d)
    if P == 0:
        return np.zeros((0, NUM_JOINTS))
    xy, Pm, dph = _normalised(pose2d, cameras, boxes)
    err = _reproject(np.asarray(joints, np.float64), Pm, xy.transpose(0, 2, 1, 3), dph[:, None, :])  # (P, 15, V)
    w = pose2d[..., 2].transpose(0, 2, 1)
    total = w.sum(-1)
    f = np.where(w > 0, np.minimum(err, cap) * w, 0.0).sum(-1) / np.maximum(total, 1e-12)
    return np.where((total > 0) & np.isfinite(joints).all(-1), f, np.nan)


def make_consistent(pose2d: np.ndarray, cameras: Sequence[Camera], boxes: np.ndarray, inlier: float = 0.08,
                    drop: float = 0.25, floor: float = 0.1, swap: bool = True) -> ConsistencyResult:
    """Check every player's 2D joints against its other views (see the module docstring).

    Args:
        pose2d: (P, V, 15, 3) x, y (px), confidence per player, view and joint (0: missing).
        cameras: the V cameras.
        boxes: (P, 7) the players' track boxes (centre, size, yaw): the depth and height that turn
            image distances into person heights.
        inlier: error (person heights) up to which a view agrees with the consensus.
        drop: error at which a joint's confidence reaches ``floor`` times its own.
        floor: the factor of the worst errors.
        swap: swap left / right pairs that fit the consensus better swapped.
    """
    out = np.array(pose2d, np.float64, copy=True)
    P, V = out.shape[:2]
    error = np.full((P, V, NUM_JOINTS), np.nan)
    agree = np.zeros((P, NUM_JOINTS), np.int64)
    if P == 0 or V < 3:
        return ConsistencyResult(out, error, agree, 0, 0)
    xy, Pm, dph = _normalised(out, cameras, boxes)
    b = np.asarray(boxes, np.float64).reshape(P, 7)
    w = out[..., 2]  # (P, V, 15)
    checked = (w > 0).sum(1) >= 3  # (P, 15)
    pi, ji = np.nonzero(checked)
    swapped = 0
    if len(pi):
        ok, e, e_sw = _checked_errors(xy, w, Pm, dph, b, pi, ji, inlier)
        good = ok.sum(-1) >= 2  # a consensus of at least two views
        error[pi, :, ji], agree[pi, ji] = e, np.where(good, ok.sum(-1), 0)
        if swap:
            swapped = _swap_pairs(out, error, pi, ji, e_sw, inlier)
    scale = consistency_scale(error, inlier, drop, floor)
    lowered = int(((scale < 1.0) & (out[..., 2] > 0)).sum())
    out[..., 2] *= scale
    return ConsistencyResult(out, error, agree, swapped, lowered)


def _checked_errors(xy: np.ndarray, w: np.ndarray, Pm: np.ndarray, dph: np.ndarray, b: np.ndarray,
                    pi: np.ndarray, ji: np.ndarray, inlier: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The agreeing views (N, V) of the checked joints (players ``pi``, joints ``ji``), each view's error
    against the consensus (N, V) and its partner label's (NaN: not seen, or fewer than two views agree);
    compiled (`perception.pose.consistency_kernels`) with numba, else in numpy."""
    wj, dj = w[pi, :, ji], dph[pi]  # (N, V)
    xy_j, xy_sw, w_sw = xy[pi, :, ji], xy[pi, :, _PARTNER[ji]], w[pi, :, _PARTNER[ji]]
    if HAVE_NUMBA:
        return consensus(np.ascontiguousarray(xy_j), np.ascontiguousarray(wj), np.ascontiguousarray(xy_sw),
                         np.ascontiguousarray(w_sw), np.ascontiguousarray(Pm), np.ascontiguousarray(dj),
                         np.ascontiguousarray(b[pi]), float(inlier), _BOX_MARGIN)
    X, ok = _consensus(xy_j, wj, Pm, dj, b[pi], inlier)
    good = (ok.sum(-1) >= 2)[:, None]
    e = np.where(good & (wj > 0), _reproject(X, Pm, xy_j, dj), np.nan)
    e_sw = np.where(good & (w_sw > 0), _reproject(X, Pm, xy_sw, dj), np.nan)
    return ok, e, e_sw


def _swap_pairs(out: np.ndarray, error: np.ndarray, pi: np.ndarray, ji: np.ndarray, e_sw: np.ndarray,
                inlier: float) -> int:
    """Swap (in place, ``out`` and ``error``) each view's left / right pairs that fit better swapped."""
    P, V = out.shape[:2]
    sw = np.full((P, V, NUM_JOINTS), np.nan)
    sw[pi, :, ji] = e_sw  # sw[p, v, j]: view v's partner-of-j label against the consensus of j
    count = 0
    for a, c in FLIP_PAIRS:
        cur = error[:, :, a] + error[:, :, c]
        alt = sw[:, :, a] + sw[:, :, c]
        worst = np.fmax(error[:, :, a], error[:, :, c])
        do = (np.isfinite(cur) & np.isfinite(alt) & (worst > inlier) & (sw[:, :, a] < inlier)
              & (sw[:, :, c] < inlier) & (alt <= 0.5 * cur))
        if not do.any():
            continue
        p, v = np.nonzero(do)
        out[p, v, a], out[p, v, c] = out[p, v, c].copy(), out[p, v, a].copy()
        error[p, v, a], error[p, v, c] = sw[p, v, a], sw[p, v, c]
        count += len(p)
    return count
