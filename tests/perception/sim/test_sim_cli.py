"""``courtside simulate`` and ``courtside bench simulate``."""

from __future__ import annotations

import json

import numpy as np

from perception.cli import main


def test_simulate_writes_a_sequence_that_reads_back(tmp_path, capsys):
    out = tmp_path / "seq"
    rc = main(
        [
            "simulate",
            "--players",
            "4",
            "--seconds",
            "0.2",
            "--seed",
            "3",
            "--image-scale",
            "0.15",
            "--spectators",
            "2",
            "--out",
            str(out),
            "--json",
        ]
    )
    assert rc == 0
    captured = capsys.readouterr()
    result = json.loads(captured.out.strip().splitlines()[-1])
    assert result["frames"] == 2 and result["players"] == 4 and result["nodes"] == 4
    assert "simulated 2 frames" in captured.err  # the one-line summary
    from perception.io.dataset import open_dataset

    ds = open_dataset(out)
    assert len(ds) == 2
    frame, gt = ds.frame(1), ds.ground_truth(1)
    assert set(frame.clouds) == {"node0", "node1", "node2", "node3"}
    assert gt is not None and len(gt.player_ids) == 4
    assert abs(np.mean([len(c) for c in frame.clouds.values()]) - result["points_per_node_mean"]) < 2000
    # an existing sequence is not overwritten: a typed error, exit status 1
    assert main(["simulate", "--seconds", "0.1", "--out", str(out)]) == 1


def test_bench_simulate_json(capsys):
    rc = main(["bench", "simulate", "--players", "3", "--seconds", "0.2", "--image-scale", "0.15", "--json"])
    assert rc == 0
    res = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert res["bench"] == "simulate" and res["frames"] == 2
    assert res["wall_fps"] > 0 and res["cpu_fps"] > 0
    assert set(res["stage_ms"]) == {"motion", "lidar", "render", "pose2d", "other"}
    assert abs(res["points_per_unit_mean"] - 10_000) < 1_000
