"""The batched histogram encoder against a plain per-crop, per-band oracle (``cv2.calcHist`` with a row mask)."""

import cv2
import numpy as np
import pytest

from perception.tracking.appearance import HAVE_NUMBA, HistogramEncoder, crops_of

PATHS = [False] + ([True] if HAVE_NUMBA else [])
BANDS = (0.0, 0.15, 0.3, 0.55, 0.8, 1.0)


def _oracle(crop: np.ndarray, hue_bins=16, sat_bins=4, val_bins=8, bands=BANDS) -> np.ndarray:
    """One crop's feature: per band rows [int(a h), int(b h)) (at least one row, inside the crop) a masked
    calcHist of hue x saturation and of value, each divided by its total, all square-rooted, unit length."""
    if crop.size == 0:
        return np.zeros((len(bands) - 1) * (hue_bins * sat_bins + val_bins))
    hsv = cv2.cvtColor(np.ascontiguousarray(crop), cv2.COLOR_BGR2HSV)
    h, w = hsv.shape[:2]
    feats = []
    for lo, hi in zip(bands[:-1], bands[1:], strict=True):
        first = min(int(lo * h), h - 1)
        mask = np.zeros((h, w), np.uint8)
        mask[first:max(int(hi * h), first + 1)] = 255
        for ch, size, rng in (([0, 1], [hue_bins, sat_bins], [0, 180, 0, 256]), ([2], [val_bins], [0, 256])):
            hist = cv2.calcHist([hsv], ch, mask, size, rng).ravel().astype(np.float64)
            feats.append(hist / hist.sum())
    f = np.sqrt(np.concatenate(feats))
    return f / np.linalg.norm(f)


