"""Tracker swaps of a recording's first seconds, judged afterwards by how each identity looks later.

In a game's first seconds the identity layer's appearance galleries are still cold, so a tracker id swap
at a contact then is not undone: each identity follows its track onto the other player and its recorded
samples before the contact belong to someone else. Once the game is recorded, each identity's later look
is known: the mean of its standardised appearance features from ``cold_s`` on (its **profile**). So, at
every contact of two tracks before ``cold_s`` (the closest approach of a stretch of frames within
``contact_m``), latest first, the two tracks' features in the ``window_s`` before and after it are compared
with the two identities' profiles (cosine). Where, after the contact, each track looks like its own
identity and, before it, each looks like the other's, both by ``margin`` on the sum, the tracker swapped
them there: each track's samples before the contact under its identity are given the other's. Recorded
figures only; the live layer and its identities are untouched.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from perception.identity.looks import swapped_by, with_identities

__all__ = ["ColdStartConfig", "cold_swaps", "contacts", "undo_cold_swaps"]


@dataclass(frozen=True)
class ColdStartConfig:
    cold_s: float = 15.0  # contacts before this are judged; the profiles are made from this on
    contact_m: float = 1.0  # two tracks this near: a contact
    window_s: float = 3.0  # each track's features this long before and after the contact
    margin: float = 0.3  # the swapped reading beats the kept one by this much (sum of two cosines), both sides
    min_features: int = 5  # features a window or a profile needs (fewer: no judgement)

    def __post_init__(self) -> None:
        from perception.errors import ConfigError

        for name in ("cold_s", "contact_m", "window_s", "margin"):
            if not getattr(self, name) > 0:
                raise ConfigError(f"cold_start.{name}", f"must be > 0, got {getattr(self, name)!r}")
        if self.min_features < 1:
            raise ConfigError("cold_start.min_features", f"must be >= 1, got {self.min_features!r}")


@dataclass(frozen=True)
class _Look:
    """Standardised, unit-mean appearance of sets of (frame, track) samples."""

    features: dict[tuple[int, int], np.ndarray]
    mean: np.ndarray
    scale: np.ndarray
    min_features: int

    def of(self, keys) -> np.ndarray | None:
        v = [self.features[k] for k in keys if k in self.features]
        if len(v) < self.min_features:
            return None
        m = ((np.asarray(v, np.float64) - self.mean) / self.scale).mean(axis=0)
        n = float(np.linalg.norm(m))
        return m / n if n > 0 else None


def contacts(frame: np.ndarray, track: np.ndarray, xy: np.ndarray, last: int, contact_m: float) -> list:
    """(frame of closest approach, track a, track b) of every contact before frame ``last``, latest first."""
    near: dict[tuple[int, int], list[tuple[int, float]]] = {}
    early = frame < last
    for f in np.unique(frame[early]):
        sel = np.flatnonzero(frame == f)
        d = np.linalg.norm(xy[sel, None, :] - xy[None, sel, :], axis=2)
        for i, j in zip(*np.nonzero(np.triu(d <= contact_m, 1)), strict=True):
            near.setdefault((int(track[sel[i]]), int(track[sel[j]])), []).append((int(f), float(d[i, j])))
    out = []
    for (a, b), hits in near.items():
        run: list[tuple[int, float]] = []
        for f, d in hits + [(10**12, 0.0)]:
            if run and f - run[-1][0] > 1:
                out.append((min(run, key=lambda h: h[1])[0], a, b))
                run = []
            run.append((f, d))
    return sorted(out, reverse=True)


def _swapped(prof: list, sides: list, margin: float) -> bool:
    """Before the contact the two tracks read swapped, after it kept, each by ``margin`` (None: no judgement)."""
    if any(v is None for v in (*prof, *sides[0], *sides[1])):
        return False

    return swapped_by(prof, *sides[0]) >= margin and -swapped_by(prof, *sides[1]) >= margin


def cold_swaps(samples: pd.DataFrame, features: dict[tuple[int, int], np.ndarray], rate_hz: float,
               config: ColdStartConfig | None = None) -> tuple[np.ndarray, list[tuple[int, int, int]]]:
    """Per sample the identity with the cold-start swaps undone, and the swaps found (frame, track a,
    track b); ``features``: (frame, track id) -> the track's appearance feature of that frame."""
    cfg = config or ColdStartConfig()
    frame = np.round(samples["t"].to_numpy() * rate_hz).astype(np.int64)
    track = samples["track_id"].to_numpy().astype(np.int64)
    ids = samples["player_id"].to_numpy().astype(np.int64).copy()
    if not features or samples.empty:
        return ids, []
    allf = np.asarray(list(features.values()), np.float64)
    look = _Look(features, allf.mean(axis=0), allf.std(axis=0) + 1e-6, cfg.min_features)
    last, win = round(cfg.cold_s * rate_hz), max(1, round(cfg.window_s * rate_hz))
    later = frame >= last
    found = []
    for c, a, b in contacts(frame, track, samples[["x", "y"]].to_numpy(), last, cfg.contact_m):
        at_a, at_b = ids[(frame == c) & (track == a)], ids[(frame == c) & (track == b)]
        x, y = int(at_a[0]), int(at_b[0])
        if x == y or 0 in (x, y):
            continue
        prof = [look.of(zip(frame[later & (ids == i)], track[later & (ids == i)], strict=True)) for i in (x, y)]
        sides = [[look.of((g, t) for g in rng) for t in (a, b)]
                 for rng in (range(c - win, c), range(c + 1, c + 1 + win))]
        if _swapped(prof, sides, cfg.margin):
            before = frame < c
            sel_a, sel_b = before & (track == a) & (ids == x), before & (track == b) & (ids == y)
            ids[sel_a], ids[sel_b] = y, x
            found.append((int(c), a, b))
    return ids, found


def undo_cold_swaps(samples: pd.DataFrame, features: dict[tuple[int, int], np.ndarray], rate_hz: float,
                    config: ColdStartConfig | None = None) -> pd.DataFrame:
    """``samples`` (t, player_id, x, y, track_id) with the cold-start swaps undone (see the module docstring)."""
    ids, _ = cold_swaps(samples, features, rate_hz, config)
    return with_identities(samples, ids)
