"""`courtside stats`, `courtside bench stats`, `courtside eval stats` end to end."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from perception.cli import main
from perception.types import GroundTruth, Rig, SensorFrame

REQUIRED = {"player_id", "playing_time_s", "distance_m", "top_speed_mps", "sprint_distance_m", "sprint_time_s",
            "jog_time_s"}


def _sequence(tmp_path):
    from perception.io.sequence import SequenceWriter

    rig = Rig("analytics-test", "basketball", (), (), 10.0)
    out = tmp_path / "seq"
    with SequenceWriter(out, rig) as w:
        for i in range(60):
            t_us = 1_700_000_000_000_000 + i * 100_000
            boxes = np.zeros((2, 7))
            boxes[0, :2] = (-8.0 + 0.7 * i, 0.0)  # 7 m/s for 5.9 s
            boxes[1, :2] = (2.0, 2.0)
            gt = GroundTruth(i, t_us, np.array([4, 9]), boxes, np.zeros((2, 15, 3)), np.array([True, True]),
                             teams=np.array([0, 1]))
            w.write(SensorFrame(i, t_us, {}, {}, rig), gt)
    return out


def test_stats_on_a_sequence_directory(tmp_path, capsys):
    seq = _sequence(tmp_path)
    csv, pq, periods = tmp_path / "p.csv", tmp_path / "p.parquet", tmp_path / "splits.csv"
    rc = main(["stats", str(seq), "--json", "--csv", str(csv), "--parquet", str(pq), "--periods-csv", str(periods)])
    assert rc == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["player_id"] for r in rows] == [4, 9]
    assert REQUIRED <= set(rows[0])
    assert rows[0]["playing_time_s"] == pytest.approx(5.9, abs=1e-9)
    assert rows[0]["sprint_distance_m"] == pytest.approx(0.7 * 59, abs=1e-6)
    assert rows[0]["team"] == 0 and rows[1]["sprint_time_s"] == 0.0
    assert len(pd.read_csv(csv)) == 2 and len(pd.read_parquet(pq)) == 2 and len(pd.read_csv(periods)) == 2


def test_stats_on_a_table_and_errors(tmp_path, capsys):
    t = np.arange(0, 5, 0.1)
    table = tmp_path / "s.csv"
    pd.DataFrame({"t": t, "player_id": 1, "x": 2.0 * t, "y": 0.0}).to_csv(table, index=False)
    assert main(["stats", str(table), "--smoothing", "none"]) == 0
    assert "player_id" in capsys.readouterr().out
    assert main(["stats", str(tmp_path / "missing.csv")]) == 1
    assert "no such file" in capsys.readouterr().err


def test_bench_stats_json(capsys):
    assert main(["bench", "stats", "--json", "--frames", "200", "--players", "5", "--repeats", "1"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["players"] == 5 and res["frames"] == 200 and res["us_per_player_frame"] > 0


def test_eval_stats_json(capsys):
    from perception.analytics.validation import kloppy_test_files
    from perception.errors import DataSourceError

    try:
        files, meta = kloppy_test_files()
    except DataSourceError as exc:
        pytest.skip(str(exc))
    first = [str(f) for f in files if f.name.startswith("hawkeye_1_1")]
    rc = main(["eval", "stats", *first, "--meta", str(meta), "--seeds", "1", "--json"])
    report = json.loads(capsys.readouterr().out)
    assert rc == 0 and all(report["pass"].values())
    assert report["files"][0]["full"]["summary"]["players_and_referee"]["persons"] == 23
