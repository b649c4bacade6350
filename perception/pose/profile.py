"""Per-player body profile: height and median bone lengths over a track's history, with a confidence.

Each frame's pose adds its bone lengths (bones whose two joints both have confidence >= 0.3) and a
height estimate (joint span in z plus 0.25 m for the head top and soles, taken only while the player
stands: ankles within 0.15 m of the floor). The published values are medians over the history (the last
``history`` frames); the confidence is ``min(1, n / (2 * min_frames)) * (1 - 10 * spread)``, where ``n`` is the
number of height samples and ``spread`` the relative median absolute deviation of the height (clipped to
[0, 1]). Profiles with fewer than ``min_frames`` samples are not published. Viewers scale each avatar by it.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from perception.skeleton import BONES, NUM_JOINTS, J
from perception.types import Pose

__all__ = ["BodyProfileEstimate", "BodyProfileTracker", "column_nanmedians"]

_PARENT = np.array([p for p, _ in BONES])
_CHILD = np.array([c for _, c in BONES])


def column_nanmedians(x: np.ndarray) -> np.ndarray:
    """``np.nanmedian(x, axis=0)`` of an (n, k) float64 array, the same floats (NaN where a column is all NaN,
    without numpy's warning) from one sort: NaNs sort last, so a column with ``m`` values that are not NaN
    has its median at rows ``(m - 1) // 2`` and ``m // 2`` (their mean, as numpy takes it).
    ``np.nanmedian`` goes through masked arrays for small inputs: ~8x slower on a 300 x 14 history."""
    x = np.asarray(x, np.float64)
    out = np.full(x.shape[1], np.nan)
    if len(x) == 0:
        return out
    s = np.sort(x, axis=0)
    m = (~np.isnan(s)).sum(axis=0)
    cols = np.flatnonzero(m)
    out[cols] = (s[(m[cols] - 1) // 2, cols] + s[m[cols] // 2, cols]) / 2.0
    return out


@dataclass
class BodyProfileEstimate:
    """What the roster publishes about one player's body."""

    track_id: int
    height_m: float
    bone_lengths_m: np.ndarray  # (14,) float64 medians in `perception.skeleton.BONES` order (NaN: unknown)
    confidence: float  # in [0, 1]
    frames: int  # height samples behind the estimate


class BodyProfileTracker:
    """Accumulates poses per track (state: a bounded history per track)."""

    def __init__(self, min_frames: int = 5, history: int = 300, min_confidence: float = 0.3):
        self.min_frames = min_frames
        self.history = history
        self.min_confidence = min_confidence
        self._bones: dict[int, deque] = {}
        self._heights: dict[int, deque] = {}
        self._seen_us: dict[int, int] = {}  # track id -> capture time of its last pose (when given)
        self._updates: dict[int, int] = {}  # track id -> poses added so far
        self._median: dict[int, tuple[int, np.ndarray]] = {}  # track id -> (updates when computed, medians)

    def update(self, pose: Pose, t_us: int | None = None) -> None:
        """Add one frame's pose of a track (``t_us``: its capture time, for ``forget_unseen``)."""
        jt = np.asarray(pose.joints, np.float64).reshape(NUM_JOINTS, 3)
        cf = np.asarray(pose.confidence, np.float64).reshape(NUM_JOINTS)
        ok = (cf >= self.min_confidence) & np.all(np.isfinite(jt), axis=1)
        lengths = np.linalg.norm(jt[_CHILD] - jt[_PARENT], axis=1)
        lengths[~(ok[_PARENT] & ok[_CHILD])] = np.nan
        tid = int(pose.track_id)
        if t_us is not None:
            self._seen_us[tid] = int(t_us)
        self._bones.setdefault(tid, deque(maxlen=self.history)).append(lengths)
        self._updates[tid] = self._updates.get(tid, 0) + 1
        ankles = [J["l_ankle"], J["r_ankle"]]
        if ok.all() and max(jt[a, 2] for a in ankles) < 0.15:
            self._heights.setdefault(tid, deque(maxlen=self.history)).append(
                float(jt[:, 2].max() - jt[:, 2].min() + 0.25))

    def forget(self, track_id: int) -> None:
        """Drop a track's history (e.g. it left for good)."""
        for d in (self._bones, self._heights, self._seen_us, self._updates, self._median):
            d.pop(track_id, None)

    def forget_unseen(self, before_us: int) -> None:
        """Drop every track whose last timed pose is older than ``before_us``."""
        for tid in [k for k, seen in self._seen_us.items() if seen < before_us]:
            self.forget(tid)

    def bone_lengths(self, track_id: int, min_frames: int) -> np.ndarray | None:
        """(14,) median bone lengths of a track's history (NaN: a bone never seen confidently), or None
        before ``min_frames`` poses."""
        hist = self._bones.get(track_id)
        if not hist or len(hist) < min_frames:
            return None
        n = self._updates[track_id]
        cached = self._median.get(track_id)
        if cached is not None and n - cached[0] < max(1, len(hist) // 20):  # a long history moves slowly:
            return cached[1].copy()  # recomputed after every 5 % of it is new
        out = self._medians(np.array(hist))
        self._median[track_id] = (n, out)
        return out

    @staticmethod
    def _medians(bones: np.ndarray) -> np.ndarray:
        return column_nanmedians(bones)

    def estimate(self, track_id: int) -> BodyProfileEstimate | None:
        """The profile of one track, or None before ``min_frames`` height samples."""
        h = self._heights.get(track_id)
        if not h or len(h) < self.min_frames:
            return None
        hs = np.array(h)
        med = float(np.median(hs))
        spread = float(np.median(np.abs(hs - med)) / max(med, 1e-6))
        lengths = self.bone_lengths(track_id, 1)
        conf = min(1.0, len(hs) / (2.0 * self.min_frames)) * float(np.clip(1.0 - 10.0 * spread, 0.0, 1.0))
        return BodyProfileEstimate(track_id, med, lengths, conf, len(hs))

    def estimates(self) -> dict[int, BodyProfileEstimate]:
        """Every published profile, track_id -> estimate."""
        out = {}
        for tid in self._heights:
            e = self.estimate(tid)
            if e is not None:
                out[tid] = e
        return out
