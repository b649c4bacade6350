"""The live stats engine's and the period splits' numbers pinned, frame by frame, on a recorded walkers game.

The game goes through every path of `StatsEngine.step`: players missing for a few frames (filled on the
frame clock), gone longer than the gap (segments end), jumps, off-field samples, a new period, and a game clock
in and out of play for `PeriodSplits` (with the runner's no-clock stretch before it). The digests were taken
with the engine before its per-frame work was made cheaper; a change in any float fails here.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, fields, replace

import numpy as np

from perception.analytics.config import AnalyticsConfig
from perception.analytics.engine import StatsEngine, TrackFrame
from perception.analytics.periods import PeriodSplits
from server.livestats import engine_for
from server.source import SimulatedSource
from server.walkers import SimulatedWalkers

ENGINE_DIGEST = "6ec99d923293d1562dcc864717ec0b3ff96b79cefa8cbf1926f2a352756b7874"
SPLITS_DIGEST = "be11276c5944e02e6ab0b7eac9bac66430ca52f46855b33a7d0729c69bfe84d7"


@dataclass
class _Clock:
    period: int
    in_play: bool


def _game(frames: int = 700, seed: int = 5):
    """(TrackFrame, clock or None) of a walkers game with dropouts, gaps, jumps and a second period."""
    walk = SimulatedWalkers(12, seed=seed)
    rng = np.random.default_rng(seed)
    gone: dict[int, int] = {}
    for k in range(frames):
        ids, xy, _v, _j = walk.step(0.1)
        for pid in ids[rng.uniform(size=len(ids)) < 0.02].tolist():
            gone[pid] = k + int(rng.choice([2, 3, 25]))  # a short dropout, or longer than the gap
        keep = np.array([gone.get(int(p), -1) <= k for p in ids])
        xy = xy.copy()
        if k % 97 == 13:
            xy[0] += 9.0  # a jump: the segment ends
        on = np.abs(xy[:, 0]) < 12.5  # the ends count as off the field
        period = 1 if k < 400 else 2
        clock = None if k < 60 else _Clock(period, not (330 <= k < 420 or 600 <= k < 640))
        yield TrackFrame(k * 0.1, ids[keep], xy[keep], on[keep], period), clock


def _update(h, stats: dict) -> None:
    for pid in sorted(stats, key=str):
        s = stats[pid]
        for f in fields(s):
            v = getattr(s, f.name)
            if isinstance(v, np.ndarray):
                h.update(np.ascontiguousarray(v, np.float64).tobytes())
            elif isinstance(v, dict):
                h.update(repr(sorted(v.items())).encode())
            else:
                h.update(repr(v).encode())


def _digests() -> tuple[str, str]:
    engine = StatsEngine(AnalyticsConfig(), field_size=(28, 15))
    splits = PeriodSplits()
    he, hs = hashlib.sha256(), hashlib.sha256()
    for k, (tf, clock) in enumerate(_game()):
        stats = engine.step(tf)
        _update(he, stats)
        splits.step(stats, clock)
        if k % 10 == 0 and clock is not None:
            _update(hs, splits.splits())
    _update(he, engine.flush())
    _update(he, engine.period_stats())
    src = SimulatedSource(players=10, seconds=1e6, backend="walkers", rate_hz=10)  # the stream's Tracks path
    # the built-in config (the basketball preset's own smoothing, order 5 since session 23, is not what was pinned)
    live = engine_for(replace(src.info, analytics=AnalyticsConfig()))
    for _k, st in zip(range(300), src.states(), strict=False):
        _update(he, live.step(st.tracks))
    return he.hexdigest(), hs.hexdigest()


def test_engine_and_splits_keep_their_numbers():
    engine, splits = _digests()
    assert engine == ENGINE_DIGEST
    assert splits == SPLITS_DIGEST
