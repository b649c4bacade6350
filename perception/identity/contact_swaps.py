"""Did a contact swap two tracks' people? The appearance before and after, over a recorded game.

Two tracks within reach of each other may leave the contact on the same people or on each other's (a tracker
id swap). ``ContactAppearance`` holds every recorded appearance feature (``Tracks.features``: track id -> unit
feature, per frame), whitened by the mean and covariance of all of them (as the identity layer's galleries
compare them: the kits' large differences weigh no more than team-mates' small ones), and judges a contact
of tracks a and b at a frame by the mean feature of each over ``window_s`` before and after it: the same
people if a-before ~ a-after plus b-before ~ b-after beats the crossed pairs by more than ``margin``. Too few
features on any side (a crowded contact) gives no answer (None).
"""

from __future__ import annotations

import numpy as np

__all__ = ["ContactAppearance"]


class ContactAppearance:
    """Whitened per-frame features of a recorded game and the same-people test of a contact."""

    def __init__(self, features: dict[tuple[int, int], np.ndarray], rate_hz: float, window_s: float = 2.0,
                 margin: float = 0.0, min_features: int = 3, floor: float = 1e-3):
        self.window = max(1, int(round(window_s * rate_hz)))
        self.margin = margin
        self.min_features = min_features
        self._by_track: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        if not features:
            return
        keys = sorted(features)
        f = np.stack([np.asarray(features[k], np.float64).ravel() for k in keys])
        mu = f.mean(axis=0)
        lam, vec = np.linalg.eigh(np.cov((f - mu).T) if len(f) > 1 else np.eye(f.shape[1]))
        lam = np.maximum(lam, floor * max(float(lam.max()), 1e-12))
        e = (f - mu) @ vec / np.sqrt(lam)
        e /= np.maximum(np.linalg.norm(e, axis=1, keepdims=True), 1e-12)
        frames = np.array([k[0] for k in keys])
        tracks = np.array([k[1] for k in keys])
        for tid in np.unique(tracks):
            sel = tracks == tid
            self._by_track[int(tid)] = (frames[sel], e[sel])

    def _mean(self, track: int, lo: int, hi: int) -> np.ndarray | None:
        """Unit mean of a track's embedded features in frames [lo, hi); None if fewer than min_features."""
        got = self._by_track.get(track)
        if got is None:
            return None
        frames, e = got
        sel = (frames >= lo) & (frames < hi)
        if sel.sum() < self.min_features:
            return None
        m = e[sel].mean(axis=0)
        return m / max(float(np.linalg.norm(m)), 1e-12)

    def same(self, a: int, b: int, frame: int) -> bool | None:
        """True: tracks a and b left their contact at ``frame`` on the people they came with; False: on each
        other's; None: not enough appearance to tell."""
        w = self.window
        parts = [self._mean(a, frame - w, frame), self._mean(a, frame + 1, frame + 1 + w),
                 self._mean(b, frame - w, frame), self._mean(b, frame + 1, frame + 1 + w)]
        if any(p is None for p in parts):
            return None
        a0, a1, b0, b1 = parts
        kept = float(a0 @ a1 + b0 @ b1)
        crossed = float(a0 @ b1 + b0 @ a1)
        return kept > crossed + self.margin
