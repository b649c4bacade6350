"""Undoing the left / right mirror swaps of a single-view 2D estimator by multi-view consistency
(re-exported by `perception.pose.pose2d_source`).

``resolve_left_right`` (one player's views) / ``resolve_left_right_by_id`` (a frame): the pipeline applies
it to a real source's poses per track.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from perception.geometry.camera import Camera
from perception.skeleton import FLIP_PAIRS, JOINT_NAMES, NUM_JOINTS

__all__ = ["flip_left_right", "resolve_left_right", "resolve_left_right_by_id"]


def flip_left_right(pose: np.ndarray) -> np.ndarray:
    """Poses (..., 15, C) with every left / right joint pair swapped."""
    out = np.array(pose, copy=True)
    for a, b in FLIP_PAIRS:
        out[..., a, :], out[..., b, :] = pose[..., b, :], pose[..., a, :]
    return out


def _best_flips(xy: np.ndarray, w: np.ndarray, P: np.ndarray, scale: np.ndarray, cap: float
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The least-error flips of n views: xy (2, n, 15, 2) as-is / mirrored, w (2, n, 15), P (n, 3, 4),
    scale (n,) px-per-unit over person height.

    Returns:
        flips (n,) bool, joints (15, 3), per-view mean error (n,).
    """
    from perception.pose.triangulation import dlt

    n = xy.shape[1]
    sel = np.stack([np.array([0] + [(m >> k) & 1 for k in range(n - 1)])
                    for m in range(2 ** (n - 1))])  # (C, n): the first view is never flipped
    C, J = len(sel), NUM_JOINTS
    xyc = xy[sel, np.arange(n)[None, :]]  # (C, n, 15, 2)
    wc = w[sel, np.arange(n)[None, :]]  # (C, n, 15)
    X = dlt(xyc.transpose(0, 2, 1, 3).reshape(C * J, n, 2), wc.transpose(0, 2, 1).reshape(C * J, n),
            np.broadcast_to(P, (C * J, n, 3, 4))).reshape(C, J, 3)
    cam_pts = np.einsum("nij,cpj->cnpi", P[:, :, :3], X) + P[None, :, None, :, 3]  # (C, n, 15, 3)
    z = cam_pts[..., 2]
    proj = cam_pts[..., :2] / np.where(np.abs(z) < 1e-6, 1e-6, z)[..., None]
    err = np.linalg.norm(proj - xyc, axis=-1) * scale[None, :, None]
    err = np.where(z > 0, np.minimum(np.nan_to_num(err, nan=cap), cap), cap)
    score = (err * wc).sum(axis=(1, 2)) / np.maximum(wc.sum(axis=(1, 2)), 1e-9)
    b = int(np.argmin(score))
    per_view = (err[b] * wc[b]).sum(axis=1) / np.maximum(wc[b].sum(axis=1), 1e-9)
    return sel[b].astype(bool), X[b], per_view


def _mirror_all(joints: np.ndarray, facing_check: str) -> bool:
    """Whether the triangulated joints (15, 3) of the chosen flips face backwards by ``facing_check``:
    "nose" (the nose behind the body, forward = (mid_hip - neck) x (l_shoulder - neck)), "body" (knees,
    elbows and nose together, `perception.pose.pose_mirror.evidence_terms` without history or travel) or
    "none" (never)."""
    if facing_check == "none" or not np.all(np.isfinite(joints)):
        return False
    if facing_check == "body":
        from perception.pose.pose_mirror import EVIDENCE_WEIGHTS, evidence_terms

        t = evidence_terms(joints[None], np.zeros((1, 3)), np.zeros(1))[0]
        return float(t @ EVIDENCE_WEIGHTS) < 0
    neck, nose, mid_hip, l_sh = (joints[JOINT_NAMES.index(k)] for k in ("neck", "nose", "mid_hip", "l_shoulder"))
    forward = np.cross(mid_hip - neck, l_sh - neck)
    return float((nose - neck) @ forward) < 0


