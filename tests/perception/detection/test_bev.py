"""The multimodal BEV network: shapes, targets <-> decoding, losses, a short fit, checkpoints, training."""

from __future__ import annotations

import argparse
import json

import numpy as np
import pytest
import torch

from perception.detection.bev.data import Sample, collate, make_targets, prepare_points
from perception.detection.bev.detector import BevDetector, load_checkpoint
from perception.detection.bev.head import decode
from perception.detection.bev.losses import detection_loss, focal_loss, heatmap_focal_loss
from perception.detection.bev.network import BevNet
from perception.detection.config import BevConfig
from perception.errors import ConfigError, SensorFileError
from perception.types import GroundTruth

torch.set_num_threads(1)

SMALL = dict(x_range=(-4.0, 4.0), y_range=(-3.2, 3.2), pillar_channels=8, backbone_channels=(8, 16, 16),
             up_channels=8, image_channels=4, image_width=(8, 8, 8, 8), image_size=(48, 36))


def _boxes(people):
    return np.array([[x, y, 0.95, 0.5, 0.4, 1.9, 0.3] for x, y in people])


def _sample(rig, scene, people, seed=0, images=False, cfg=None):
    cfg = cfg or BevConfig(**SMALL, image_branch=images)
    sc = scene(seed).floor(n=4000, half=(5.0, 4.0))
    for x, y in people:
        sc.person(x, y)
    frame = sc.frame(rig)
    pts = prepare_points(frame, cfg)
    net_grid = BevNet(cfg).grid
    t = make_targets(_boxes(people), net_grid)
    imgs = np.full((cfg.max_views, 3, cfg.image_size[1], cfg.image_size[0]), 90, np.uint8) if images else None
    return Sample(pts, imgs, np.ones(cfg.max_views, np.float32), _boxes(people), *t), frame


def test_targets_decode_back_to_the_centres():
    cfg = BevConfig(**SMALL)
    grid = BevNet(cfg).grid
    boxes = np.array([[0.13, -0.71, 0.9, 0.5, 0.4, 1.8, 2.5], [0.55, -0.71, 0.9, 0.5, 0.4, 1.8, -0.4]])
    t_cls, t_reg, t_dir = make_targets(boxes, grid)
    assert t_cls.sum() >= 2 and (t_dir[t_cls[0] > 0] >= 0).all()
    # a perfect prediction: high logits on exactly the best cell of each player
    logits = np.full_like(t_cls, -10.0)
    for b in boxes:
        i = int((b[0] - grid.x0) / grid.voxel)
        j = int((b[1] - grid.y0) / grid.voxel)
        logits[0, i, j] = 10.0
    dirs = np.stack([t_dir == 0, t_dir == 1]).astype(np.float32) * 10
    out, scores = decode(torch.from_numpy(logits[None]), torch.from_numpy(t_reg[None]),
                         torch.from_numpy(dirs[None]), grid.x0, grid.y0, grid.voxel, 0.5, 0.3)[0]
    order = np.argsort(out[:, 0])
    np.testing.assert_allclose(out[order][:, :6], boxes[:, :6], atol=1e-4)
    np.testing.assert_allclose(np.cos(out[order][:, 6] - boxes[:, 6]), 1.0, atol=1e-4)


def test_heatmap_targets_keep_two_close_players_apart():
    cfg = BevConfig(**SMALL)
    grid = BevNet(cfg).grid
    boxes = np.array([[0.13, -0.71, 0.9, 0.5, 0.4, 1.8, 2.5], [0.13, -0.21, 0.9, 0.5, 0.4, 1.8, -0.4]])  # 0.5 m
    disc, t_reg, t_dir = make_targets(boxes, grid)
    heat, t_reg2, t_dir2 = make_targets(boxes, grid, sigma_m=0.1)
    np.testing.assert_array_equal(t_reg, t_reg2)
    np.testing.assert_array_equal(t_dir, t_dir2)
    assert int((heat == 1.0).sum()) == 2 and heat.max() == 1.0 and heat.min() >= 0.0
    i = int((0.13 - grid.x0) / grid.voxel)
    j_mid = int((-0.46 - grid.y0) / grid.voxel)
    assert heat[0, i, j_mid] < 0.2  # half way between them the heat is low: two peaks, not one plateau
    logits = torch.logit(torch.from_numpy(heat[None]).clamp(1e-4, 1 - 1e-4))
    dirs = torch.from_numpy(np.stack([t_dir == 0, t_dir == 1]).astype(np.float32)[None] * 10)
    out, _ = decode(logits, torch.from_numpy(t_reg[None]), dirs, grid.x0, grid.y0, grid.voxel, 0.5, 0.3)[0]
    assert len(out) == 2
    np.testing.assert_allclose(np.sort(out[:, 1]), [-0.71, -0.21], atol=1e-4)


