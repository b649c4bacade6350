"""End to end on a few seconds of the procedural basketball game (the full runs: docs/bench/history/analytics.md)."""

import json

import numpy as np
import pandas as pd
import pytest

from perception.analytics.batch import batch_stats
from perception.analytics.config import AnalyticsConfig
from perception.tools.analytics.e2e import run_e2e


def test_a_short_procedural_game_through_detection_tracking_and_identities():
    res = run_e2e("procedural", seconds=4.0, seed=3, encoder="none")
    out = res.to_json()
    json.dumps(out, allow_nan=False)
    assert res.people == 10 and res.identities == 10 and res.frames == 40
    s = res.summary
    assert s["outfield_players"] == 10 and s["measured"] == 10 and s["split"] == 0
    assert s["top_speed_err_mps_max"] < 0.5  # 4 s: the tracks' first frames weigh; the 60 s figures are tighter
    assert s["distance_err_pct_mean"] < 10.0
    assert s["swap_back_samples"] >= 0 and s["apart_samples"] >= 0


def test_a_10m_jump_in_one_frame_leaves_batch_top_speed_alone():
    t = np.arange(0, 20.0, 0.1)
    x = 4.0 * t
    df = pd.DataFrame({"t": t, "player_id": 1, "x": x, "y": 0.0})
    base = batch_stats(df, AnalyticsConfig(), rate_hz=10.0).players[1]
    df.loc[df["t"] >= 10.0 - 1e-9, "x"] += 10.0  # 10 m in one frame (0.1 s)
    st = batch_stats(df, AnalyticsConfig(), rate_hz=10.0).players[1]
    assert st.top_speed_mps == pytest.approx(base.top_speed_mps, abs=0.02)
    assert st.sprint_count == base.sprint_count == 0


def test_a_miss_with_its_player_off_the_court_in_a_gap_is_named():
    from perception.tools.analytics.e2e import _summary

    def row(pid, err, hidden):
        return {"player_id": pid, "team": 0, "role": "", "identities": [pid], "distance_err_pct": err,
                "top_speed_err_mps": 0.1, "distance_m": 100.0, "gaps": {"hidden_s": hidden}}

    s = _summary([row(1, 0.5, 6.0), row(2, -10.0, 6.6), row(3, 4.0, 0.2)], 2.0, 0.3)
    assert s["within_goal"] == 1 and s["misses_off_court"] == [2]


def test_the_full_hold_is_on_by_default_and_off_with_its_flag():
    import argparse

    from perception.tools.analytics.e2e import add_arguments

    parser = argparse.ArgumentParser()
    add_arguments(parser)
    assert parser.parse_args([]).no_full_hold is False
    assert parser.parse_args(["--no-full-hold"]).no_full_hold is True
    assert "--no-full-hold" in parser.format_help()


