"""Batch statistics: gaps, caps, zones, jogging, efforts, periods, teams, errors."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from perception.analytics.batch import batch_stats, samples_from_arrays
from perception.analytics.config import AnalyticsConfig
from perception.errors import DataSourceError

NOSMOOTH = AnalyticsConfig(smoothing="none")


def _run(t, x, y=None, pid=1, **cols):
    y = np.zeros_like(x) if y is None else y
    return pd.DataFrame({"t": t, "player_id": pid, "x": x, "y": y, **cols})


def test_short_gap_is_filled_long_gap_splits():
    t = np.round(np.arange(0, 10.0001, 0.1), 6)
    x = 2.0 * t
    keep = ~((t > 3.0) & (t < 3.35))  # 0.3 s hole: filled on the frame clock (player 2 is always seen)
    other = _run(t, 0.0 * t, pid=2)
    res = batch_stats(pd.concat([_run(t[keep], x[keep]), other]), NOSMOOTH, rate_hz=10.0)
    st = res.players[1]
    assert st.playing_time_s == pytest.approx(10.0)
    assert st.distance_m == pytest.approx(20.0)
    assert res.samples["filled"].sum() == 3
    keep = ~((t > 3.0) & (t < 4.05))  # 1.0 s hole: a new segment, nothing counted across it
    st = batch_stats(pd.concat([_run(t[keep], x[keep]), other]), NOSMOOTH, rate_hz=10.0).players[1]
    assert st.playing_time_s == pytest.approx(10.0 - 1.1)
    assert st.distance_m == pytest.approx(2.0 * (10.0 - 1.1))


def test_a_position_jump_breaks_the_trajectory_and_leaves_top_speed_alone():
    t = np.arange(0, 5.0, 0.1)
    x = np.where(t < 2.5, 0.0, 30.0) + 2.0 * t  # jogging at 2 m/s, then an id swap: 30 m in one frame
    st = batch_stats(_run(t, x), NOSMOOTH).players[1]
    assert st.distance_m == pytest.approx(2.0 * (4.9 - 0.1))  # every interval but the jump
    assert st.top_speed_mps == pytest.approx(2.0) and st.sprint_count == 0
    smooth = batch_stats(_run(t, x), AnalyticsConfig()).players[1]  # Savitzky-Golay: no sprint smeared in
    assert smooth.top_speed_mps == pytest.approx(2.0, abs=0.05)


def test_speed_cap_clips_a_fast_step_below_the_jump_limit():
    t = np.arange(0, 5.0, 0.1)
    x = np.where(t < 2.5, 0.0, 1.25)  # 12.5 m/s for one interval: capped at 12, not a jump (13)
    st = batch_stats(_run(t, x), NOSMOOTH).players[1]
    assert st.distance_m == pytest.approx(12.0 * 0.1)
    assert st.top_speed_mps < 12.0 / 2


def test_current_speed_never_reads_above_top_speed():
    t = np.arange(0, 3.0, 0.1)
    x = np.cumsum(np.where(t < 2.5, 0.2, 0.8))  # 2 m/s, then 8 m/s for the last 0.5 s
    st = batch_stats(_run(t, x), NOSMOOTH).players[1]
    assert st.speed_mps == pytest.approx(st.top_speed_mps)  # the last held 1-s mean is the peak
    assert st.speed_mps == pytest.approx((5 * 2.0 + 5 * 8.0) / 10)


def test_top_speed_is_the_peak_held_speed_and_zero_when_nothing_counted():
    # on the field every other sample only: runs of one counted interval hold 2 m/s (their own speed)
    t = np.round(np.arange(0, 5.0001, 0.1), 6)
    on = (np.arange(len(t)) % 2).astype(bool)
    st = batch_stats(_run(t, 2.0 * t, on_field=on), NOSMOOTH, rate_hz=10.0).players[1]
    assert st.top_speed_mps == pytest.approx(2.0)
    # never on the field: nothing counted, so no top speed (0, not -DBL_MAX or NaN)
    st = batch_stats(_run(t, 2.0 * t, on_field=np.zeros(len(t), bool)), NOSMOOTH, rate_hz=10.0).players[1]
    assert st.top_speed_mps == 0.0 and st.speed_mps == 0.0


def _jump_in(fast: int = 3) -> pd.DataFrame:
    """2 m/s for 5 s, a 1-s hole (a new segment), then ``fast`` steps of 8 m/s (a new track converging onto
    the player) and 2 m/s again for 3 s."""
    t1 = np.round(np.arange(0, 5.0001, 0.1), 6)
    t2 = np.round(np.arange(6.0, 9.0001, 0.1), 6)
    steps = np.where(np.arange(len(t2) - 1) < fast, 0.8, 0.2)
    x2 = 20.0 + np.concatenate([[0.0], np.cumsum(steps)])
    return _run(np.concatenate([t1, t2]), np.concatenate([2.0 * t1, x2]))


def test_a_fast_start_of_a_segment_sets_the_top_speed_only_without_the_full_hold():
    st = batch_stats(_jump_in(), NOSMOOTH, rate_hz=10.0).players[1]
    assert st.top_speed_mps == pytest.approx(8.0)  # the segment's first interval, "held" over 0.1 s
    full = AnalyticsConfig(smoothing="none", top_speed_full_hold=True)
    st = batch_stats(_jump_in(), full, rate_hz=10.0).players[1]
    assert st.top_speed_mps == pytest.approx((3 * 8.0 + 7 * 2.0) / 10)  # the best full 1-s mean
    assert st.distance_m == pytest.approx(batch_stats(_jump_in(), NOSMOOTH, rate_hz=10.0).players[1].distance_m)
    # no run a full second long: no top speed (0), the current speed still shown
    t = np.round(np.arange(0, 0.5001, 0.1), 6)
    st = batch_stats(_run(t, 3.0 * t), full, rate_hz=10.0).players[1]
    assert st.top_speed_mps == 0.0 and st.speed_mps == pytest.approx(3.0)


def test_zones_and_jogging_use_the_configured_bands():
    t = np.arange(0, 20.0001, 0.1)
    v = np.where(t < 10, 0.5, 3.0)  # 10 s at 0.5 m/s then 10 s at 3 m/s
    x = np.concatenate([[0.0], np.cumsum(v[1:] * 0.1)])
    st = batch_stats(_run(t, x), NOSMOOTH).players[1]
    assert st.zone_time_s["0-1"] == pytest.approx(10.0, abs=0.11)
    assert st.zone_time_s["2-4"] == pytest.approx(10.0, abs=0.11)
    assert st.zone_distance_m["2-4"] == pytest.approx(30.0, abs=0.31)
    assert st.jog_time_s == pytest.approx(10.0, abs=0.11)  # paper: jogging < 1 m/s
    st2 = batch_stats(_run(t, x), AnalyticsConfig(smoothing="none", jog_band_mps=(2.0, 4.0))).players[1]
    assert st2.jog_time_s == pytest.approx(10.0, abs=0.11)
    assert st.metres_per_minute == pytest.approx(60 * st.distance_m / st.playing_time_s)


def test_accelerations_need_the_dwell():
    dt = 0.1
    t = np.arange(0, 8.0001, dt)
    v = np.clip(4.0 * (t - 1.0), 0, 6.0)  # 4 m/s^2 for 1.5 s
    v = np.where(t > 5.0, np.clip(6.0 - 4.0 * (t - 5.0), 0, 6), v)  # then -4 m/s^2 for 1.5 s
    x = np.concatenate([[0.0], np.cumsum(v[1:] * dt)])
    st = batch_stats(_run(t, x), NOSMOOTH).players[1]
    assert st.accelerations == 1 and st.decelerations == 1
    st = batch_stats(_run(t, x), AnalyticsConfig(smoothing="none", accel_min_s=2.0)).players[1]
    assert st.accelerations == 0 and st.decelerations == 0


def test_periods_split_and_sum_to_the_total():
    t = np.arange(0, 20.0, 0.1)
    df = _run(t, 3.0 * t, period=np.where(t < 10, 1, 2))
    res = batch_stats(df, NOSMOOTH)
    p1, p2 = res.periods[(1, 1)], res.periods[(1, 2)]
    assert p1.distance_m + p2.distance_m == pytest.approx(res.players[1].distance_m)
    assert res.players[1].playing_time_s == pytest.approx(19.8)  # no interval across the period change
    frame = res.periods_frame()
    assert list(frame["period"]) == [1, 2]


def test_team_aggregates():
    t = np.arange(0, 10.0, 0.1)
    df = pd.concat([_run(t, 2.0 * t, pid=1, team=0), _run(t, 4.0 * t, pid=2, team=0),
                    _run(t, 1.0 * t, pid=3, team=1)])
    teams = batch_stats(df, NOSMOOTH).teams_frame().set_index("team")
    assert teams.loc[0, "players"] == 2
    assert teams.loc[0, "distance_m"] == pytest.approx(6.0 * 9.9)
    assert teams.loc[0, "top_speed_mps"] == pytest.approx(4.0)
    assert teams.loc[1, "metres_per_minute"] == pytest.approx(60.0)


def test_errors_name_the_source():
    with pytest.raises(DataSourceError, match="missing column"):
        batch_stats(pd.DataFrame({"t": [0.0], "x": [0.0]}), source="my.csv")
    with pytest.raises(DataSourceError, match="sample rate"):
        batch_stats(_run(np.array([1.0]), np.array([0.0])))
    with pytest.raises(DataSourceError, match="shape"):
        samples_from_arrays([0.0, 0.1], [1], [0.0, 1.0], [0.0, 0.0])