def resolve_left_right(pose2d: np.ndarray, cameras: Sequence[Camera], min_joints: int = 5,
                       cap: float = 0.5, outlier: float = 0.25, facing_check: str = "body"
                       ) -> tuple[np.ndarray, np.ndarray]:
    """Undo left / right swaps of one player's 2D poses across views.

    A single-view estimator on a small or back-facing player often labels the whole body mirrored. Every
    combination of flips of the views that have a pose (the first one fixed, at most 2^(V-1)) is
    triangulated (confidence-weighted DLT per joint, all those views) and reprojected; the combination with
    the least reprojection error (pixels over the person's height in that view, capped at ``cap`` per joint,
    confidence-weighted) wins. A view whose mean error under the winner exceeds ``outlier`` (a wrong or
    upside-down pose) is left out, unflipped, and the rest are solved again (while at least two remain). The
    whole body is then mirrored back if the triangulated joints face backwards (``facing_check``, default
    "body": knees bent backwards, elbows forwards, the nose behind, weighed as in
    `perception.pose.pose_mirror`; "nose": the nose alone). A mirror made the same way in every view that
    also bends the knees and elbows the right way cannot be told from a player facing the other way and
    stays (`perception.pose.pose_mirror` checks the estimate against the track's history and travel).
    (Scoring view pairs on their own instead was tried on the development sequence and undid fewer swaps.)

    Args:
        pose2d: (V, 15, 3) x, y (px), confidence per view; zeros = no pose.
        cameras: the V cameras.
        min_joints: a view takes part with at least this many joints of confidence > 0.
        cap: the most one joint's reprojection error counts (person heights).
        outlier: a view's mean error (person heights) above which it is left out.
        facing_check: "body" | "nose" | "none": how the whole body's facing is checked (above).

    Returns:
        the poses with the chosen views flipped (V, 15, 3), and which views were flipped (V,).
    """
    pose2d = np.asarray(pose2d, np.float64)
    V = len(cameras)
    flipped = np.zeros(V, bool)
    views = [v for v in range(V) if (pose2d[v, :, 2] > 0).sum() >= min_joints]
    if len(views) < 2:
        return pose2d.copy(), flipped
    mirrored = {v: flip_left_right(pose2d[v]) for v in views}
    xy = {v: np.stack([cameras[v].undistort_normalized(pose2d[v, :, :2]),
                       cameras[v].undistort_normalized(mirrored[v][:, :2])]) for v in views}
    scale = {}
    for v in views:
        yv = pose2d[v, pose2d[v, :, 2] > 0, 1]
        scale[v] = cameras[v].fy / max(float(yv.max() - yv.min()), 1.0)
    while True:
        P = np.stack([cameras[v].extrinsic_matrix() for v in views])
        xyv = np.stack([xy[v] for v in views], axis=1)  # (2, n, 15, 2)
        wv = np.stack([np.stack([pose2d[v, :, 2], mirrored[v][:, 2]]) for v in views], axis=1)  # (2, n, 15)
        flip, joints, per_view = _best_flips(xyv, wv, P, np.array([scale[v] for v in views]), cap)
        worst = int(np.argmax(per_view))
        if per_view[worst] <= outlier or len(views) <= 2:
            break
        views = views[:worst] + views[worst + 1:]
    if _mirror_all(joints, facing_check):
        flip = ~flip
    out = pose2d.copy()
    for k, v in enumerate(views):
        if flip[k]:
            out[v] = mirrored[v]
            flipped[v] = True
    return out, flipped


def resolve_left_right_by_id(pose2d: dict[str, np.ndarray], row_ids: dict[str, np.ndarray],
                             cameras: Sequence[Camera], facing_check: str = "body"
                             ) -> tuple[dict[str, np.ndarray], int]:
    """``resolve_left_right`` for every player of a frame.

    Args:
        pose2d: camera_id -> (P_c, 15, 3) poses.
        row_ids: camera_id -> (P_c,) the player (track) each row belongs to.
        cameras: the rig's cameras.
        facing_check: as in ``resolve_left_right``.

    Returns:
        the poses with flips undone (new arrays), and how many views were flipped.
    """
    out = {c: np.array(p, np.float64, copy=True) for c, p in pose2d.items()}
    ids = set()
    for r in row_ids.values():
        ids.update(int(v) for v in np.asarray(r).ravel())
    count = 0
    for pid in sorted(ids):
        where = []
        stack = np.zeros((len(cameras), NUM_JOINTS, 3))
        for v, cam in enumerate(cameras):
            rows = np.flatnonzero(np.asarray(row_ids.get(cam.camera_id, []), np.int64) == pid)
            if len(rows) and cam.camera_id in out:
                stack[v] = out[cam.camera_id][rows[0]]
                where.append((v, cam.camera_id, int(rows[0])))
        fixed, flipped = resolve_left_right(stack, cameras, facing_check=facing_check)
        for v, cid, r in where:
            if flipped[v]:
                out[cid][r] = fixed[v]
                count += 1
    return out, count
