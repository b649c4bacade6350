import numpy as np
import pytest
import torch

from perception.errors import SensorFileError
from perception.tools.tracking.reid_train import train_reid
from perception.tracking.reid import CnnEncoder, CropSet, build_net, save_checkpoint


def _crops(rng, n, colour):
    out = []
    for _ in range(n):
        c = np.zeros((40, 16, 3), np.uint8)
        c[:20] = colour
        c[20:] = (40, 40, 40)
        out.append(np.clip(c + rng.normal(0, 8, c.shape), 0, 255).astype(np.uint8))
    return out


def test_checkpoint_roundtrip_and_unit_features(tmp_path):
    torch.manual_seed(0)
    net = build_net(64)
    path = tmp_path / "r.pt"
    size = save_checkpoint(net, path, 64, {"note": "test"})
    assert size < 20e6
    enc = CnnEncoder.load(path)
    f = enc.encode(_crops(np.random.default_rng(0), 3, (0, 0, 200)))
    assert f.shape == (3, 64) and np.allclose(np.linalg.norm(f, axis=1), 1.0, atol=1e-5)
    assert enc.encode([]).shape == (0, 64)


def test_missing_or_bad_checkpoint(tmp_path):
    with pytest.raises(SensorFileError, match="nothere.pt"):
        CnnEncoder.load(tmp_path / "nothere.pt")
    bad = tmp_path / "bad.pt"
    torch.save({"something": 1}, bad)
    with pytest.raises(SensorFileError, match="not a ReidNet"):
        CnnEncoder.load(bad)


def test_triplet_training_separates_two_colours():
    rng = np.random.default_rng(1)
    from perception.tracking.reid import _prepare

    crops = _crops(rng, 24, (0, 0, 200)) + _crops(rng, 24, (200, 0, 0)) + _crops(rng, 24, (0, 200, 0))
    labels = np.repeat([0, 1, 2], 24)
    data = CropSet(_prepare(crops), labels, np.zeros(72, np.int64), np.tile(np.arange(24) * 30, 3),
                   np.zeros(72, np.int64))
    net, stats = train_reid(data, epochs=3, p_ids=3, k_crops=4, threads=1)
    assert stats["val_rank1_pct"] >= 90.0


def _cropset(n_ids=3, per=12, frames_apart=30):
    from perception.tracking.reid import _prepare_u8

    rng = np.random.default_rng(2)
    colours = [(0, 0, 200), (200, 0, 0), (0, 200, 0), (200, 200, 0)][:n_ids]
    crops = [c for col in colours for c in _crops(rng, per, col)]
    labels = np.repeat(np.arange(n_ids), per)
    frame = np.tile(np.arange(per) * frames_apart, n_ids)
    return CropSet(_prepare_u8(crops), labels, np.zeros(len(labels), np.int64), frame, np.zeros(len(labels), np.int64))


def test_retrieval_scores_perfect_random_and_protocol():
    from perception.tracking.reid import retrieval_scores

    data = _cropset()
    idx = np.arange(len(data.labels))
    onehot = np.eye(3, dtype=np.float32)[data.labels]
    assert retrieval_scores(onehot, data, idx) == {"rank1_pct": 100.0, "map_pct": 100.0}
    # all features equal: ties -> the first gallery crop (label 0), so rank-1 is about a third
    flat = np.ones((len(idx), 4), np.float32) / 2
    r = retrieval_scores(flat, data, idx)
    assert r["rank1_pct"] < 50
    # the protocol: a crop of the same camera fewer than 20 frames away is never the answer
    close = _cropset(frames_apart=1)
    onehot2 = np.eye(3, dtype=np.float32)[close.labels]
    assert np.isnan(retrieval_scores(onehot2, close, np.arange(len(close.labels)))["rank1_pct"])


