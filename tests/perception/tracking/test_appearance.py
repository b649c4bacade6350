import numpy as np

from perception.geometry.camera import Camera, look_at_rotation
from perception.tracking.appearance import HistogramEncoder, crops_of, project_views
from perception.types import Rig


def _person(h=60, w=24, shirt=(0, 0, 200), shorts=(200, 200, 200), seed=0):
    rng = np.random.default_rng(seed)
    img = np.zeros((h, w, 3), np.uint8)
    img[: h // 2] = shirt
    img[h // 2:] = shorts
    return np.clip(img + rng.normal(0, 6, img.shape), 0, 255).astype(np.uint8)


def test_histogram_separates_kits_and_is_unit_length():
    enc = HistogramEncoder()
    f = enc.encode([_person(seed=1), _person(seed=2), _person(shirt=(200, 0, 0), seed=3)])
    assert f.shape == (3, enc.dim)
    assert np.allclose(np.linalg.norm(f, axis=1), 1.0, atol=1e-5)
    assert f[0] @ f[1] > 0.9 > f[0] @ f[2]


def test_project_views_occlusion():
    R = look_at_rotation(np.array([0.0, -15.0, 3.0]), np.array([0.0, 0.0, 1.0]))
    cam = Camera("c0", np.array([[500, 0, 320], [0, 500, 240], [0, 0, 1.0]]), R,
                 -R @ np.array([0.0, -15.0, 3.0]), 640, 480)
    rig = Rig("t", "basketball", (), (cam,))
    boxes = np.array([[0.0, 0.0, 0.9, 0.5, 0.5, 1.8, 0.0], [0.05, 3.0, 0.9, 0.5, 0.5, 1.8, 0.0],
                      [4.0, 0.0, 0.9, 0.5, 0.5, 1.8, 0.0]])
    ids, b2, valid = project_views(boxes, rig)
    assert ids == ("c0",) and b2.shape == (3, 1, 4)
    assert valid[:, 0].tolist() == [True, False, True]  # the second stands right behind the first
    crops = crops_of(np.zeros((480, 640, 3), np.uint8), b2[:, 0])
    assert all(c.shape[0] > 10 for c in crops)


def test_combined_encoder_cosine_is_weighted_mean():
    import pytest

    from perception.tracking.appearance import CombinedEncoder

    class Fixed:
        def __init__(self, table):
            self.table, self.dim = table, table.shape[1]

        def encode(self, crops):
            return self.table[: len(crops)]

    a = np.array([[1.0, 0.0], [0.6, 0.8]], np.float32)
    b = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], np.float32)
    enc = CombinedEncoder([Fixed(a), Fixed(b)], [3.0, 1.0])
    f = enc.encode([_person(), _person()])
    assert enc.dim == 5 and f.shape == (2, 5)
    assert np.allclose(np.linalg.norm(f, axis=1), 1.0, atol=1e-6)
    assert f[0] @ f[1] == pytest.approx(0.75 * 0.6 + 0.25 * 0.0, abs=1e-6)
    assert enc.encode([]).shape == (0, 5)
    with pytest.raises(ValueError, match="positive weights"):
        CombinedEncoder([Fixed(a)], [1.0, 2.0])
    hist = CombinedEncoder([HistogramEncoder(), HistogramEncoder()])
    g = hist.encode([_person(seed=1), _person(seed=2)])
    h = HistogramEncoder().encode([_person(seed=1), _person(seed=2)])
    assert g[0] @ g[1] == pytest.approx(h[0] @ h[1], abs=1e-5)
