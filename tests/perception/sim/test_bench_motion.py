"""`courtside bench motion`: the timing and game-statistics helpers run and report sane figures."""

from __future__ import annotations

import json

from perception.cli import main
from perception.sim.bench_motion import game_statistics, measure
from perception.sim.motion import load_motion


def test_measure_reports_every_stage():
    res = measure("procedural", "basketball", 4, 20, 0)
    assert res["people_mean"] == 4 and res["frames"] == 20
    for key in ("state", "step", "capsules", "total"):
        assert res[key]["median_ms"] > 0
    assert res["total"]["median_ms"] >= res["step"]["median_ms"]


def test_game_statistics_of_a_short_game():
    src = load_motion("procedural", court="basketball", players=10, seconds=20, seed=1)
    st = game_statistics(src, 20.0)
    assert st["frames"] == 200
    assert 0 < st["speed_mean"] < st["speed_max"] <= 8.6
    assert st["acc_max"] <= 4.0
    assert st["pair_distance_min_m"] > 0.3


def test_cli_json(capsys):
    assert main(["bench", "motion", "--frames", "10", "--players", "2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert out["bench"] == "motion" and out["frames"] == 10
