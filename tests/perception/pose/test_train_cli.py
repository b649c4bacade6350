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


def test_unsup_ema_teacher_robust_l2d_and_view_dropout(seq_dir, tmp_path, capsys):
    ck = tmp_path / "tiny.pt"
    assert main(["train", "pose", "--data", str(seq_dir), "--out", str(ck), "--variant", "fast", "--resolution", "8",
                 "--channels", "4", "4", "8", "8", "--epochs", "1", "--batch-size", "2", "--view-dropout", "0.5",
                 "--joint-dropout", "0.05", "--json"]) == 0
    capsys.readouterr()
    ad = tmp_path / "ema.pt"
    assert main(["train", "pose", "--mode", "unsup", "--init", str(ck), "--data", str(seq_dir), "--out", str(ad),
                 "--epochs", "2", "--batch-size", "2", "--teacher", "ema", "--ema-decay", "0.9", "--l2d-robust",
                 "truncated", "--l2d-view-delta", "0.3", "--view-dropout", "0.5", "--entropy-lambda", "20",
                 "--json"]) == 0
    un = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert un["steps"] >= 2 and un["pseudo_fraction"] == 1.0  # lambda 20 > ln(8^3): every sample gated
    import torch
    st = torch.load(str(ad) + ".resume", weights_only=False)
    assert st["teacher"] is not None
    # AdaBN alone (no steps): the BatchNorm statistics change, the weights do not
    bn = tmp_path / "adabn.pt"
    assert main(["train", "pose", "--mode", "unsup", "--init", str(ck), "--data", str(seq_dir), "--out", str(bn),
                 "--epochs", "0", "--adabn", "--json"]) == 0
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1])["steps"] == 0
    # the teacher moved towards the student: not equal to the init weights any more, not equal to the student
    init = torch.load(ck, weights_only=False)["state_dict"]
    key = next(k for k, v in st["teacher"].items() if v.dtype.is_floating_point and v.numel() > 1)
    assert not torch.equal(st["teacher"][key], init[key]) and not torch.equal(st["teacher"][key], st["state_dict"][key])
    sd = torch.load(bn, weights_only=False)["state_dict"]
    means = [k for k in sd if k.endswith("running_mean")]
    assert means and any(not torch.equal(sd[k], init[k]) for k in means)
    weights = [k for k in sd if k.endswith("weight")]
    assert all(torch.equal(sd[k], init[k]) for k in weights)


def test_unsup_refuses_bad_flags(seq_dir, tmp_path):
    assert main(["train", "pose", "--mode", "unsup", "--data", str(seq_dir), "--out", str(tmp_path / "x.pt"),
                 "--l2d-delta", "0"]) == 1
    assert main(["train", "pose", "--data", str(seq_dir), "--out", str(tmp_path / "y.pt"),
                 "--view-dropout", "2"]) == 1


def test_unsup_tta_teacher_labels_every_sample_once_from_the_source(seq_dir, tmp_path, capsys):
    import numpy as np
    import torch

    from perception.pose.backprojection import CameraTensors
    from perception.pose.model import PoseModel
    from perception.pose.samples import load_samples
    from perception.tools.pose.train import tta_labels

    ck = tmp_path / "tiny.pt"
    assert main(["train", "pose", "--data", str(seq_dir), "--out", str(ck), "--variant", "fast", "--resolution", "8",
                 "--channels", "4", "4", "8", "8", "--epochs", "1", "--batch-size", "2", "--json"]) == 0
    capsys.readouterr()
    ad = tmp_path / "tta.pt"
    assert main(["train", "pose", "--mode", "unsup", "--init", str(ck), "--data", str(seq_dir), "--out", str(ad),
                 "--epochs", "2", "--batch-size", "2", "--teacher", "tta", "--entropy-lambda", "20", "--json"]) == 0
    un = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert un["steps"] >= 2 and un["pseudo_fraction"] == 1.0
    # the labels kept for resuming are the source model's 8-copy prediction, unchanged by the steps
    st = torch.load(str(ad) + ".resume", weights_only=False)
    data = load_samples(seq_dir)
    src = PoseModel.load(ck)
    pseudo, ok = np.zeros((len(data), 15, 3), np.float32), np.zeros(len(data), bool)
    assert tta_labels(src, data, CameraTensors(data.rig.cameras), 20.0, pseudo, ok) == 1.0
    assert np.allclose(st["pseudo"], pseudo, atol=1e-5)
    plain, _ = src.predict([data.player_points(i) for i in range(len(data))], data.centres, data.pose2d,
                           CameraTensors(data.rig.cameras))
    assert not np.allclose(plain, pseudo, atol=1e-4)  # ... not the single-copy prediction


def test_tta_labels_can_be_fitted_to_each_player_bones(seq_dir):
    import dataclasses

    import numpy as np

    from perception.pose.backprojection import CameraTensors
    from perception.pose.config import NetConfig
    from perception.pose.model import PoseModel
    from perception.pose.samples import concat_samples, load_samples
    from perception.skeleton import BONES
    from perception.tools.pose.train import tta_labels

    one = load_samples(seq_dir, progress=False)  # 2 frames: repeated as 8 frames of the same players
    step = int(one.frame_ids.max()) + 1
    data = concat_samples([dataclasses.replace(one, frame_ids=one.frame_ids + k * step) for k in range(4)])
    data.sequence[:] = 0  # one sequence, so the players keep their profiles across the copies
    rng = np.random.default_rng(0)
    data.points = data.points + rng.normal(0, 0.03, data.points.shape).astype(np.float32)  # copies differ
    model = PoseModel(NetConfig(variant="fast", resolution=8, channels=(4, 4, 8, 8), sigma_m=0.15))
    cams = CameraTensors(data.rig.cameras)
    labels = {}
    for fit in (False, True):
        pseudo, ok = np.zeros((len(data), 15, 3), np.float32), np.zeros(len(data), bool)
        tta_labels(model, data, cams, 1e9, pseudo, ok, batch_size=4, bone_fit=fit)
        labels[fit] = pseudo
    early = data.frame_ids < np.unique(data.frame_ids)[4]  # fewer than 5 poses of history: left alone
    np.testing.assert_allclose(labels[True][early], labels[False][early], atol=1e-6)
    length = lambda x: np.stack([np.linalg.norm(x[:, c] - x[:, p], axis=-1) for p, c in BONES], 1)  # noqa: E731
    for pid in np.unique(data.player_ids):
        late = ~early & (data.player_ids == pid)
        spread = {f: length(labels[f][late]).std(0).mean() for f in (False, True)}
        assert spread[True] < 0.5 * spread[False]  # the fitted bones keep (nearly) one length per player


def test_bench_pose_times_every_estimator_and_the_bone_fit(capsys):
    assert main(["bench", "pose", "--repeats", "1", "--players", "3", "--json"]) == 0
    rows = {r["estimator"].split(" ")[0]: r for r in json.loads(capsys.readouterr().out.strip().splitlines()[-1])["rows"]}
    assert {"triangulation", "fast", "full", "bone"} <= set(rows)
    assert all(r["ms_per_player"] > 0 for r in rows.values())
    assert rows["bone"]["ms_per_frame"] == pytest.approx(3 * rows["bone"]["ms_per_player"], rel=0.01)
