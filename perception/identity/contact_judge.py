"""Tracker swaps at any contact of a recorded game, judged by the whole game's look of each identity.

``perception.identity.cold_start`` judges the contacts of a game's first seconds by each identity's later
look. A tracker id swap later in the game that the identity layer never undoes leaves the same mark: each
identity follows its track onto the other player from the contact on (or, read from the other end, before it).
Once the game is recorded, each identity's look over the whole game is known. So, at every contact of two
tracks (the closest approach of a stretch of frames within ``contact_m``; of the same two tracks' contacts, the
first of those within ``window_s`` of each other), in time order, each identity's
**profile** is the mean of its standardised appearance features over the game with the ``exclude_s`` either
side of the contact left out, and the two tracks' features in the ``window_s`` before and after it (their
samples under the identity each holds at the contact) are compared with the two profiles (cosine). Where one side reads swapped (each track like the other's identity)
and the other side reads kept, each by ``margin`` on the sum, the tracker swapped them there and the profiles
tell which side is wrong: the two tracks' samples under their identities on the swapped side (back to each
track's start, or on to its end, but not past the two tracks' previous or next contact more than
``rejoin_s`` away, where the tracker may have swapped them back, nor past the first ``follow_s`` step, going
away from the contact, whose look reads as the track's own identity) exchange their identities. Each undo updates the profiles of the contacts
after it. Recorded figures only; the live layer and its identities are untouched.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from perception.identity.cold_start import contacts
from perception.identity.looks import standardised, swapped_by, unit_mean, with_identities

__all__ = ["ContactJudgeConfig", "JudgedSwap", "judge_contacts", "undo_contact_swaps"]


@dataclass(frozen=True)
class ContactJudgeConfig:
    contact_m: float = 1.0  # two tracks this near: a contact
    window_s: float = 3.0  # each track's features this long before and after the contact
    exclude_s: float = 5.0  # an identity's profile leaves out its samples this near the contact
    margin: float = 0.3  # the swapped reading beats the kept one by this much (sum of two cosines), both sides
    min_features: int = 5  # features a window or a profile needs (fewer: no judgement)
    rejoin_s: float = 1.0  # the two tracks' next (previous) contact later (earlier) than this bounds the undo
    follow_s: float = 1.0  # the undo goes on in steps this long while the track reads swapped (0: to the bound)

    def __post_init__(self) -> None:
        from perception.errors import ConfigError

        for name in ("contact_m", "window_s", "margin", "rejoin_s"):
            if not getattr(self, name) > 0:
                raise ConfigError(f"contact_judge.{name}", f"must be > 0, got {getattr(self, name)!r}")
        if not self.follow_s >= 0:
            raise ConfigError("contact_judge.follow_s", f"must be >= 0, got {self.follow_s!r}")
        if not self.exclude_s >= 0:
            raise ConfigError("contact_judge.exclude_s", f"must be >= 0, got {self.exclude_s!r}")
        if self.min_features < 1:
            raise ConfigError("contact_judge.min_features", f"must be >= 1, got {self.min_features!r}")


@dataclass(frozen=True)
class JudgedSwap:
    """Tracks ``track_a`` and ``track_b`` swapped at ``frame``; their samples ``side`` ("before" / "after")
    of it exchanged identities ``ident_a`` and ``ident_b``; ``score``: the smaller of the two sides' margins."""

    frame: int
    track_a: int
    track_b: int
    ident_a: int
    ident_b: int
    side: str
    score: float


def _judged(every: list[tuple[int, int, int]], win: int) -> list[tuple[int, int, int]]:
    """The contacts to judge, in time order: of the same two tracks' contacts, none within ``win`` frames of
    the last one judged (their windows would overlap: one contact, broken by a missed frame)."""
    out, last = [], {}
    for c, a, b in every:
        pair = (min(a, b), max(a, b))
        if c - last.get(pair, -(10**12)) > win:
            last[pair] = c
            out.append((c, a, b))
    return out


def _bounds(every: list[tuple[int, int, int]], c: int, a: int, b: int, rejoin: int) -> tuple[int, int]:
    """The frames of tracks a and b's contacts before ``c - rejoin`` and after ``c + rejoin`` nearest to it
    (where the tracker may have swapped them back; none: the recording's ends)."""
    pair = {a, b}
    same = [c2 for c2, a2, b2 in every if {a2, b2} == pair]
    return (max((c2 for c2 in same if c2 < c - rejoin), default=-(10**12)),
            min((c2 for c2 in same if c2 > c + rejoin), default=10**12))


