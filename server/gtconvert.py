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
        self._prev: dict[int, tuple[int, np.ndarray]] = {}

    def convert(self, gt: GroundTruth) -> tuple[Tracks, Poses]:
        """Args: one frame's ground truth. Returns: (Tracks, Poses) with the same frame id and time."""
        tracks, poses, seen = [], {}, {}
        ids = np.asarray(gt.player_ids, dtype=np.int64)
        for i, pid in enumerate(ids.tolist()):
            box = np.asarray(gt.boxes[i], dtype=np.float64)
            vel = np.zeros(3)
            prev = self._prev.get(pid)
            if prev is not None and gt.t_capture_us > prev[0]:
                vel = (box[:3] - prev[1]) / ((gt.t_capture_us - prev[0]) * 1e-6)
            seen[pid] = (gt.t_capture_us, box[:3].copy())
            on = bool(gt.on_court[i]) if gt.on_court is not None and len(gt.on_court) > i else True
            tracks.append(Track(pid, box, vel, TrackStatus.CONFIRMED if on else TrackStatus.LEFT, 1.0))
            poses[pid] = Pose(pid, np.asarray(gt.joints[i], dtype=np.float64), np.ones(gt.joints.shape[1]))
        self._prev = seen
        return Tracks(gt.frame_id, gt.t_capture_us, tracks), Poses(gt.frame_id, gt.t_capture_us, poses)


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
