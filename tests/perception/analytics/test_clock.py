"""The game clock (periods, stoppages, the end) and the per-period splits it cuts."""

from __future__ import annotations

import pytest

from perception.analytics.clock import GameClock, format_clock, period_label, preset_for
from perception.analytics.periods import PeriodSplits
from perception.errors import ProtocolError
from perception.io import wire
from perception.types import PlayerStats

S = 1_000_000  # one second in µs
T0 = 1_765_500_000 * S


def test_auto_clock_runs_through_every_period_and_ends():
    clock = GameClock(preset_for("basketball", periods=4, period_minutes=1.0), "auto")
    first = clock.update(T0)
    assert first.running and first.in_play and first.period == 1 and first.clock_s == 60.0
    assert clock.update(T0 + 15 * S).clock_s == pytest.approx(45.0)
    mid = clock.update(T0 + 150 * S)  # 2.5 periods in: the third quarter, 30 s played
    assert mid.period == 3 and mid.elapsed_s == pytest.approx(30.0) and mid.in_play
    end = clock.update(T0 + 300 * S)
    assert end.ended and not end.running and not end.in_play and end.period == 4 and end.phase == "ended"
    assert clock.update(T0 + 10 * S).ended  # time going back is taken as the last time


def test_manual_clock_stoppages_breaks_and_commands():
    clock = GameClock(preset_for("basketball", period_minutes=10.0), "manual")
    assert clock.update(T0).phase == "pre" and not clock.state().running
    clock.command("start")
    clock.update(T0 + 100 * S)
    stopped = clock.command("stop")
    assert stopped.elapsed_s == pytest.approx(100.0) and not stopped.running and stopped.in_play
    assert clock.update(T0 + 200 * S).elapsed_s == pytest.approx(100.0)  # stopped: no time passes
    clock.command("start")
    over = clock.update(T0 + 800 * S)  # 600 s played: the quarter's time is up, a break
    assert over.elapsed_s == 600.0 and not over.running and over.phase == "break" and over.clock_s == 0.0
    with pytest.raises(ValueError, match="set the next period"):
        clock.command("start")
    clock.command("period", "2")
    assert clock.command("set", "312.5").clock_s == pytest.approx(312.5)
    clock.command("start")
    assert clock.update(T0 + 810 * S).clock_s == pytest.approx(302.5)
    ended = clock.command("end")
    assert ended.ended and ended.phase == "ended" and not ended.running
    with pytest.raises(ValueError, match="ended"):
        clock.command("start")
    for name, value, match in (("period", "0", "n: a period"), ("period", "x", "n: a number"),
                               ("set", "700", "seconds: "), ("jump", None, "unknown clock command")):
        with pytest.raises(ValueError, match=match):
            clock.command(name, value)


def test_football_counts_up_from_the_half():
    clock = GameClock(preset_for("football"), "manual")
    clock.update(T0)
    clock.command("period", 2)
    state = clock.command("set", 45 * 60 + 12)
    assert not state.counts_down and state.offset_s == 2700 and state.elapsed_s == pytest.approx(12.0)
    assert format_clock(state.clock_s) == "45:12" and period_label(2, 2, "football") == "H2"
    assert period_label(5, 4, "basketball") == "OT1" and period_label(3, 4, "basketball") == "Q3"
    with pytest.raises(ValueError, match="--period-minutes"):
        preset_for("football", period_minutes=0)
    with pytest.raises(ValueError, match="--sport"):
        preset_for("curling")


def _stats(pid: int, t: float, d: float, v: float, top: float) -> PlayerStats:
    return PlayerStats(pid, playing_time_s=t, distance_m=d, speed_mps=v, top_speed_mps=top, sprint_count=int(d // 50),
                       zone_time_s={"0-1": t / 2, "1+": t / 2}, zone_distance_m={"0-1": d / 4, "1+": 3 * d / 4})


def test_period_splits_leave_the_breaks_out():
    clock = GameClock(preset_for("basketball", periods=2, period_minutes=1.0), "manual")
    splits = PeriodSplits()
    clock.update(T0)
    splits.step({1: _stats(1, 0, 0, 0, 0)}, clock.state())  # before the start: nothing counts
    clock.command("start")
    for k in range(1, 61):  # quarter 1: 1 m/s for 60 s (a peak of 6 m/s at 30 s)
        v = 6.0 if k == 30 else 1.0
        splits.step({1: _stats(1, k, k, v, 6.0 if k >= 30 else 1.0)}, clock.update(T0 + k * S))
    assert clock.state().phase == "break"
    for k in range(61, 91):  # the break: 30 s walking, counted in the totals but in no period
        splits.step({1: _stats(1, k, k, 1.0, 6.0)}, clock.update(T0 + k * S))
    clock.command("period", 2)
    clock.command("start")
    for k in range(91, 121):  # quarter 2, 30 s at 2 m/s (a peak of 3 m/s)
        d = 90 + 2 * (k - 90)
        splits.step({1: _stats(1, k, d, 3.0 if k == 100 else 2.0, 6.0)}, clock.update(T0 + k * S))
    out = splits.splits()
    q1, q2 = out[(1, 1)], out[(1, 2)]
    assert q1.playing_time_s == pytest.approx(60) and q1.distance_m == pytest.approx(60)
    assert q1.top_speed_mps == pytest.approx(6.0) and q1.zone_distance_m["1+"] == pytest.approx(45)
    assert q2.playing_time_s == pytest.approx(30) and q2.distance_m == pytest.approx(60)
    assert q2.top_speed_mps == pytest.approx(3.0) and q2.speed_mps == pytest.approx(2.0)
    assert q2.mean_speed_mps == pytest.approx(2.0) and splits.periods() == [1, 2]


def test_period_splits_when_one_period_follows_another_at_once():
    clock = GameClock(preset_for("basketball", periods=2, period_minutes=1.0), "auto")
    splits = PeriodSplits()
    for k in range(0, 121):  # auto: quarter 2 begins the frame quarter 1 ends
        splits.step({1: _stats(1, k, 2 * k, 2.0, 2.0)}, clock.update(T0 + k * S))
    out = splits.splits()
    assert out[(1, 1)].distance_m == pytest.approx(120) and out[(1, 2)].distance_m == pytest.approx(120)
    assert clock.state().ended


def test_clock_on_the_wire_round_trip_and_bad_values():
    clock = GameClock(preset_for("basketball"), "auto")
    state = clock.update(T0 + 5 * S)
    msg = wire.encode_stats({1: _stats(1, 1, 1, 1, 1)}, 7, clock=state)
    env = wire.unpack(wire.pack(msg, capture_time_us=T0 + 5 * S))
    back = wire.decode_clock(env.stats, env.capture_time_us)
    assert back == state
    assert wire.decode_clock(wire.encode_stats({}, 1)) is None  # no clock (a v4 writer): None
    msg.clock.period = 0
    with pytest.raises(ProtocolError, match="stats.clock.period"):
        wire.decode_clock(msg)
    msg.clock.period, msg.clock.elapsed_s = 1, float("nan")
    with pytest.raises(ProtocolError, match="stats.clock"):
        wire.decode_clock(msg)


def test_bench_clock_measures_bytes_and_split_cost():
    from server.bench_clock import measure_bytes, measure_splits

    b = measure_bytes(4)
    assert 10 < b["clock_bytes"] < 60 and b["stats_with_clock_bytes"] == b["stats_bytes"] + b["clock_bytes"]
    s = measure_splits(4, 400)
    assert s["periods"] == [1, 2, 3, 4] and s["split_step_us"] > 0
