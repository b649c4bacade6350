"""Tables and export: CSV / Parquet round trips, the JSON keys the CLI promises."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from perception.analytics.batch import batch_stats
from perception.analytics.tables import export_frame, stats_json
from perception.errors import DataSourceError

REQUIRED = {"player_id", "playing_time_s", "distance_m", "top_speed_mps", "sprint_distance_m", "sprint_time_s",
            "jog_time_s"}


def _result():
    t = np.arange(0, 10.0, 0.1)
    df = pd.concat([pd.DataFrame({"t": t, "player_id": p, "x": p * t, "y": 0.0}) for p in (1, 2, 7)])
    return batch_stats(df)


def test_export_round_trips(tmp_path):
    frame = _result().players_frame()
    for name in ("p.csv", "p.parquet"):
        path = export_frame(frame, tmp_path / name)
        back = pd.read_csv(path) if name.endswith("csv") else pd.read_parquet(path)
        assert list(back["player_id"]) == [1, 2, 7]
        np.testing.assert_allclose(back["distance_m"], frame["distance_m"])
    with pytest.raises(DataSourceError, match="unknown table format"):
        export_frame(frame, tmp_path / "p.xlsx")


def test_json_rows_have_the_promised_keys():
    rows = stats_json(_result().players)
    assert [r["player_id"] for r in rows] == [1, 2, 7]
    for r in rows:
        assert REQUIRED <= set(r)
        assert isinstance(r["zone_time_s"], dict)
    assert rows[2]["top_speed_mps"] == pytest.approx(7.0, abs=0.01)
