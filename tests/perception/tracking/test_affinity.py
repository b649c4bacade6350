import numpy as np
import pytest

from perception.geometry.boxes import diou3d, diou3d_pairs, iou3d, iou3d_pairs
from perception.tracking.affinity import appearance_affinity, diou_pairs, fuse, geometry_affinity
from perception.tracking.memory import FeatureBank


def _boxes(rng, n):
    return np.c_[rng.uniform(-3, 3, (n, 2)), rng.uniform(0.8, 1.0, n), rng.uniform(0.3, 1.2, (n, 2)),
                 rng.uniform(1.5, 2.0, n), rng.uniform(-np.pi, np.pi, n)]


def test_vectorised_iou_matches_scalar():
    rng = np.random.default_rng(4)
    a = _boxes(rng, 60)
    b = a + np.c_[rng.normal(0, 0.3, (60, 2)), rng.normal(0, 0.05, 60), np.zeros((60, 3)), rng.normal(0, 0.5, 60)]
    b[:10] = a[:10]  # identical boxes
    b[10:20, 6] = a[10:20, 6] + np.pi / 2  # crossed boxes
    b[40:45] = a[40:45]  # touching side by side, and one inside the other
    b[40:45, :2] = a[40:45, :2] + a[40:45, 3:4] * np.c_[np.cos(a[40:45, 6]), np.sin(a[40:45, 6])]
    b[45:50] = a[45:50]
    b[45:50, 3:5] = a[45:50, 3:5] * 0.5
    ref_iou = np.array([iou3d(x, y) for x, y in zip(a, b, strict=True)])
    ref_g = np.array([diou3d(x, y) for x, y in zip(a, b, strict=True)])
    assert np.allclose(iou3d_pairs(a, b), ref_iou, atol=1e-12, rtol=0)
    assert np.allclose(diou3d_pairs(a, b), ref_g, atol=1e-12, rtol=0)
    # the tracker's faster DIoU: the same values, including tall / short and vertically offset pairs
    b[20:30, 5] = a[20:30, 5] * 0.6
    b[30:40, 2] = a[30:40, 2] + 0.7
    ref_g = np.array([diou3d(x, y) for x, y in zip(a, b, strict=True)])
    assert np.allclose(diou_pairs(a, b), ref_g, atol=1e-12, rtol=0)
    assert np.allclose(diou_pairs(b, a), ref_g, atol=1e-12, rtol=0)
    assert diou_pairs(a[:0], b[:0]).shape == (0,)


def test_gate_and_fusion():
    d = np.array([[0.0, 0.0, 0.9, 0.5, 0.5, 1.8, 0.0], [5.0, 0.0, 0.9, 0.5, 0.5, 1.8, 0.0]])
    t = np.array([[0.1, 0.0, 0.9, 0.5, 0.5, 1.8, 0.0]])
    g = geometry_affinity(d, t, 1.0)
    assert g[0, 0] > 0.8 and g[1, 0] == -1.0
    s = fuse(g, np.array([[0.2], [0.9]]), 0.5, "2d+3d")
    assert s[0, 0] == pytest.approx(0.5 * g[0, 0] + 0.1) and s[1, 0] == -1.0


def test_appearance_topk_and_fallback():
    bank = FeatureBank(4, 2, max_frames=10)
    bank.add(np.array([[1.0, 0.0], [0.0, 1.0]]), frame_id=0)
    bank.add(np.array([[1.0, 0.0]]), frame_id=1)
    feats = np.array([[[1.0, 0.0], [0.0, 1.0]], [[1.0, 0.0], [0.0, 0.0]]], dtype=np.float32)
    valid = np.array([[True, False], [False, False]])
    fb = np.full((2, 1), 0.3)
    s = appearance_affinity(feats, valid, bank.features[None], bank.valid(2)[None], 2, fb)
    assert s[0, 0] == pytest.approx(1.0)  # top-2 of view 0: both 1.0 -> (1 + 1) / 2
    assert s[1, 0] == pytest.approx(0.3)  # no valid view -> fallback
    s3 = appearance_affinity(feats, valid, bank.features[None], bank.valid(2)[None], 4, fb)
    assert s3[0, 0] == pytest.approx(0.3)  # fewer than k features in the bank -> fallback
    assert bank.count(20) == 0  # forgotten after l frames
