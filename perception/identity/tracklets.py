"""Tracklet relabelling of recorded identities: each stretch of a track between the places where its person
could have changed carries the identity the layer settled on for it.

A track follows one person between the places where the tracker could have moved it onto another: a contact
with another track (the two within ``contact_m``; the stretch is cut at their closest approach) and a gap in
its observations (a regain after ``gap_s`` may have found someone else). Between two such cuts the person is
the same, so the identity should be too; the layer's decision, though, lags (a swap is undone a second or more
after the crossing, a track's first seconds are judged on cold galleries). Each tracklet is therefore given
the identity it ends with, where the layer held that identity on it for at least ``settle_s`` at its end (a
settled decision; an unsettled end leaves the tracklet as it is). Where a relabelled sample would give an
identity to a second track in the same frame, that tracklet is left as recorded. Recorded figures only: the live ones are right from the layer's decision on.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pandas as pd

__all__ = ["TrackletConfig", "relabel_tracklets", "tracklet_ids"]


@dataclass(frozen=True)
class TrackletConfig:
    """Where a track's tracklets are cut, and how a settled identity is carried back."""

    contact_m: float = 1.0  # another track this near: a contact (cut at the closest approach)
    gap_s: float = 0.5  # observations missing longer than this: a cut (a regain may have found someone else)
    jump_mps: float = 9.0  # a step faster than this between two samples: a cut (the track jumped people)
    settle_s: float = 3.0  # the identity a tracklet ends with, held this long: its settled identity
    back_s: float = 10.0  # carried back at most this far before the settled identity was taken
    clash_frac: float = 0.5  # a relabel giving an identity held by another track in more of its frames: left out

    def __post_init__(self) -> None:
        from perception.errors import ConfigError

        for name in ("contact_m", "gap_s", "jump_mps", "back_s"):
            if not getattr(self, name) > 0:
                raise ConfigError(f"retro.tracklets.{name}", f"must be > 0, got {getattr(self, name)!r}")
        if self.settle_s < 0:
            raise ConfigError("retro.tracklets.settle_s", f"must be >= 0, got {self.settle_s!r}")


