import json

import pytest

from perception.cli import main


@pytest.mark.parametrize("argv", [["eval", "tracking", "--help"], ["bench", "tracking", "--help"],
                                  ["train", "reid", "--help"]])
def test_help(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 0
    assert "usage" in capsys.readouterr().out


def test_eval_tracking_json_on_a_simulated_scene(capsys):
    assert main(["eval", "tracking", "scene:6:8:3", "--ablation", "3d,full", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    rows = {r["method"]: r for r in out["rows"]}
    assert set(rows) == {"3d", "full"}
    for r in rows.values():
        assert 0 <= r["HOTA"] <= 100 and r["num_gt_dets"] > 0
    assert rows["full"]["AssA"] >= rows["3d"]["AssA"] - 1e-9


def test_eval_tracking_oracle_rows(capsys):
    assert main(["eval", "tracking", "scene:6:8:3", "--ablation", "3d,full", "--oracle-ids", "--json"]) == 0
    rows = {r["method"]: r for r in json.loads(capsys.readouterr().out)["rows"]}
    assert list(rows) == ["3d", "3d+oracle-ids", "full", "full+oracle-ids"]
    for name in ("3d", "full"):
        assert rows[f"{name}+oracle-ids"]["IDSW"] == 0
        assert rows[f"{name}+oracle-ids"]["AssA"] >= rows[name]["AssA"] - 1e-9
        assert rows[f"{name}+oracle-ids"]["num_tracker_dets"] == rows[name]["num_tracker_dets"]


def test_eval_tracking_all_plus_extra_rows(capsys):
    assert main(["eval", "tracking", "scene:4:3:2", "--ablation", "all,full-nofollow,full", "--json"]) == 0
    rows = [r["method"] for r in json.loads(capsys.readouterr().out)["rows"]]
    assert rows == ["3d", "2d", "2d+3d", "2d+3d+regain", "full", "full-nofollow"]


def test_eval_tracking_bad_source_and_ablation(capsys):
    assert main(["eval", "tracking", "scene:x"]) == 1
    assert "scene:PLAYERS" in capsys.readouterr().err
    assert main(["eval", "tracking", "scene:4:2:1", "--ablation", "nope"]) == 1
    assert "unknown ablation" in capsys.readouterr().err
    assert main(["eval", "tracking", "scene:4:2:1", "--roster", "many"]) == 1
    assert "--roster" in capsys.readouterr().err


def test_eval_tracking_takes_the_team_sheet_from_the_ground_truth(capsys):
    assert main(["eval", "tracking", "scene:4:3:2", "--ablation", "full", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["roster"] == "auto" and out["roster_sizes"] == [4]
    assert main(["eval", "tracking", "scene:4:3:2", "--ablation", "full", "--roster", "none", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["roster"] == "none"


def test_bench_tracking_json_without_peer(capsys):
    assert main(["bench", "tracking", "--players", "4", "--seconds", "3", "--no-peer", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    row = out["rows"][0]
    assert row["players"] == 4 and row["full_without_cnn"]["median_ms"] > 0


def test_set_overrides_a_tracking_field_and_rejects_bad_ones():
    from perception.errors import ConfigError
    from perception.tools.tracking.cli_eval import _base_config

    assert _base_config(["bank_hold_m=0", "top_k=5"]).bank_hold_m == 0.0
    assert _base_config(["top_k=5"]).top_k == 5
    for bad, field in ((["no_such=1"], "tracking.no_such"), (["top_k=many"], "tracking.top_k"),
                       (["top_k"], "--set"), (["gate_m=-1"], "gate_m"),
                       (["fill_births=false"], "no longer a setting")):
        with pytest.raises(ConfigError) as e:
            _base_config(bad)
        assert field in str(e.value)