def test_stats_e2e_names_a_negative_refollow_before_any_work(capsys):
    from perception.cli import main

    assert main(["eval", "stats-e2e", "--refollow-s", "-1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--refollow-s" in err[0] and ">= 0" in err[0]


def test_the_recorded_corrections_undo_apart_changes_unless_turned_off():
    from perception.identity.apart import ApartConfig
    from perception.identity.retro import RetroConfig
    from perception.tools.analytics.e2e import _recorded_corrections

    rows = []  # tracks 1, 2, 3 30 m apart; from 30 s the layer rotates their identities for good
    for f in range(600):
        who = {1: 1, 2: 2, 3: 3} if f < 300 else {1: 3, 2: 1, 3: 2}
        rows += [(f / 10.0, who[tr], 0.05 * f, 30.0 * tr, tr) for tr in (1, 2, 3)]
    df = pd.DataFrame(rows, columns=["t", "player_id", "x", "y", "track_id"])
    on = _recorded_corrections(df, [], None, 10.0, None, RetroConfig(), None, None, None, None, ApartConfig())
    off = _recorded_corrections(df, [], None, 10.0, None, RetroConfig(), None, None, None, None, None)
    assert on[4] == 900 and (on[0]["player_id"] == on[0]["track_id"]).all()
    assert off[4] == 0 and (off[0]["player_id"] != off[0]["track_id"]).sum() == 900


def _retro_runs(monkeypatch):
    """``eval stats-e2e``'s parser, its run with the e2e faked, and the retro configs the runs were given."""
    import argparse

    from perception.tools.analytics import e2e

    seen = []

    def fake(*_a, **kw):
        seen.append(kw["retro"])
        return e2e.E2EResult("fake", summary={"met": True})

    monkeypatch.setattr(e2e, "run_e2e", fake)
    parser = argparse.ArgumentParser()
    e2e.add_arguments(parser)
    return parser, e2e.run, seen


def test_earlier_holders_are_on_by_default_and_off_with_their_flag(monkeypatch):
    from perception.identity.retro import RetroConfig

    parser, run, seen = _retro_runs(monkeypatch)
    assert "--no-earlier-holders" in parser.format_help()
    for argv in ([], ["--no-earlier-holders"], ["--no-retro"]):
        assert run(parser.parse_args(argv)) == 0
    assert seen == [RetroConfig(), RetroConfig(earlier_holders=False), None]
    assert RetroConfig().earlier_holders is True and RetroConfig().brief_s == 1.0


def test_kit_swaps_are_on_by_default_and_off_with_their_flag(monkeypatch):
    import argparse

    from perception.identity.kit_swaps import KitSwapConfig
    from perception.tools.analytics import e2e

    seen = []

    def fake(*_a, **kw):
        seen.append(kw["kit_swaps"])
        return e2e.E2EResult("fake", summary={"met": True})

    monkeypatch.setattr(e2e, "run_e2e", fake)
    parser = argparse.ArgumentParser()
    e2e.add_arguments(parser)
    for argv in ([], ["--no-kit-swaps"]):
        assert e2e.run(parser.parse_args(argv)) == 0
    assert seen == [KitSwapConfig(), None]


def test_the_recorded_corrections_run_the_kit_step_after_the_judges():
    from perception.tools.analytics.e2e import _recorded_corrections

    df = pd.DataFrame([(f / 10.0, 1, 0.0, 0.0, 1) for f in range(20)], columns=["t", "player_id", "x", "y", "track_id"])
    calls = []

    def step(samples):
        calls.append(len(samples))
        return samples.assign(player_id=7), [{"identities": [1, 7]}]

    out = _recorded_corrections(df, [], None, 10.0, None, None, None, None, None, None, None, step)
    assert calls == [20] and (out[0]["player_id"] == 7).all() and out[5] == [{"identities": [1, 7]}]
    assert _recorded_corrections(df, [], None, 10.0, None, None, None, None, None, None, None)[5] == []


def test_stats_e2e_official_contact_is_off_by_default_and_names_a_negative_one(capsys):
    import argparse

    from perception.cli import main
    from perception.tools.analytics.e2e import add_arguments

    parser = argparse.ArgumentParser()
    add_arguments(parser)
    assert parser.parse_args([]).official_contact_m == 0.0
    assert main(["eval", "stats-e2e", "--official-contact-m", "-1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--official-contact-m" in err[0] and ">= 0" in err[0]


def test_stats_e2e_still_mps_reaches_our_stats_alone_and_names_a_negative_one(monkeypatch, capsys):
    import argparse

    from perception.cli import main
    from perception.tools.analytics import e2e

    seen = []

    def fake(*_a, **kw):
        seen.append(kw["config"].still_mps)
        return e2e.E2EResult("fake", summary={"met": True})

    monkeypatch.setattr(e2e, "run_e2e", fake)
    parser = argparse.ArgumentParser()
    e2e.add_arguments(parser)
    for argv in ([], ["--still-mps", "0.15"]):
        assert e2e.run(parser.parse_args(argv)) == 0
    assert seen == [0.0, 0.15]
    assert main(["eval", "stats-e2e", "--still-mps", "-1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--still-mps" in err[0] and ">= 0" in err[0]


def test_passing_s_is_passed_to_the_retro_correction_and_checked(monkeypatch, capsys):
    from perception.identity.retro import RetroConfig

    parser, run, seen = _retro_runs(monkeypatch)
    assert run(parser.parse_args(["--passing-s", "2.5"])) == 0
    assert seen == [RetroConfig(passing_s=2.5)]
    assert run(parser.parse_args(["--no-give-holder"])) == 0
    assert seen[1] == RetroConfig(give_holder=False) and RetroConfig().give_holder is True
    assert run(parser.parse_args(["--passing-s", "-1"])) == 2 and len(seen) == 2
    err = capsys.readouterr().err
    assert "--passing-s must be >= 0" in err and "Traceback" not in err