def test_heatmap_focal_loss_hand_value():
    logits = torch.tensor([0.0, 1.0, -1.0])
    target = torch.tensor([1.0, 0.5, 0.0])
    p = torch.sigmoid(logits).numpy().astype(np.float64)
    want = (0.5 ** 2 * np.log(2)  # the peak: -(1 - p)^2 log p
            + 0.5 ** 4 * p[1] ** 2 * -np.log(1 - p[1]) + p[2] ** 2 * -np.log(1 - p[2]))
    loss, n = heatmap_focal_loss(logits, target)
    assert float(loss) == pytest.approx(want, rel=1e-5) and int(n) == 1
    cls = torch.zeros(1, 1, 4, 4)
    t = torch.zeros(1, 1, 4, 4)
    t[0, 0, 1, 1] = 1.0
    t_dir = torch.full((1, 4, 4), -1, dtype=torch.int64)
    t_dir[0, 1, 1] = 0
    total, parts = detection_loss(cls, torch.zeros(1, 8, 4, 4), torch.zeros(1, 2, 4, 4), t, torch.zeros(1, 8, 4, 4),
                                  t_dir, heatmap=True)
    assert parts["cls"] == pytest.approx(float(heatmap_focal_loss(cls, t)[0]))


def test_focal_loss_hand_value_and_zero_positive_frames():
    logits = torch.tensor([0.0, 2.0])
    target = torch.tensor([1.0, 0.0])
    p = torch.sigmoid(logits)
    want = 0.25 * 0.5 ** 2 * np.log(2) + 0.75 * float(p[1]) ** 2 * -np.log(1 - float(p[1]))
    assert float(focal_loss(logits, target)) == pytest.approx(want, rel=1e-5)
    cls, reg, dirs = torch.zeros(1, 1, 4, 4), torch.zeros(1, 8, 4, 4), torch.zeros(1, 2, 4, 4)
    loss, parts = detection_loss(cls, reg, dirs, torch.zeros(1, 1, 4, 4), torch.zeros(1, 8, 4, 4),
                                 torch.full((1, 4, 4), -1, dtype=torch.int64))
    assert np.isfinite(float(loss)) and parts["box"] == 0.0


@pytest.mark.parametrize("images", [False, True])
def test_network_shapes_and_a_short_fit_lowers_the_loss(rig, scene, images):
    torch.manual_seed(0)
    cfg = BevConfig(**SMALL, image_branch=images)
    sample, _ = _sample(rig, scene, [(0.0, 0.0), (0.0, 0.55), (-2.0, 1.5)], images=images, cfg=cfg)
    net = BevNet(cfg, rig.cameras)
    b = collate([sample, sample])
    cls, reg, dirs = net(b["points"], b["batch"], 2, b.get("images"), b.get("view_ok"))
    g = net.grid
    assert cls.shape == (2, 1, g.nx, g.ny) and reg.shape == (2, 8, g.nx, g.ny) and dirs.shape == (2, 2, g.nx, g.ny)
    opt = torch.optim.Adam(net.parameters(), lr=5e-3)
    losses = []
    for _ in range(25):
        cls, reg, dirs = net(b["points"], b["batch"], 2, b.get("images"), b.get("view_ok"))
        loss, _ = detection_loss(cls, reg, dirs, b["t_cls"], b["t_reg"], b["t_dir"])
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(float(loss.detach()))
    assert losses[-1] < 0.5 * losses[0]


def _write_checkpoint(path, cfg, net):
    from dataclasses import asdict

    torch.save({"format": "courtside-bev", "version": 1, "config": asdict(cfg), "model": net.state_dict()}, path)


