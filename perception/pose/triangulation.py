"""Confidence-weighted DLT triangulation with RANSAC over view subsets (per player, per joint).

For a joint seen in views v with undistorted normalised coordinates (x_v, y_v), confidence w_v and
extrinsics P_v = [R_v | T_v] (rows p1, p2, p3), the DLT solves ``A X = 0`` in the least-squares sense
(the last right-singular vector of A) with two rows per view:

    w_v (x_v p3 - p1),   w_v (y_v p3 - p2)

RANSAC: every pair of views gives a hypothesis; the views whose reprojection (full camera model) lies
within ``inlier_px * H`` of their detection are its inliers (H = the person's image height, 1.8 m at the
hypothesis' depth); the hypothesis with the most inliers (ties: the smallest error) is refitted on its
inliers. A joint with fewer than ``min_views`` consistent views gets confidence 0.
"""

from __future__ import annotations

from collections.abc import Sequence
from itertools import combinations

import numpy as np

from perception.geometry.camera import Camera
from perception.pose.config import TriangulationConfig
from perception.skeleton import NUM_JOINTS

__all__ = ["dlt", "triangulate_pose", "TriangulationResult"]

_PERSON_M = 1.8


class TriangulationResult:
    """Joints (15, 3), confidence (15,) and the inlier views (15, V) of one player."""

    def __init__(self, joints: np.ndarray, confidence: np.ndarray, inliers: np.ndarray):
        self.joints = joints
        self.confidence = confidence
        self.inliers = inliers


def dlt(xy: np.ndarray, weights: np.ndarray, P: np.ndarray) -> np.ndarray:
    """Weighted DLT of many points at once.

    Args:
        xy: (H, n, 2) undistorted normalised coordinates of each point in its n views.
        weights: (H, n) weights (0 drops a view).
        P: (H, n, 3, 4) the views' [R | T].

    Returns:
        (H, 3) points.
    """
    w = weights[..., None]
    r1 = w * (xy[..., 0:1] * P[..., 2, :] - P[..., 0, :])
    r2 = w * (xy[..., 1:2] * P[..., 2, :] - P[..., 1, :])
    A = np.concatenate([r1, r2], axis=1)  # (H, 2n, 4)
    _, _, vt = np.linalg.svd(A)
    X = vt[:, -1, :]
    return X[:, :3] / np.where(np.abs(X[:, 3:4]) < 1e-12, 1e-12, X[:, 3:4])


def _score_hypotheses(X: np.ndarray, hj: np.ndarray, pose2d: np.ndarray, conf: np.ndarray,
                      cameras: Sequence[Camera], cfg: TriangulationConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Inlier views (H, V), inlier counts (H,) and scores (H,: count first, then the smaller summed
    reprojection error) of H joint hypotheses ``X`` (H, 3) of joints ``hj``."""
    V = len(cameras)
    err = np.full((len(hj), V), np.inf)
    height = np.ones((len(hj), V))
    for v, cam in enumerate(cameras):
        uv, z = cam.project(X, return_depth=True)
        err[:, v] = np.linalg.norm(uv - pose2d[v, hj, :2], axis=1)
        height[:, v] = cam.fy * _PERSON_M / np.maximum(z, 0.1)
        err[z <= 0, v] = np.inf
    valid = conf[:, hj].T > 0  # (H, V)
    inl = valid & (err <= cfg.inlier_px * height)
    count = inl.sum(1)
    return inl, count, count * 1e6 - np.where(inl, err, 0.0).sum(1)


def triangulate_pose(pose2d: np.ndarray, cameras: Sequence[Camera], cfg: TriangulationConfig | None = None
                     ) -> TriangulationResult:
    """Triangulate one player's 15 joints from its 2D poses.

    Args:
        pose2d: (V, 15, 3) x, y (distorted pixels), confidence per view (0 = missing / not seen).
        cameras: the V cameras.
        cfg: thresholds.

    Returns:
        ``TriangulationResult``; joints without enough consistent views are NaN with confidence 0.
    """
    cfg = cfg or TriangulationConfig()
    pose2d = np.asarray(pose2d, np.float64)
    V = len(cameras)
    xy = np.stack([cameras[v].undistort_normalized(pose2d[v, :, :2]) for v in range(V)])  # (V, 15, 2)
    Pv = np.stack([c.extrinsic_matrix() for c in cameras])  # (V, 3, 4)
    conf = np.where(pose2d[..., 2] >= cfg.min_confidence, pose2d[..., 2], 0.0)  # (V, 15)
    joints = np.full((NUM_JOINTS, 3), np.nan)
    out_conf = np.zeros(NUM_JOINTS)
    inliers = np.zeros((NUM_JOINTS, V), bool)
    # hypotheses: (joint, view pair)
    hyp_j, hyp_pairs = [], []
    for j in range(NUM_JOINTS):
        views = np.nonzero(conf[:, j] > 0)[0]
        if len(views) < max(2, cfg.min_views):
            continue
        for a, b in combinations(views, 2):
            hyp_j.append(j)
            hyp_pairs.append((a, b))
    if not hyp_j:
        return TriangulationResult(joints, out_conf, inliers)
    hj = np.array(hyp_j)
    hp = np.array(hyp_pairs)
    X = dlt(xy[hp, hj[:, None]], conf[hp, hj[:, None]], Pv[hp])  # (H, 3)
    inl, count, score = _score_hypotheses(X, hj, pose2d, conf, cameras, cfg)
    fit_j, fit_mask = [], []
    for j in np.unique(hj):
        rows = np.nonzero(hj == j)[0]
        best = rows[np.argmax(score[rows])]
        if count[best] < max(2, cfg.min_views):
            continue
        fit_j.append(j)
        fit_mask.append(inl[best])
    if not fit_j:
        return TriangulationResult(joints, out_conf, inliers)
    fj = np.array(fit_j)
    mask = np.stack(fit_mask)  # (F, V)
    w = conf[:, fj].T * mask
    X2 = dlt(xy[:, fj].transpose(1, 0, 2), w, np.broadcast_to(Pv, (len(fj),) + Pv.shape))
    joints[fj] = X2
    inliers[fj] = mask
    out_conf[fj] = (w.sum(1) / np.maximum(mask.sum(1), 1)) * np.minimum(1.0, mask.sum(1) / 3.0)
    return TriangulationResult(joints, out_conf, inliers)
