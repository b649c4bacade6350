"""The issue's Hawk-Eye figures on kloppy's real file (players + referee; assistants reported apart)."""

from __future__ import annotations

import pytest

from perception.analytics.config import AnalyticsConfig
from perception.analytics.validation import evaluate_hawkeye, kloppy_test_files
from perception.errors import DataSourceError


@pytest.fixture(scope="module")
def hawkeye_files():
    try:
        return kloppy_test_files()
    except DataSourceError as exc:
        pytest.skip(str(exc))


def _check(report):
    for f in report["files"]:
        full = f["full"]["summary"]["players_and_referee"]
        noisy = f["noisy"]["summary"]["players_and_referee"]
        assert full["persons"] == 23
        assert full["max_abs_distance_err_pct"] <= 0.5
        assert full["max_speed_rmse_mps"] <= 0.05
        assert noisy["max_abs_distance_err_pct"] <= 2.0
        assert noisy["max_abs_top_err_mps"] <= 0.3
        assert noisy["false_sprints"] == 0
        assert f["full"]["summary"]["assistants"]["persons"] == 2
        # the assistants' provider distance is above their own path (speed spikes), as the issue says
        for a in f["assistants"]:
            assert 0.5 < a["he_over_path_pct"] < 5.0
    assert all(report["pass"].values())


def test_hawkeye_first_minute(hawkeye_files):
    files, meta = hawkeye_files
    first = [f for f in files if f.name.startswith("hawkeye_1_1")]
    _check(evaluate_hawkeye(first, meta, AnalyticsConfig(), seeds=1))


@pytest.mark.slow
def test_hawkeye_all_files_five_seeds(hawkeye_files):
    files, meta = hawkeye_files
    _check(evaluate_hawkeye(files, meta, AnalyticsConfig(), seeds=5))