def test_evaluation_seeds_are_refused():
    from perception.errors import ConfigError
    from perception.tools.tracking.cli_train import parse_seeds
    from perception.tracking.reid import check_training_seed

    with pytest.raises(ConfigError, match="evaluation seed"):
        check_training_seed("basketball-4", 15)
    with pytest.raises(ConfigError, match="--seeds"):
        parse_seeds("basketball-4:101-103,soccer-8:33")
    with pytest.raises(ConfigError, match="rig must be"):
        parse_seeds("hockey:1-2")
    assert parse_seeds("basketball-4:101-102,soccer-8:41/45") == [("basketball-4", 101), ("basketball-4", 102),
                                                                   ("soccer-8", 41), ("soccer-8", 45)]
    check_training_seed("soccer-8", 15)  # soccer seed 15 is not an evaluation seed of soccer-8


def test_augment_keeps_shape_range_and_is_seeded():
    from perception.tracking.reid import _as_input, augment

    x = torch.from_numpy(_as_input(_cropset().images[:16]))
    a = augment(x.clone(), torch.Generator().manual_seed(3))
    b = augment(x.clone(), torch.Generator().manual_seed(3))
    assert a.shape == x.shape and torch.equal(a, b)
    assert float(a.min()) >= -0.5 and float(a.max()) <= 0.5
    assert float((a - x).abs().mean()) > 0.01


def test_concat_cropsets_keeps_identities_apart():
    from perception.tracking.reid import concat_cropsets

    a, b = _cropset(2), _cropset(3)
    c = concat_cropsets([a, b])
    assert len(c.labels) == len(a.labels) + len(b.labels)
    assert len(np.unique(c.labels)) == 5 and c.sequence.tolist() == [0] * len(a.labels) + [1] * len(b.labels)


def test_widths_roundtrip_and_resume(tmp_path):
    from perception.errors import ConfigError

    data = _cropset(4, 10)
    state = tmp_path / "s.state"
    net, stats = train_reid(data, epochs=2, p_ids=3, k_crops=3, threads=1, widths=(8, 8, 16, 16), steps_per_epoch=3,
                            use_augment=True, state_path=state, val_mask=data.labels == 3)
    assert state.exists() and len(stats["history"]) == 2 and "val_combined_map_pct" in stats
    path = tmp_path / "w.pt"
    save_checkpoint(net, path, 64, {}, (8, 8, 16, 16))
    crops = _crops(np.random.default_rng(5), 2, (0, 0, 200))
    enc = CnnEncoder.load(path)
    from perception.tracking.reid import _prepare

    with torch.inference_mode():
        ref = net(torch.from_numpy(_prepare(crops)))
    assert np.allclose(enc.encode(crops), ref.numpy(), atol=1e-5)
    # resuming a finished run trains nothing more and gives the same weights
    net2, stats2 = train_reid(data, epochs=2, p_ids=3, k_crops=3, threads=1, widths=(8, 8, 16, 16), steps_per_epoch=3,
                              use_augment=True, state_path=state, val_mask=data.labels == 3)
    assert stats2["history"] == stats["history"]
    assert all(torch.equal(p, q) for p, q in zip(net.state_dict().values(), net2.state_dict().values(), strict=True))
    with pytest.raises(ConfigError, match="resume"):
        train_reid(data, epochs=3, p_ids=3, k_crops=3, threads=1, widths=(8, 8, 16, 16), steps_per_epoch=3,
                   use_augment=True, state_path=state, val_mask=data.labels == 3)


@pytest.mark.slow
def test_shipped_checkpoint_beats_histogram_on_unseen_people():
    """The shipped CNN on a basketball sequence it never saw (seed 150: other people): better mAP than the
    colour histogram (ground-truth crops, the retrieval protocol of training)."""
    from perception.tools.tracking.reid_train import collect_crops
    from perception.tracking.reid import _as_input, _histogram_features, retrieval_scores

    data = collect_crops([{"rig": "basketball-4", "players": 10, "seconds": 4, "seed": 150}], every=2)
    idx = np.arange(len(data.labels))
    enc = CnnEncoder.load(None)
    with torch.inference_mode():
        emb = enc.net(torch.from_numpy(_as_input(data.images))).numpy()
    cnn = retrieval_scores(emb, data, idx)
    hist = retrieval_scores(_histogram_features(data, idx), data, idx)
    assert cnn["map_pct"] > hist["map_pct"] + 10
