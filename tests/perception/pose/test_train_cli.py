"""train / eval / bench commands end to end on a two-frame simulated sequence (tiny networks)."""

import json

import pytest

from perception.cli import main


@pytest.fixture(scope="module")
def seq_dir(tmp_path_factory):
    from perception.io.sequence import SequenceWriter
    from perception.sim import SimConfig, Simulator

    out = tmp_path_factory.mktemp("pose_seq") / "seq"
    sim = Simulator(SimConfig(players=3, seconds=0.4, rate_hz=5, seed=3, image_scale=0.1, render_images=False))
    with SequenceWriter(out, sim.rig) as w:
        for frame, gt in sim.frames():
            w.write(frame, gt)
    return out


def test_train_resume_and_eval(seq_dir, tmp_path, capsys):
    ck = tmp_path / "tiny.pt"
    args = ["train", "pose", "--data", str(seq_dir), "--val", str(seq_dir), "--out", str(ck), "--variant", "fast",
            "--resolution", "8", "--channels", "4", "4", "8", "8", "--epochs", "2", "--batch-size", "2", "--json"]
    assert main(args) == 0
    first = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert first["steps"] >= 2 and first["val_mpjpe_mm"] > 0 and ck.exists()
    assert (tmp_path / "tiny.pt.resume").exists()
    # the same command again resumes: epochs are already done, no new steps
    assert main(args) == 0
    again = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert again["steps"] == first["steps"]
    # unsupervised adaptation from it
    ad = tmp_path / "adapted.pt"
    assert main(["train", "pose", "--mode", "unsup", "--init", str(ck), "--data", str(seq_dir), "--out", str(ad),
                 "--epochs", "1", "--batch-size", "2", "--json"]) == 0
    un = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert un["mode"] == "unsup" and un["steps"] >= 1
    assert main(["eval", "pose", str(seq_dir), "--model", f"tiny={ck}", "--model", f"adapted={ad}", "--json"]) == 0
    rows = {r["row"]: r for r in json.loads(capsys.readouterr().out.strip().splitlines()[-1])["rows"]}
    assert set(rows) == {"tiny", "adapted", "triangulation"}
    for r in rows.values():
        # (PA-MPJPE may exceed MPJPE: Procrustes minimises squared, not mean Euclidean, error)
        assert r["mpjpe_mm"] > 0 and r["pa_mpjpe_mm"] > 0 and 0 <= r["pcp"] <= 1


def test_train_refuses_more_than_two_threads(seq_dir, tmp_path):
    assert main(["train", "pose", "--data", str(seq_dir), "--out", str(tmp_path / "x.pt"), "--threads", "4"]) == 1