def _while_swapped(z: np.ndarray, has: np.ndarray, frame: np.ndarray, sel: np.ndarray, prof: list, c: int,
                   side: str, step: int, min_features: int) -> np.ndarray:
    """``sel`` (one track's samples under its identity on the swapped side of contact ``c``) cut where, going
    away from the contact in steps of ``step`` frames, a step's look first reads as its own identity (``prof[0]``)
    rather than the other (``prof[1]``); a step with too few features goes on."""
    if not sel.any():
        return sel
    f = frame[sel]
    far = int(f.max() - c) if side == "after" else int(c - f.min())
    for k in range(0, far + 1, step):
        lo, hi = (c + 1 + k, c + 1 + k + step) if side == "after" else (c - k - step, c - k)
        v = unit_mean(z, sel & (frame >= lo) & (frame < hi), min_features)
        if v is not None and float(v @ prof[1]) <= float(v @ prof[0]):
            return sel & ((frame < lo) if side == "after" else (frame >= hi))
    return sel


def judge_contacts(samples: pd.DataFrame, features: dict[tuple[int, int], np.ndarray], rate_hz: float,
                   config: ContactJudgeConfig | None = None) -> tuple[np.ndarray, list[JudgedSwap]]:
    """Per sample of ``samples`` (t, player_id, x, y, track_id) the identity with the contact swaps undone, and
    the swaps found; ``features``: (frame, track id) -> the track's appearance feature of that frame."""
    cfg = config or ContactJudgeConfig()
    frame = np.round(samples["t"].to_numpy() * rate_hz).astype(np.int64)
    track = samples["track_id"].to_numpy().astype(np.int64)
    ids = samples["player_id"].to_numpy().astype(np.int64).copy()
    if not features or samples.empty:
        return ids, []
    z, has = standardised(features, frame, track)
    win, ex = max(1, round(cfg.window_s * rate_hz)), round(cfg.exclude_s * rate_hz)
    rejoin, follow = round(cfg.rejoin_s * rate_hz), round(cfg.follow_s * rate_hz)
    found: list[JudgedSwap] = []
    xy = samples[["x", "y"]].to_numpy()
    every = sorted(contacts(frame, track, xy, int(frame.max()) + 1, cfg.contact_m))
    for c, a, b in _judged(every, win):
        at_a, at_b = ids[(frame == c) & (track == a)], ids[(frame == c) & (track == b)]
        x, y = int(at_a[0]), int(at_b[0])
        if x == y or 0 in (x, y):
            continue
        away = has & (np.abs(frame - c) > ex)
        prof = [unit_mean(z, away & (ids == i), cfg.min_features) for i in (x, y)]
        before, after = (frame >= c - win) & (frame < c), (frame > c) & (frame <= c + win)
        sides = [[unit_mean(z, has & rng & (track == t) & (ids == i), cfg.min_features) for t, i in ((a, x), (b, y))]
                 for rng in (before, after)]
        if any(v is None for v in (*prof, *sides[0], *sides[1])):
            continue
        s0, s1 = swapped_by(prof, *sides[0]), swapped_by(prof, *sides[1])
        lo, hi = _bounds(every, c, a, b, rejoin)
        if s0 >= cfg.margin and -s1 >= cfg.margin:
            side, on, score = "before", (frame < c) & (frame > lo), min(s0, -s1)
        elif s1 >= cfg.margin and -s0 >= cfg.margin:
            side, on, score = "after", (frame > c) & (frame < hi), min(s1, -s0)
        else:
            continue
        sel_a, sel_b = on & (track == a) & (ids == x), on & (track == b) & (ids == y)
        if follow:
            sel_a = _while_swapped(z, has, frame, sel_a, prof, c, side, follow, cfg.min_features)
            sel_b = _while_swapped(z, has, frame, sel_b, prof[::-1], c, side, follow, cfg.min_features)
        ids[sel_a], ids[sel_b] = y, x
        found.append(JudgedSwap(int(c), a, b, x, y, side, round(score, 3)))
    return ids, found


def undo_contact_swaps(samples: pd.DataFrame, features: dict[tuple[int, int], np.ndarray], rate_hz: float,
                       config: ContactJudgeConfig | None = None) -> tuple[pd.DataFrame, list[JudgedSwap]]:
    """``samples`` with the contact swaps undone (see the module docstring), and the swaps."""
    ids, found = judge_contacts(samples, features, rate_hz, config)
    return with_identities(samples, ids), found
