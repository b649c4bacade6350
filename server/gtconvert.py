"""Ground truth as the stream carries it: Tracks + Poses per frame (what perception will produce)."""

from __future__ import annotations

import numpy as np

from perception.types import GroundTruth, Pose, Poses, Track, Tracks, TrackStatus

__all__ = ["GroundTruthConverter", "boxes_from_joints"]


class GroundTruthConverter:
    """Ground truth -> Tracks + Poses (what perception will produce), velocities by finite differences.

    A player inside the court is CONFIRMED, outside it LEFT; joints get confidence 1.
    """

    def __init__(self) -> None:
        # the previous frame: (capture time, (P, 3) positions, player id -> row), or None
        self._prev: tuple[int, np.ndarray, dict[int, int]] | None = None

    def convert(self, gt: GroundTruth) -> tuple[Tracks, Poses]:
        """Args: one frame's ground truth. Returns: (Tracks, Poses) with the same frame id and time."""
        ids = np.asarray(gt.player_ids, dtype=np.int64).tolist()
        n, t = len(ids), gt.t_capture_us
        boxes = np.asarray(gt.boxes, dtype=np.float64).reshape(n, 7)
        joints = np.asarray(gt.joints, dtype=np.float64)
        vel = self._velocities(ids, boxes[:, :3], t)
        on = [True] * n
        if gt.on_court is not None:
            flags = np.asarray(gt.on_court)[:n].tolist()
            on[:len(flags)] = [bool(f) for f in flags]
        conf = np.ones((n, joints.shape[1] if joints.ndim > 1 else 0))
        tracks, poses = [], {}
        for i, pid in enumerate(ids):
            tracks.append(Track(pid, boxes[i], vel[i], TrackStatus.CONFIRMED if on[i] else TrackStatus.LEFT, 1.0))
            poses[pid] = Pose(pid, joints[i], conf[i])
        self._prev = (t, boxes[:, :3].copy(), {pid: i for i, pid in enumerate(ids)})
        return Tracks(gt.frame_id, t, tracks), Poses(gt.frame_id, t, poses)

    def _velocities(self, ids: list[int], pos: np.ndarray, t: int) -> np.ndarray:
        """(P, 3) finite-difference velocities against the previous frame (zero for a player new in it)."""
        vel = np.zeros((len(ids), 3))
        prev = self._prev
        if prev is None or not t > prev[0]:
            return vel
        rows = [prev[2].get(pid, -1) for pid in ids]
        here = [i for i, r in enumerate(rows) if r >= 0]
        if here:
            vel[here] = (pos[here] - prev[1][[rows[i] for i in here]]) / ((t - prev[0]) * 1e-6)
        return vel


def boxes_from_joints(xy: np.ndarray, joints: np.ndarray, heading: np.ndarray) -> np.ndarray:
    """(P, 7) boxes around each skeleton: centre at the player's xy, l/w from the joints' spread."""
    p = len(xy)
    out = np.zeros((p, 7))
    if p == 0:
        return out
    top = joints[:, :, 2].max(axis=1) + 0.12
    spread = joints[:, :, :2].max(axis=1) - joints[:, :, :2].min(axis=1)
    out[:, 0:2] = xy
    out[:, 2] = top / 2
    out[:, 3] = np.maximum(spread.max(axis=1), 0.35) + 0.1
    out[:, 4] = np.maximum(spread.min(axis=1), 0.25) + 0.1
    out[:, 5] = top
    out[:, 6] = heading
    return out