def test_checkpoint_round_trip_and_bad_files(rig, court, scene, tmp_path):
    cfg = BevConfig(**SMALL, image_branch=False)
    net = BevNet(cfg, rig.cameras)
    _write_checkpoint(tmp_path / "m.pt", cfg, net)
    _, frame = _sample(rig, scene, [(0.0, 0.0)], cfg=cfg)
    det = BevDetector(rig, court, tmp_path / "m.pt").step(frame)
    assert det.boxes.shape[1] == 7 and det.boxes2d.shape == (len(det), 2, 4)
    (tmp_path / "bad.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(SensorFileError, match="bad.pt"):
        load_checkpoint(tmp_path / "bad.pt")
    torch.save({"weights": 1}, tmp_path / "other.pt")
    with pytest.raises(SensorFileError, match="courtside-bev"):
        load_checkpoint(tmp_path / "other.pt")
    with pytest.raises(SensorFileError, match="no such checkpoint"):
        load_checkpoint(tmp_path / "missing.pt")


def test_train_command_writes_a_resumable_checkpoint(rig, scene, tmp_path, monkeypatch, capsys):
    from perception.io.sequence import SequenceWriter
    from perception.tools.detection import bev_train as train

    seq = tmp_path / "seq"
    with SequenceWriter(seq, rig) as w:
        for k in range(6):
            people = [(-1.0 + 0.1 * k, 0.0), (2.0, 1.0 - 0.1 * k)]
            sc = scene(k).floor(n=3000, half=(5.0, 4.0))
            for x, y in people:
                sc.person(x, y)
            frame = sc.frame(rig, k)
            b = _boxes(people)
            w.write(frame, GroundTruth(k, frame.t_capture_us, np.array([1, 2]), b, np.zeros((2, 15, 3)),
                                       np.ones(2, bool)))
    cfg_yaml = tmp_path / "cfg.yaml"
    cfg_yaml.write_text("detection:\n  bev:\n    x_range: [-4.0, 4.0]\n    y_range: [-3.2, 3.2]\n"
                        "    pillar_channels: 8\n    backbone_channels: [8, 16, 16]\n    up_channels: 8\n"
                        "  train:\n    threads: 1\n    batch_size: 2\n    val_fraction: 0.34\n")
    out = tmp_path / "bev.pt"
    ns = dict(data=[str(seq)], out=str(out), config=str(cfg_yaml), epochs=1, batch_size=None, lr=None,
              close_pair_weight=1.0,
              threads=None, device="cpu", limit=None, no_images=True, max_minutes=None, json=False)
    assert train.run(argparse.Namespace(resume=False, **ns)) == 0
    ck = load_checkpoint(out)
    assert ck["epoch"] == 1 and ck["config"]["image_branch"] is False
    ns.update(epochs=2, json=True)
    capsys.readouterr()
    assert train.run(argparse.Namespace(resume=True, **ns)) == 0
    result = json.loads(capsys.readouterr().out, parse_constant=lambda c: pytest.fail(f"{c} in --json"))
    assert result["epochs_done"] == 2
    ns["json"] = False
    state = torch.load(str(out) + ".state", weights_only=False)
    assert state["epoch"] == 2 and len(state["history"]) == 2
    # --init: a new run starting from those weights
    ns.update(epochs=1, out=str(tmp_path / "ft.pt"), lr=1e-5)
    assert train.run(argparse.Namespace(resume=False, init=str(out), **ns)) == 0
    ft = load_checkpoint(tmp_path / "ft.pt")
    assert ft["init"] == str(out) and ft["config"]["heatmap_sigma_m"] > 0
    first = {k: v for k, v in ck["model"].items() if v.dtype.is_floating_point and "running_" not in k}
    moved = max(float((ft["model"][k] - v).abs().max()) for k, v in first.items())
    assert 0 < moved < 0.05  # it started from the trained weights (lr 1e-5, a few steps)
    narrow = BevConfig(**{**SMALL, "pillar_channels": 4}, image_branch=False)
    _write_checkpoint(tmp_path / "w.pt", narrow, BevNet(narrow))
    ck_w = torch.load(tmp_path / "w.pt", weights_only=True)
    ck_w["config"]["pillar_channels"] = 8  # the stored shape lies: the weights do not fit it
    torch.save(ck_w, tmp_path / "w.pt")
    with pytest.raises(ConfigError, match="does not fit"):
        train.run(argparse.Namespace(resume=False, init=str(tmp_path / "w.pt"), **ns))


def test_the_shipped_checkpoint_loads_and_detects(rig, court, scene):
    from perception.detection import make_detector
    from perception.detection.bev.detector import SHIPPED_CHECKPOINT

    assert SHIPPED_CHECKPOINT.stat().st_size < 20 * 2 ** 20
    ck = load_checkpoint(SHIPPED_CHECKPOINT)
    assert ck["config"]["image_branch"] is True and "train detector" in ck["command"]
    frame = scene(8).floor(n=6000).person(-3.0, 1.0).person(4.0, -2.0).frame(rig)
    det = make_detector("bev", rig, court).step(frame)  # no images: the views are masked out
    assert det.boxes.shape[1] == 7 and det.valid2d.shape == (len(det), 2)


def test_close_count_for_oversampling():
    from perception.tools.detection.bev_train import close_count

    assert close_count(_boxes([(0.0, 0.0), (0.0, 0.6), (3.0, 0.0)])) == 2
    assert close_count(_boxes([(0.0, 0.0), (0.0, 0.9)])) == 0
    assert close_count(_boxes([(0.0, 0.0)])) == 0
