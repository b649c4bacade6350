"""Whether the contact swaps the recorded corrections judged were real, by the simulator's truth.

A judged swap of tracks a and b at a frame is **real** where, over the judge's window before and after it,
track a followed the person track b follows after it and the other way round (each track's person: the
true person within ``match_m`` of most of its samples in the window); **kept** where each track follows
the same person on both sides (the judge exchanged two right stretches); None where the truth does not tell
(a track near nobody, or a three-way change).
"""

from __future__ import annotations

from collections import Counter

import numpy as np
import pandas as pd

__all__ = ["swap_truth"]


def _person(samples: pd.DataFrame, gts: list, rate_hz: float, track: int, lo: int, hi: int,
            match_m: float) -> int | None:
    """The true person nearest (within ``match_m``) to most of ``track``'s samples in frames [lo, hi)."""
    votes: Counter = Counter()
    g = samples[samples["track_id"] == track]
    for t, x, y in g[["t", "x", "y"]].to_numpy():
        k = int(round(t * rate_hz))
        if lo <= k < hi and 0 <= k < len(gts) and len(gts[k].player_ids):
            d = np.linalg.norm(np.asarray(gts[k].boxes)[:, :2] - (x, y), axis=1)
            if d.min() <= match_m:
                votes[int(gts[k].player_ids[int(d.argmin())])] += 1
    return votes.most_common(1)[0][0] if votes else None


def swap_truth(swaps: list, samples: pd.DataFrame, gts: list, rate_hz: float, window_s: float,
               match_m: float = 1.0) -> list[dict]:
    """A row per judged swap (``perception.identity.contact_judge.JudgedSwap``): its frame, tracks, side and
    score, and ``real`` (True / False / None, see the module docstring)."""
    win = max(1, round(window_s * rate_hz))
    out = []
    for s in swaps:
        a0, a1 = (_person(samples, gts, rate_hz, s.track_a, lo, hi, match_m)
                  for lo, hi in ((s.frame - win, s.frame), (s.frame + 1, s.frame + 1 + win)))
        b0, b1 = (_person(samples, gts, rate_hz, s.track_b, lo, hi, match_m)
                  for lo, hi in ((s.frame - win, s.frame), (s.frame + 1, s.frame + 1 + win)))
        real = None
        if None not in (a0, a1, b0, b1):
            if a0 == b1 and b0 == a1 and a0 != a1:
                real = True
            elif a0 == a1 and b0 == b1:
                real = False
        out.append({"t_s": round(s.frame / rate_hz, 2), "tracks": [s.track_a, s.track_b],
                    "identities": [s.ident_a, s.ident_b], "side": s.side, "score": s.score, "real": real})
    return out
