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
                                        ({"top_speed_rule": "max"}, "top_speed_rule")])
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
    assert sport_config("basketball") == AnalyticsConfig() and sport_config("curling") == AnalyticsConfig()
    assert load_config("analytics-football").analytics == football  # `courtside stats --config analytics-football`
    assert make_stats_engine(get_court("football"), 10.0).config == football
    assert make_stats_engine(get_court("basketball"), 10.0).sprint == 6.0
