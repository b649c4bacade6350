import json

import pytest

from perception.cli import main


def test_info_on_our_format(sequence_dir, capsys):
    assert main(["dataset", "info", str(sequence_dir), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert {k: info[k] for k in ("format", "frames", "nodes", "cameras", "players")} == {
        "format": "courtside", "frames": 3, "nodes": 2, "cameras": 2, "players": 2}
    # node0 has 500 + i points, node1 537 + i, i = 0..2
    assert info["points_per_node_mean"] == pytest.approx((500 + 537) / 2 + 1)
    assert info["duration_s"] == pytest.approx(0.3)


def test_info_on_the_paper_layout(basketball_sample, capsys):
    assert main(["dataset", "info", str(basketball_sample), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert {k: info[k] for k in ("format", "frames", "nodes", "cameras", "players", "points_per_node_mean")} == {
        "format": "basketball", "frames": 1, "nodes": 1, "cameras": 4, "players": 0,
        "points_per_node_mean": 38197.0}
    assert info["duration_s"] == pytest.approx(0.1)


def test_info_text_and_errors(sequence_dir, tmp_path, capsys):
    assert main(["dataset", "info", str(sequence_dir)]) == 0
    assert "courtside" in capsys.readouterr().out
    assert main(["dataset", "info", str(tmp_path / "none")]) == 1
    assert "not a dataset directory" in capsys.readouterr().err
