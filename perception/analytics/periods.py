"""Per-period splits of running whole-game statistics, cut by the game clock.

    splits = PeriodSplits()
    for each frame:
        splits.step(stats, clock_state)      # whole-game PlayerStats (any source) and the clock then
    splits.splits()                          # {(player_id, period): PlayerStats}

A split holds what a player added while his period was in play (from the frame before play began to the
frame where it stopped) (`ClockState.in_play`: from the period's
start until its time is up, stoppages inside it included; never the breaks, the time before the game or
after its end): the difference of the whole-game totals (time, distance, sprint / jog / zone figures,
counts) between the moments play began and ended. Top speed in a split is the peak of the current
(held) speed over the frames in play, and at least a whole-game top speed set in that time. Mean speed
and m/min follow from the split's distance and time; mean position and heatmap are left out.

Whichever engine made the totals, a split boundary is the clock change taken on the live numbers, which
trail the newest frame by the engine's smoothing lag (0.6 s at the defaults).
"""

from __future__ import annotations

from operator import attrgetter

import numpy as np

from perception.analytics.clock import ClockState
from perception.types import PlayerStats

__all__ = ["PeriodSplits", "ADDITIVE"]

ADDITIVE = ("playing_time_s", "distance_m", "sprint_distance_m", "sprint_time_s", "sprint_count", "jog_time_s",
            "accelerations", "decelerations", "hsr_distance_m", "hsr_time_s")
_INTS = ("sprint_count", "accelerations", "decelerations")
_ADDITIVE = attrgetter(*ADDITIVE)


def _raw(s: PlayerStats, zones: tuple[str, ...]) -> tuple:
    """The additive totals of one player as they are (`_vector`'s values before the conversion to float)."""
    zt, zd = s.zone_time_s, s.zone_distance_m
    return (*_ADDITIVE(s), *[zt.get(z, 0.0) for z in zones], *[zd.get(z, 0.0) for z in zones])


def _vector(s: PlayerStats, zones: tuple[str, ...]) -> np.ndarray:
    return np.array(_raw(s, zones), np.float64)


class PeriodSplits:
    """Per-period splits from successive whole-game stats and clock states (see the module docstring)."""

    def __init__(self) -> None:
        self.zones: tuple[str, ...] | None = None
        self.active: int | None = None  # the period in play, or None
        self._base: dict[int, np.ndarray] = {}  # totals when play began (players seen then)
        self._acc: dict[int, dict[int, np.ndarray]] = {}  # period -> player -> added in finished stretches
        self._top: dict[int, dict[int, float]] = {}  # period -> player -> peak current speed in play
        self._top0: dict[int, float] = {}  # whole-game top speed when play began
        self._last: dict[int, PlayerStats] = {}
        self._before: dict[int, tuple[tuple, float]] = {}  # totals of the last frame out of play

    def step(self, stats: dict[int, PlayerStats], clock: ClockState | None) -> None:
        """Feed one frame's whole-game stats (player_id -> PlayerStats) and the clock at that frame."""
        if self.zones is None and stats:
            self.zones = tuple(sorted(next(iter(stats.values())).zone_time_s))
        now = clock.period if clock is not None and clock.in_play else None
        if now != self.active:
            if self.active is not None:
                self._close(stats)
            if now is not None:
                self._open(stats)
            self.active = now
        if now is not None:
            tops = self._top.setdefault(now, {})
            for pid, s in stats.items():
                v = float(s.speed_mps)
                if v > tops.get(pid, 0.0):
                    tops[pid] = v
        else:  # out of play: the totals as play would begin (the interval ending at its first frame is in play)
            zones = self.zones or ()  # kept as they are, made floats only if play begins after this frame
            self._before = {pid: (_raw(s, zones), s.top_speed_mps) for pid, s in stats.items()}
        self._last = stats

    def _open(self, stats: dict[int, PlayerStats]) -> None:
        """Play begins: the base is the totals of the frame before (players new since then start from 0)."""
        self._base = {pid: np.array(raw, np.float64) for pid, (raw, _top) in self._before.items()}
        self._top0 = {pid: float(top) for pid, (_vals, top) in self._before.items()}

    def _close(self, stats: dict[int, PlayerStats]) -> None:
        """Play stops at this frame (its interval is in the closing period; the next play starts from here)."""
        acc = self._acc.setdefault(self.active, {})
        for pid, add in self._added(stats).items():
            acc[pid] = acc.get(pid, 0.0) + add
        self._fold_top(stats, self.active)
        zones = self.zones or ()
        self._before = {pid: (_raw(s, zones), s.top_speed_mps) for pid, s in stats.items()}

    def _added(self, stats: dict[int, PlayerStats]) -> dict[int, np.ndarray]:
        zones = self.zones or ()
        zero = np.zeros(len(ADDITIVE) + 2 * len(zones))
        return {pid: _vector(s, zones) - self._base.get(pid, zero) for pid, s in stats.items()}

    def _fold_top(self, stats: dict[int, PlayerStats], period: int) -> None:
        tops = self._top.setdefault(period, {})
        for pid, s in stats.items():
            if float(s.top_speed_mps) > self._top0.get(pid, 0.0) + 1e-9:  # a whole-game top set in play
                tops[pid] = max(tops.get(pid, 0.0), float(s.top_speed_mps))

    def periods(self) -> list[int]:
        """The periods with a split so far, in order."""
        return sorted(set(self._acc) | ({self.active} if self.active is not None else set()))

    def splits(self) -> dict[tuple[int, int], PlayerStats]:
        """(player_id, period) -> the split so far (new objects; the period in play up to the last frame)."""
        vectors: dict[int, dict[int, np.ndarray]] = {p: dict(v) for p, v in self._acc.items()}
        if self.active is not None:
            self._fold_top(self._last, self.active)
            cur = vectors.setdefault(self.active, {})
            for pid, add in self._added(self._last).items():
                cur[pid] = cur.get(pid, 0.0) + add
        out = {}
        for period, players in vectors.items():
            for pid, vec in players.items():
                if vec[0] <= 0 and pid not in self._top.get(period, {}):
                    continue  # not on the field in that period
                out[(pid, period)] = self._split(pid, period, vec)
        return out

    def _split(self, pid: int, period: int, vec: np.ndarray) -> PlayerStats:
        zones = self.zones or ()
        n = len(ADDITIVE)
        s = PlayerStats(player_id=pid)
        for i, k in enumerate(ADDITIVE):
            setattr(s, k, int(round(vec[i])) if k in _INTS else max(0.0, float(vec[i])))
        s.zone_time_s = {z: max(0.0, float(vec[n + i])) for i, z in enumerate(zones)}
        s.zone_distance_m = {z: max(0.0, float(vec[n + len(zones) + i])) for i, z in enumerate(zones)}
        s.top_speed_mps = float(self._top.get(period, {}).get(pid, 0.0))
        if period == self.active and pid in self._last:
            s.speed_mps = float(self._last[pid].speed_mps)
        s.mean_speed_mps = s.distance_m / s.playing_time_s if s.playing_time_s > 0 else 0.0
        s.metres_per_minute = 60.0 * s.mean_speed_mps
        s.identity_id = int(self._last[pid].identity_id) if pid in self._last else 0
        return s
