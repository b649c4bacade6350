"""Dashboard analysis: settings -> AnalyticsConfig, the incremental engine equals a fresh one, tables."""

from __future__ import annotations

import numpy as np
import pytest

from dashboard.analysis import Analysis, Settings, speed_series, team_heatmap
from dashboard.history import PositionHistory
from dashboard.tables import comparison_table, player_table
from perception.analytics.engine import StatsEngine
from perception.errors import ConfigError


def _game(frames: int = 200, seed: int = 3) -> PositionHistory:
    """Three players: one sprinting back and forth at ~7 m/s, one jogging, one walking (10 Hz)."""
    rng = np.random.default_rng(seed)
    h = PositionHistory((28.0, 15.0))
    for k in range(frames):
        t = k / 10
        xy = [[12 * np.sin(t * 7 / 12), 0.0], [3 * np.sin(t / 2), 2.0], [0.05 * t, -3.0]]
        h.append(1_000_000 + k * 100_000, k, [7, 8, 9], np.asarray(xy) + rng.normal(0, 0.02, (3, 2)))
    return h


def _fresh(h: PositionHistory, s: Settings, upto=None) -> dict:
    eng = StatsEngine(s.config(), field_size=h.court_size, rate_hz=10.0)
    for tf in h.track_frames(upto=upto, period_s=s.period_s):
        eng.step(tf)
    return eng.stats()


def _same(a: dict, b: dict) -> None:
    assert sorted(a) == sorted(b)
    for pid in a:
        for f in ("distance_m", "sprint_time_s", "sprint_count", "jog_time_s", "top_speed_mps", "playing_time_s"):
            assert getattr(a[pid], f) == pytest.approx(getattr(b[pid], f), abs=1e-9)
        np.testing.assert_allclose(a[pid].heatmap, b[pid].heatmap)


def test_incremental_updates_equal_one_fresh_engine_and_settings_rebuild():
    h = _game()
    an = Analysis(10.0)
    s = Settings()
    an.update(h, s, upto=50)
    an.update(h, s, upto=120)
    _same(an.update(h, s), _fresh(h, s))
    assert an.rebuilds == 1
    low = Settings(sprint_mps=1.2, dwell_s=0.5)
    got = an.update(h, low)
    assert an.rebuilds == 2
    _same(got, _fresh(h, low))
    assert got[8].sprint_time_s > 0 and got[9].sprint_time_s == 0  # the jogger (peak 1.5 m/s) sprints at 1.2
    _same(an.update(h, low, upto=80), _fresh(h, low, upto=80))  # scrub backwards: rebuilt


def test_settings_validate_and_recompute_zones_heatmap_and_periods():
    with pytest.raises(ConfigError, match="zone_edges"):
        Settings(zone_edges_mps=(1.0, 2.0)).config()
    with pytest.raises(ConfigError, match="zone_edges"):
        Settings.parse_edges("0, one")
    assert Settings.parse_edges("0, 2; 5") == (0.0, 2.0, 5.0)
    h = _game()
    s = Settings(zone_edges_mps=(0.0, 3.0), heatmap_bin_m=2.0, period_s=10.0)
    an = Analysis(10.0)
    st = an.update(h, s)
    assert set(st[7].zone_time_s) == {"0-3", "3+"} and st[7].heatmap.shape == (14, 8)
    per = an.periods({7: 0, 8: 0, 9: 1})
    assert sorted(per["period"].unique()) == [1, 2] and len(per) == 6


def test_tables_series_and_team_heatmap():
    h = _game()
    an = Analysis(10.0)
    st = an.update(h, Settings())
    df = player_table(st, {7: {"team": 0, "number": 23, "name": "A"}})
    assert df["player"].tolist() == [7, 8, 9] and df.loc[0, "number"] == 23 and df.loc[1, "team"] == -1
    assert df.loc[0, "distance_m"] == pytest.approx(st[7].distance_m)
    cmp = comparison_table(st, [7, 9])
    assert list(cmp.columns) == ["player 7", "player 9"] and cmp.loc["sprints", "player 7"] == st[7].sprint_count
    assert cmp.loc["top km/h (peak 1-s)", "player 7"] == pytest.approx(3.6 * st[7].top_speed_mps)
    ser = speed_series(h, Settings(), [7], window_s=5.0)
    assert set(ser["player_id"]) == {7} and ser["t"].min() >= 14.9 - 1e-9 and ser["speed"].max() > 5.0
    hm = team_heatmap(st, [7, 8])
    np.testing.assert_allclose(hm, st[7].heatmap + st[8].heatmap)
    assert team_heatmap(st, [42]) is None
