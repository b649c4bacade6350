"""Where two tracks' paths met: the gate on an identity change between two tracks.

A tracker id swap happens where two players cross; two tracks that stayed metres apart cannot have swapped
players. ``Crossings`` remembers, per pair of tracks, the last time they were within ``contact_m`` of each
other, and per track when it was last found again (observed after missing frames: the tracker's regain may have put it
on another player). An identity change between two tracks is
allowed where they met since both identities were taken, or where either track was found again within the
last ``found_s``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["Crossings"]


class Crossings:
    """Pairwise meetings and observed stretches of the tracks (see the module docstring)."""

    def __init__(self, contact_m: float, found_s: float):
        self.contact_m = contact_m
        self.found_s = found_s
        self._met: dict[tuple[int, int], float] = {}
        self._last_frame: dict[int, int] = {}
        self._found_at: dict[int, float] = {}  # track -> when it was last observed after missing frames
        self._frame = 0

    def observe(self, t_s: float, observed: dict[int, np.ndarray], xy: dict[int, np.ndarray] | None = None) -> None:
        """This frame's observed tracks and every track's position, predicted ones too (track id -> court xy)."""
        self._frame += 1
        xy = observed if xy is None else xy
        for tid in observed:
            if tid in self._last_frame and self._last_frame[tid] != self._frame - 1:
                self._found_at[tid] = t_s  # seen before, missed since: lost and found
            self._last_frame[tid] = self._frame
        ids = sorted(xy)
        if len(ids) < 2:
            return
        pts = np.stack([np.asarray(xy[t], np.float64)[:2] for t in ids])
        d = np.linalg.norm(pts[:, None, :] - pts[None, :, :], axis=2)
        for i, j in zip(*np.nonzero(np.triu(d <= self.contact_m, k=1)), strict=True):
            self._met[(ids[i], ids[j])] = t_s

    def allowed(self, t_s: float, a: int, b: int, since: float) -> bool:
        """May tracks ``a`` and ``b`` change identities with each other, their identities held since ``since``?"""
        if self.contact_m <= 0:
            return True
        if any(t_s - self._found_at.get(tid, -np.inf) <= self.found_s for tid in (a, b)):
            return True
        return self._met.get((min(a, b), max(a, b)), -np.inf) >= since
