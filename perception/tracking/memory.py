"""A track's appearance memory bank: its last K valid view features, forgotten after l frames."""

from __future__ import annotations

import numpy as np

__all__ = ["FeatureBank"]

_EMPTY = np.iinfo(np.int64).min  # a slot never written holds frame _EMPTY // 2


class FeatureBank:
    """Ring buffer of unit-length features with the frame each was seen in.

    Args:
        size: K, the number of features kept.
        dim: D, the feature length.
        max_frames: l, a feature older than this many frames no longer counts.
    """

    def __init__(self, size: int, dim: int, max_frames: int):
        self.features = np.zeros((size, dim), dtype=np.float32)  # (K, D)
        self.frames = np.full(size, _EMPTY // 2, dtype=np.int64)  # (K,) frame of each slot
        self.max_frames = max_frames
        self._next = 0  # slot written next

    def add(self, features: np.ndarray, frame_id: int) -> None:
        """Store (C', D) valid features seen in ``frame_id`` (oldest slots are overwritten)."""
        f = features
        if not (isinstance(f, np.ndarray) and f.dtype == np.float32 and f.ndim == 2):
            f = np.asarray(features, dtype=np.float32).reshape(-1, self.features.shape[1])
        size = len(self.frames)
        if len(f) > size:
            f = f[-size:]
        n = len(f)
        if n == 0:
            return
        # the slots a row-by-row ring write would use: [next, next + n) modulo K, in at most two slices
        start, end = self._next, self._next + n
        first = min(end, size) - start
        self.features[start:start + first] = f[:first]
        self.frames[start:start + first] = frame_id
        if first < n:
            self.features[:n - first] = f[first:]
            self.frames[:n - first] = frame_id
        self._next = end % size

    def valid(self, frame_id: int) -> np.ndarray:
        """(K,) bool: slots holding a feature from the last ``max_frames`` frames."""
        return self.frames > frame_id - self.max_frames

    def filled(self) -> np.ndarray:
        """(K,) bool: slots holding a feature, however old."""
        return self.frames > _EMPTY // 2

    def count(self, frame_id: int) -> int:
        return int(self.valid(frame_id).sum())

    def merge(self, other: FeatureBank) -> None:
        """Take over the features of ``other`` (a track absorbed by a regain), oldest first."""
        order = np.argsort(other.frames)
        keep = other.filled()[order]
        for idx in order[keep]:
            self.add(other.features[idx:idx + 1], int(other.frames[idx]))
