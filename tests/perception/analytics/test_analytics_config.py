"""AnalyticsConfig: defaults, validation, the strict YAML loader, provider-aware smoothing."""

from __future__ import annotations

import pytest

from perception.analytics.config import AnalyticsConfig
from perception.config import from_dict, load_config
from perception.errors import ConfigError


def test_paper_defaults():
    cfg = AnalyticsConfig()
    assert cfg.sprint_mps == 6.0 and cfg.jog_band_mps == (0.0, 1.0)
    assert cfg.max_gap_s == 0.5 and cfg.speed_cap_mps == 12.0
    assert cfg.zone_names() == ["0-1", "1-2", "2-4", "4-5.5", "5.5-7", "7+"]


def test_auto_smoothing_does_not_smooth_hawkeye_twice():
    cfg = AnalyticsConfig()
    assert cfg.resolved_smoothing("hawkeye") == "none"
    assert cfg.resolved_smoothing("HawkEye") == "none"
    assert cfg.resolved_smoothing(None) == "savgol"
    assert cfg.resolved_smoothing("tracab") == "savgol"
    assert AnalyticsConfig(smoothing="kalman").resolved_smoothing("hawkeye") == "kalman"


@pytest.mark.parametrize("bad, field", [({"smoothing": "magic"}, "smoothing"),
                                        ({"sprint_mps": 0.0}, "sprint_mps"),
                                        ({"jog_band_mps": (2.0, 1.0)}, "jog_band_mps"),
                                        ({"zone_edges_mps": (0.0, 3.0, 2.0)}, "zone_edges_mps"),
                                        ({"top_speed_rule": "max"}, "top_speed_rule"),
                                        ({"still_mps": -0.1}, "still_mps")])
def test_bad_values_name_the_field(bad, field):
    with pytest.raises(ConfigError) as err:
        AnalyticsConfig(**bad)
    assert field in err.value.field


def test_yaml_section(tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text("analytics:\n  sprint_mps: 7.0\n  jog_band_mps: [2.0, 4.0]\n  smoothing: butterworth\n")
    cfg = load_config(p).analytics
    assert cfg.sprint_mps == 7.0 and cfg.jog_band_mps == (2.0, 4.0) and cfg.smoothing == "butterworth"
    with pytest.raises(ConfigError, match="unknown key"):
        from_dict(AnalyticsConfig, {"sprint_speed": 7.0})


def test_config_import_stays_light():
    import subprocess
    import sys

    code = ("import sys, perception.config, perception.analytics; "
            "print(any(m in sys.modules for m in ('perception.analytics.batch', 'perception.analytics.engine')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_thresholds_per_sport_presets_and_the_server_engine():
    from perception.analytics.config import AnalyticsConfig, sport_config
    from perception.config import load_config
    from perception.geometry.courts import get_court
    from server.livestats import make_stats_engine

    football = sport_config("football")
    assert football.sprint_mps == 7.0 and football.jog_band_mps == (2.0, 4.0)
    assert football.zone_names() == ["0-2", "2-4", "4-5.5", "5.5-7", "7+"]
    # basketball: the built-in thresholds, the Savitzky-Golay fit of order 5 (its cuts carry content above 1 Hz)
    assert sport_config("basketball") == AnalyticsConfig(savgol_order=5) and sport_config("curling") == AnalyticsConfig()
    assert make_stats_engine(get_court("basketball"), 10.0).config.savgol_order == 5
    assert load_config("analytics-football").analytics == football  # `courtside stats --config analytics-football`
    assert make_stats_engine(get_court("football"), 10.0).config == football
    assert make_stats_engine(get_court("basketball"), 10.0).sprint == 6.0


def test_sprint_threshold_per_player_as_a_percentage_of_his_own_maximum(tmp_path):
    import numpy as np
    import pandas as pd
    import pytest

    from perception.analytics.batch import batch_stats
    from perception.analytics.config import AnalyticsConfig
    from perception.analytics.engine import StatsEngine, TrackFrame
    from perception.analytics.teamsheet import load_team_sheet
    from perception.errors import ConfigError

    t = np.arange(0, 20, 0.1)
    v = np.where((t > 5) & (t < 9), 5.5, 2.0)  # 4 s at 5.5 m/s: a sprint for a 6.5 m/s player at 80 %, not at 6 m/s
    x = -12 + np.concatenate([[0.0], np.cumsum(v[1:] * 0.1)])
    rows = [pd.DataFrame({"t": t, "player_id": pid, "x": x, "y": float(pid)}) for pid in (1, 2)]
    df = pd.concat(rows, ignore_index=True)
    cfg = AnalyticsConfig(sprint_pct_of_max=80.0, smoothing="none")
    own = {1: 6.5}  # player 2's maximum is not known: the absolute 6 m/s
    res = batch_stats(df, cfg, rate_hz=10.0, field_size=(40.0, 20.0), player_max_mps=own)
    assert res.players[1].sprint_count == 1 and res.players[2].sprint_count == 0
    assert res.players[1].sprint_time_s == pytest.approx(3.9, abs=0.11)
    eng = StatsEngine(cfg, rate_hz=10.0, field_size=(40.0, 20.0), player_max_mps=own)
    for k, tk in enumerate(t):
        eng.step(TrackFrame(float(tk), np.array([1, 2]), np.array([[x[k], 1.0], [x[k], 2.0]])))
    live = eng.flush()
    assert live[1].sprint_count == 1 and live[2].sprint_count == 0
    assert live[1].sprint_time_s == pytest.approx(res.players[1].sprint_time_s)
    with pytest.raises(ConfigError, match="sprint_pct_of_max"):
        AnalyticsConfig(sprint_pct_of_max=120.0)
    sheet = tmp_path / "sheet.yaml"
    sheet.write_text("teams:\n  - team: 0\n    players: [{number: 7, id: 1, max_speed: 6.5}]\n")
    assert load_team_sheet(sheet).max_speeds() == {1: 6.5}
    sheet.write_text("teams:\n  - team: 0\n    players: [{number: 7, id: 1, max_speed: fast}]\n")
    with pytest.raises(Exception, match="max_speed"):
        load_team_sheet(sheet)


def test_the_streams_engine_takes_the_config_and_the_sheets_maxima(tmp_path):
    from perception.analytics.config import AnalyticsConfig
    from perception.analytics.teamsheet import load_team_sheet
    from perception.geometry.courts import get_court
    from server.livestats import engine_for
    from server.source import GameInfo, SimulatedSource
    from server.teamsheet import with_team_sheet

    sheet = tmp_path / "sheet.yaml"
    sheet.write_text("teams:\n  - team: 0\n    players: [{number: 7, id: 1, max_speed: 6.5}]\n")
    source = with_team_sheet(SimulatedSource(players=2, seconds=2.0, backend="walkers"), load_team_sheet(sheet))
    assert source.info.player_max_mps == {1: 6.5}
    source.info.analytics = AnalyticsConfig(sprint_pct_of_max=80.0)
    eng = engine_for(source.info)
    assert eng.config.sprint_pct_of_max == 80.0 and eng.player_max == {1: 6.5}
    assert engine_for(GameInfo("g", get_court("football"))).config.sprint_mps == 7.0  # no config: the sport's
