"""Dashboard analytics: the user's settings, an incremental `StatsEngine` over the position history,
per-player speed series, heatmaps and per-period splits (the tables are in `dashboard.tables`).

Every number comes from `perception.analytics`: the table and splits from `StatsEngine` fed the
history frame by frame (only new frames on each refresh; a settings change rebuilds the engine and
replays the whole history), speed series from `batch_stats` on a window of the history.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from dashboard.history import PositionHistory
from perception.analytics.batch import batch_stats
from perception.analytics.config import AnalyticsConfig
from perception.analytics.engine import StatsEngine
from perception.analytics.tables import periods_frame
from perception.errors import ConfigError
from perception.types import PlayerStats

__all__ = ["Settings", "Analysis", "speed_series", "team_heatmap"]

@dataclass(frozen=True)
class Settings:
    """What the coach can change; every change recomputes everything.

    Attributes:
        sprint_mps: sprint threshold (speed above it).
        jog_lo_mps, jog_hi_mps: the jog band (lo <= v < hi).
        dwell_s: minimum time above the sprint threshold for a sprint to count.
        zone_edges_mps: lower edges of the speed zones (start at 0, increasing; last zone open).
        heatmap_bin_m: heatmap bin size.
        period_s: > 0 splits the game into periods of this length; 0 = one period.
    """

    sprint_mps: float = 6.0
    jog_lo_mps: float = 0.0
    jog_hi_mps: float = 1.0
    dwell_s: float = 1.0
    zone_edges_mps: tuple[float, ...] = (0.0, 1.0, 2.0, 4.0, 5.5, 7.0)
    heatmap_bin_m: float = 1.0
    period_s: float = 0.0
    base: AnalyticsConfig = field(default_factory=AnalyticsConfig, compare=False, hash=False)

    def config(self) -> AnalyticsConfig:
        """The `AnalyticsConfig` of these settings.

        Raises:
            ConfigError: a value is out of range (names the ``analytics.<field>``).
        """
        if self.period_s < 0:
            raise ConfigError("dashboard.period_s", f"must be >= 0, got {self.period_s!r}")
        b = self.base
        return AnalyticsConfig(
            smoothing=b.smoothing, window_s=b.window_s, savgol_order=b.savgol_order, rate_hz=b.rate_hz,
            max_gap_s=b.max_gap_s, speed_cap_mps=b.speed_cap_mps, sprint_mps=float(self.sprint_mps),
            sprint_min_s=float(self.dwell_s), jog_band_mps=(float(self.jog_lo_mps), float(self.jog_hi_mps)),
            top_speed_hold_s=b.top_speed_hold_s, top_speed_rule=b.top_speed_rule, accel_mps2=b.accel_mps2,
            accel_min_s=b.accel_min_s, zone_edges_mps=tuple(float(v) for v in self.zone_edges_mps),
            heatmap_bin_m=float(self.heatmap_bin_m))

    @classmethod
    def from_config(cls, cfg: AnalyticsConfig) -> Settings:
        """The settings of an `AnalyticsConfig`'s thresholds (a sport's preset)."""
        lo, hi = cfg.jog_band_mps
        return cls(sprint_mps=float(cfg.sprint_mps), jog_lo_mps=float(lo), jog_hi_mps=float(hi),
                   dwell_s=float(cfg.sprint_min_s), zone_edges_mps=tuple(float(e) for e in cfg.zone_edges_mps),
                   heatmap_bin_m=float(cfg.heatmap_bin_m))

    @staticmethod
    def parse_edges(text: str) -> tuple[float, ...]:
        """Zone edges from "0, 1, 2, 4, 5.5, 7".

        Raises:
            ConfigError: not a comma-separated list of numbers.
        """
        try:
            return tuple(float(v) for v in text.replace(";", ",").split(",") if v.strip())
        except ValueError:
            raise ConfigError("dashboard.zone_edges_mps", f"not a list of numbers: {text!r}") from None


class Analysis:
    """A `StatsEngine` kept in step with a `PositionHistory` (one per dashboard session).

    Args:
        rate_hz: the stream's frame rate.
    """

    def __init__(self, rate_hz: float = 10.0):
        self.rate_hz = float(rate_hz)
        self.engine: StatsEngine | None = None
        self.settings: Settings | None = None
        self.fed = 0  # records of the history fed so far
        self.generation = -1
        self.rebuilds = 0
        self.lock = threading.RLock()  # sessions sharing one Analysis (live mode) update it in turn

    def update(self, history: PositionHistory, settings: Settings, upto: int | None = None) -> dict[int, PlayerStats]:
        """Feed the records not yet fed (rebuild on new settings, a new history or a scrub backwards).

        Args:
            history: the position history.
            settings: the current settings.
            upto: use the first ``upto`` records only (recorded mode's scrubber); None = all.
        Returns:
            player_id -> PlayerStats (running; they trail the newest frame by the engine's lag).
        Raises:
            ConfigError: invalid settings.
        """
        with self.lock:
            n = len(history) if upto is None else min(int(upto), len(history))
            if self.needs_rebuild(history, settings, upto):
                self.engine = StatsEngine(settings.config(), field_size=history.court_size, rate_hz=self.rate_hz)
                self.settings, self.generation, self.fed = settings, history.generation, 0
                self.rebuilds += 1
            for tf in history.track_frames(upto=n, start=self.fed, period_s=settings.period_s):
                self.engine.step(tf)
            self.fed = n
            return self.engine.stats()

    def needs_rebuild(self, history: PositionHistory, settings: Settings, upto: int | None = None) -> bool:
        """Whether the next `update` replays the whole history (new settings, a new game, a scrub back)."""
        n = len(history) if upto is None else min(int(upto), len(history))
        return (self.engine is None or settings != self.settings or history.generation != self.generation
                or n < self.fed)

    def stats(self) -> dict[int, PlayerStats]:
        return {} if self.engine is None else self.engine.stats()

    def period_stats(self) -> dict[tuple[int, int], PlayerStats]:
        """(player_id, period) -> the engine's split (period 0: out of play on a clocked stream)."""
        return {} if self.engine is None else self.engine.period_stats()

    def periods(self, teams: dict[int, int] | None = None) -> pd.DataFrame:
        """Per-period splits, one row per (player, period)."""
        return periods_frame(self.engine.period_stats(), teams) if self.engine is not None else pd.DataFrame()


def speed_series(history: PositionHistory, settings: Settings, players: list[int] | None = None,
                 window_s: float | None = 120.0, upto: int | None = None, rate_hz: float = 10.0,
                 period: int | None = None) -> pd.DataFrame:
    """Smoothed speed over time per player (`batch_stats` samples over the last ``window_s``; of the game
    clock's ``period`` only when given).

    Returns:
        Columns t (seconds since the first record), player_id, speed (m/s), x, y; empty when no data.
    """
    frames = history.frames(upto)
    chosen = frames if period is None else [r for r in frames if r.period == period]
    if len(chosen) < 2:
        return pd.DataFrame(columns=["t", "player_id", "speed", "x", "y"])
    t_last = (chosen[-1].t_us - frames[0].t_us) / 1e6
    since = None if window_s is None else max(0.0, t_last - window_s)
    cols = history.samples(upto=upto, since_s=since, period=period)
    if players is not None:
        keep = np.isin(cols["player_id"], np.asarray(players, np.int64))
        cols = {k: v[keep] for k, v in cols.items()}
    if len(np.unique(cols["t"])) < 2:
        return pd.DataFrame(columns=["t", "player_id", "speed", "x", "y"])
    res = batch_stats(pd.DataFrame(cols), settings.config(), field_size=history.court_size, rate_hz=rate_hz,
                      source="dashboard history")
    return res.samples[["t", "player_id", "speed", "x", "y"]]


def team_heatmap(stats: dict[int, PlayerStats], players: list[int]) -> np.ndarray | None:
    """The summed heatmap (seconds per bin) of ``players``; None when none has one."""
    maps = [stats[p].heatmap for p in players if p in stats and stats[p].heatmap is not None]
    return np.sum(maps, axis=0) if maps else None