def _crops(seed: int = 0) -> list[np.ndarray]:
    """Simulated player crops (two-colour kits with noise), noise crops, tiny and thin crops (bands that
    overlap), views into a larger image and an empty crop."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(20):
        h, w = int(rng.integers(12, 90)), int(rng.integers(5, 40))
        img = np.empty((h, w, 3))
        img[: h // 2], img[h // 2:] = rng.integers(0, 256, 3), rng.integers(0, 256, 3)
        out.append(np.clip(img + rng.normal(0, 12, img.shape), 0, 255).astype(np.uint8))
    out += [rng.integers(0, 256, (h, w, 3), dtype=np.uint8) for h, w in [(1, 1), (1, 7), (2, 3), (3, 1), (5, 4),
                                                                        (6, 6), (7, 2), (13, 1), (200, 90)]]
    big = rng.integers(0, 256, (120, 160, 3), dtype=np.uint8)
    out += [big[10:70, 20:45], big[0:120:1, 100:160], big[50:51, 0:160], big[5:5, 5:9]]
    return out


@pytest.mark.parametrize("compiled", PATHS)
def test_encoder_matches_oracle(compiled):
    crops = _crops()
    f = HistogramEncoder().encode(crops, compiled=compiled)
    ref = np.array([_oracle(c) for c in crops])
    assert f.dtype == np.float32 and f.shape == ref.shape
    assert np.abs(f - ref).max() < 1e-6
    assert not f[-1].any()  # the empty crop
    assert np.allclose(np.linalg.norm(f[:-1], axis=1), 1.0, atol=1e-6)


@pytest.mark.parametrize("compiled", PATHS)
def test_every_colour_bin_as_calchist(compiled):
    """A crop of many random colours (nearly every hue x saturation and value bin edge is hit) and other
    bin counts and bands."""
    img = np.random.default_rng(3).integers(0, 256, (400, 300, 3), dtype=np.uint8)
    for kw in ({}, {"hue_bins": 30, "sat_bins": 3, "val_bins": 5, "bands": (0.0, 0.5, 1.0)},
               {"hue_bins": 7, "sat_bins": 9, "val_bins": 11, "bands": (0.0, 0.1, 0.2, 0.7, 1.0)}):
        enc = HistogramEncoder(**kw)
        f = enc.encode([img, img[::2, ::3], img[7:9]], compiled=compiled)
        ref = np.array([_oracle(c, **kw) for c in (img, img[::2, ::3], img[7:9])])
        assert f.shape == (3, enc.dim) and np.abs(f - ref).max() < 1e-6


def test_compiled_and_numpy_counts_agree_exactly():
    if not HAVE_NUMBA:
        pytest.skip("numba is not installed")
    crops = _crops(seed=5)
    enc = HistogramEncoder()
    assert np.array_equal(enc.encode(crops, compiled=True), enc.encode(crops, compiled=False))


def test_encoder_rejects_non_uint8_crops():
    with pytest.raises(ValueError, match=r"crop 1 must be an \(h, w, 3\) uint8"):
        HistogramEncoder().encode([np.zeros((4, 4, 3), np.uint8), np.zeros((4, 4, 3), np.float32)])
    assert HistogramEncoder().encode([]).shape == (0, HistogramEncoder().dim)


def test_crops_of_clips_like_per_box_rounding():
    rng = np.random.default_rng(1)
    img = np.zeros((50, 80, 3), np.uint8)
    boxes = np.concatenate([rng.uniform(-30, 110, (40, 2)), rng.uniform(-30, 110, (40, 2))], axis=1)
    boxes = np.concatenate([boxes, [[79.5, 49.5, 79.6, 49.6], [-5, -5, -4, -4], [10.0, 10.0, 10.0, 10.0]]])
    for box, crop in zip(boxes, crops_of(img, boxes), strict=True):
        x0 = min(max(int(np.floor(box[0])), 0), 79)
        y0 = min(max(int(np.floor(box[1])), 0), 49)
        x1 = min(max(int(np.ceil(box[2])), x0 + 1), 80)
        y1 = min(max(int(np.ceil(box[3])), y0 + 1), 50)
        assert crop.shape[:2] == (y1 - y0, x1 - x0)
        assert np.shares_memory(crop, img) and crop.__array_interface__["data"][0] == (
            img.__array_interface__["data"][0] + (y0 * 80 + x0) * 3)
    assert crops_of(img, np.zeros((0, 4))) == []
    with pytest.raises(ValueError, match="finite"):
        crops_of(img, np.array([[0.0, 0.0, np.nan, 5.0]]))


def test_detection_crops_view_by_view_and_missing_images():
    from types import SimpleNamespace

    from perception.tracking.appearance import detection_crops, detection_features
    from perception.types import Detections

    rng = np.random.default_rng(2)
    images = {"a": rng.integers(0, 256, (40, 60, 3), dtype=np.uint8), "c": rng.integers(0, 256, (30, 50, 3),
                                                                                          dtype=np.uint8)}
    b2 = np.concatenate([rng.uniform(-10, 30, (4, 3, 2)), rng.uniform(20, 70, (4, 3, 2))], axis=2)
    valid = rng.random((4, 3)) < 0.7
    valid[0] = True
    det = Detections(3, 0, np.zeros((4, 7)), np.ones(4), ("a", "b", "c"), b2, valid)
    frame = SimpleNamespace(images=images, rig=None)
    cams, v, crops = detection_crops(det, frame)
    expect = [(r, ci) for ci, cid in enumerate(cams) if cid in images for r in range(4) if valid[r, ci]]
    assert cams == ("a", "b", "c") and [(r, ci) for r, ci, _ in crops] == expect
    assert not v[:, 1].any() and np.array_equal(v[:, [0, 2]], valid[:, [0, 2]]) and valid[0, 1]  # input kept
    for r, ci, crop in crops:
        assert [c.shape for c in crops_of(images[cams[ci]], b2[r:r + 1, ci])] == [crop.shape]
    f, fv = detection_features(det, frame, HistogramEncoder())
    assert f.shape == (4, 3, HistogramEncoder().dim) and np.array_equal(fv, v)
    for r, ci, crop in crops:
        assert np.abs(f[r, ci] - _oracle(crop)).max() < 1e-6
    assert not f[~v].any()
