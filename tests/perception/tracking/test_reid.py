import numpy as np
import pytest

torch = pytest.importorskip("torch")

from perception.errors import SensorFileError  # noqa: E402
from perception.tracking.reid import CnnEncoder, CropSet, build_net, save_checkpoint, train_reid  # noqa: E402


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