def _nearest_other(frame: np.ndarray, xy: np.ndarray, track: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per sample, the distance to the nearest other sample of the same frame (inf when alone) and its track."""
    out = np.full(len(frame), np.inf)
    who = np.full(len(frame), -1, np.int64)
    order = np.argsort(frame, kind="stable")
    bounds = np.flatnonzero(np.diff(frame[order])) + 1
    for idx in np.split(order, bounds):
        if len(idx) < 2:
            continue
        p = xy[idx]
        d = np.linalg.norm(p[:, None, :] - p[None, :, :], axis=2)
        np.fill_diagonal(d, np.inf)
        out[idx] = d.min(axis=1)
        who[idx] = track[idx][np.argmin(d, axis=1)]
    return out, who


def _cuts(frames: np.ndarray, xy: np.ndarray, near: np.ndarray, cfg: TrackletConfig,
          rate_hz: float) -> tuple[np.ndarray, list[int]]:
    """One track's samples (sorted by frame): where a new tracklet starts after a gap or a jump (a mask), and
    the sample of closest approach of each contact stretch, where one may start too."""
    n = len(frames)
    start = np.zeros(n, bool)
    df = np.diff(frames)
    step = np.linalg.norm(np.diff(xy, axis=0), axis=1) if n > 1 else np.zeros(0)
    start[1:] = (df > max(1, int(round(cfg.gap_s * rate_hz)))) | (step * rate_hz > cfg.jump_mps * np.maximum(df, 1))
    inside = near <= cfg.contact_m
    contacts: list[int] = []
    k = 0
    while k < n:
        if not inside[k]:
            k += 1
            continue
        j = k
        while j + 1 < n and inside[j + 1] and not start[j + 1]:
            j += 1
        low = k + int(np.argmin(near[k:j + 1]))
        if low > 0:
            contacts.append(low)
        k = j + 1
    return start, contacts


def tracklet_ids(samples: pd.DataFrame, rate_hz: float, config: TrackletConfig | None = None,
                 same: Callable[[int, int, int], bool | None] | None = None) -> np.ndarray:
    """A tracklet key per row of ``samples`` (t, x, y, track_id), unique over tracks. ``same(track, other,
    frame)``: True where the appearance shows that a contact with ``other`` at ``frame`` left ``track`` on
    the same person (no cut there; False or None: a cut)."""
    cfg = config or TrackletConfig()
    frame = np.round(samples["t"].to_numpy() * rate_hz).astype(np.int64)
    track = samples["track_id"].to_numpy()
    xy = samples[["x", "y"]].to_numpy(np.float64)
    near, who = _nearest_other(frame, xy, track)
    key = np.zeros(len(samples), np.int64)
    nxt = 0
    for tid in np.unique(track):
        idx = np.flatnonzero(track == tid)
        idx = idx[np.argsort(frame[idx], kind="stable")]
        start, contacts = _cuts(frame[idx], xy[idx], near[idx], cfg, rate_hz)
        for c in contacts:
            if same is None or not same(int(tid), int(who[idx[c]]), int(frame[idx[c]])):
                start[c] = True
        cut = np.cumsum(start)
        key[idx] = nxt + cut
        nxt += int(cut[-1]) + 1
    return key


def _settled(t: np.ndarray, ids: np.ndarray, cfg: TrackletConfig) -> np.ndarray | None:
    """The samples of a tracklet (in time order) to carry its final identity: those from ``back_s`` before the
    final identity was taken on, if it was held at least ``settle_s``; None otherwise."""
    other = np.flatnonzero(ids != ids[-1])
    first = other[-1] + 1 if len(other) else 0
    if not len(other) or t[-1] - t[first] < cfg.settle_s:
        return None
    return np.flatnonzero(t >= t[first] - cfg.back_s)


def _accept(frame: np.ndarray, ids: np.ndarray, final: dict[int, tuple[np.ndarray, int]],
            clash_frac: float) -> np.ndarray:
    """The labels with the candidate tracklet relabels applied. A candidate whose identity is held by another
    track in more than ``clash_frac`` of its frames is left out (until the rest agree); the frames where two
    tracks would still share an identity lose the relabelled samples (label 0: dropped)."""
    todo = dict(final)
    while True:
        new = ids.copy()
        for rows, ident in todo.values():
            new[rows] = ident
        pairs = Counter(zip(frame.tolist(), new.tolist(), strict=True))
        bad = [k for k, (rows, ident) in todo.items()
               if np.mean([pairs[(int(f), ident)] > 1 for f in frame[rows]]) > clash_frac]
        if not bad:
            break
        for k in bad:
            del todo[k]
    for rows, ident in todo.values():
        new[rows[[pairs[(int(f), ident)] > 1 for f in frame[rows]]]] = 0
    return new


def relabel_tracklets(samples: pd.DataFrame, rate_hz: float, config: TrackletConfig | None = None,
                      same: Callable[[int, int, int], bool | None] | None = None) -> pd.DataFrame:
    """``samples`` (t, player_id, x, y, track_id) with every tracklet given its settled final identity
    (``same``: see ``tracklet_ids``)."""
    cfg = config or TrackletConfig()
    if samples.empty:
        return samples
    out = samples.sort_values(["t", "track_id"], ignore_index=True)
    key = tracklet_ids(out, rate_hz, cfg, same)
    t = out["t"].to_numpy()
    ids = out["player_id"].to_numpy()
    order = np.argsort(key, kind="stable")
    final: dict[int, tuple[np.ndarray, int]] = {}
    for idx in np.split(order, np.flatnonzero(np.diff(key[order])) + 1):
        carry = _settled(t[idx], ids[idx], cfg)
        if carry is not None:
            rows = idx[carry]
            rows = rows[ids[rows] != ids[idx[-1]]]
            if len(rows):
                final[int(key[idx[0]])] = (rows, int(ids[idx[-1]]))
    out["player_id"] = _accept(np.round(t * rate_hz).astype(np.int64), ids, final, cfg.clash_frac)
    out = out[out["player_id"] > 0]
    return out.drop_duplicates(["t", "player_id"], keep="first").sort_values(["player_id", "t"], ignore_index=True)
