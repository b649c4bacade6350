"""Swap-backs: an identity that the layer put on another player's track for a moment and took back.

When a track misses a frame or two (a player in a corner the LiDAR sees sparsely, followed off the court),
the layer counts its identity A as lost and may give A to a nearby track T' that another identity B holds;
when A's own track T is seen again, A goes back to it and B back to T'. The recorded samples then have A
jump to T' and back (several times over when T keeps missing frames) and B a gap. A **swap-back** is a run
of A's samples on one track T' at most ``max_s`` long, with A's samples just before and just after it
(each within ``gap_s``) on one other track T, and T''s samples just before and just after it (each within
``gap_s``) under one other identity B that has no sample in the run: the run's samples are given to B.
Recorded figures only; the tracker never changed T' 's player, only the layer its mind.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

__all__ = ["SwapBackConfig", "swap_backs", "undo_swap_backs"]


@dataclass(frozen=True)
class SwapBackConfig:
    max_s: float = 2.0  # a run on the other track at most this long
    gap_s: float = 0.5  # the samples either side of the run at most this far from it

    def __post_init__(self) -> None:
        from perception.errors import ConfigError

        for name in ("max_s", "gap_s"):
            if not getattr(self, name) > 0:
                raise ConfigError(f"swap_back.{name}", f"must be > 0, got {getattr(self, name)!r}")


def _runs(f: np.ndarray, tr: np.ndarray, gap: int) -> list[tuple[int, int]]:
    """(first, last) index of each run of one track in an identity's frame-sorted samples."""
    cut = np.flatnonzero((tr[1:] != tr[:-1]) | (np.diff(f) > gap)) + 1
    return list(zip(np.r_[0, cut].tolist(), (np.r_[cut, len(f)] - 1).tolist(), strict=True))


def _holder(
    by_track: dict[int, tuple[np.ndarray, np.ndarray]], track: int, frame: int, gap: int, after: bool
) -> int:
    """The identity of ``track``'s last sample before ``frame`` (first after, with ``after``) within
    ``gap`` frames, 0 when none."""
    f, ident = by_track[track]
    k = int(np.searchsorted(f, frame, side="right" if after else "left"))
    k = k if after else k - 1
    if not 0 <= k < len(f) or abs(int(f[k]) - frame) > gap:
        return 0
    return int(ident[k])


def swap_backs(samples: pd.DataFrame, rate_hz: float, config: SwapBackConfig | None = None) -> np.ndarray:
    """Per sample of ``samples`` (t, player_id, x, y, track_id) the identity it is given back to (0: kept)."""
    cfg = config or SwapBackConfig()
    out = np.zeros(len(samples), np.int64)
    if samples.empty:
        return out
    frame = np.round(samples["t"].to_numpy() * rate_hz).astype(np.int64)
    track = samples["track_id"].to_numpy().astype(np.int64)
    ids = samples["player_id"].to_numpy().astype(np.int64)
    gap, longest = max(1, round(cfg.gap_s * rate_hz)), round(cfg.max_s * rate_hz)
    by_track = {}
    for tid in np.unique(track):
        rows = np.flatnonzero(track == tid)
        rows = rows[np.argsort(frame[rows], kind="stable")]
        by_track[int(tid)] = (frame[rows], ids[rows])
    frames_of = {int(i): set(frame[ids == i].tolist()) for i in np.unique(ids)}
    for ident in np.unique(ids):
        rows = np.flatnonzero(ids == ident)
        rows = rows[np.argsort(frame[rows], kind="stable")]
        f, tr = frame[rows], track[rows]
        runs = _runs(f, tr, gap)
        for k in range(1, len(runs) - 1):
            (_, pe), (s, e), (ns, _) = runs[k - 1], runs[k], runs[k + 1]
            if tr[pe] != tr[ns] or tr[pe] == tr[s] or f[e] - f[s] > longest:
                continue
            if f[s] - f[pe] > gap or f[ns] - f[e] > gap:
                continue
            b = _holder(by_track, int(tr[s]), int(f[s]), gap, after=False)
            if not b or b == ident or _holder(by_track, int(tr[s]), int(f[e]), gap, after=True) != b:
                continue
            if frames_of.get(b, set()) & set(f[s : e + 1].tolist()):
                continue
            out[rows[s : e + 1]] = b
    return out


def undo_swap_backs(
    samples: pd.DataFrame, rate_hz: float, config: SwapBackConfig | None = None
) -> tuple[pd.DataFrame, int]:
    """``samples`` with every swap-back's samples given back (see the module docstring), and how many."""
    back = swap_backs(samples, rate_hz, config)
    if not back.any():
        return samples, 0
    out = samples.copy()
    out.loc[back > 0, "player_id"] = back[back > 0]
    out = out.drop_duplicates(["t", "player_id"], keep="first").sort_values(
        ["player_id", "t"], ignore_index=True
    )
    return out, int((back > 0).sum())
