"""The tracker's compiled kernels agree with the numpy paths they replace; the memory bank's ring write."""

from __future__ import annotations

import numpy as np
import pytest

from perception.tracking import kernels
from perception.tracking.affinity import appearance_affinity, diou_pairs, geometry_affinity
from perception.tracking.kalman import KalmanModel
from perception.tracking.memory import FeatureBank

needs_numba = pytest.mark.skipif(not kernels.HAVE_NUMBA, reason="numba is not installed: only the numpy path runs")


def _boxes(rng: np.random.Generator, k: int, spread: float) -> np.ndarray:
    b = np.zeros((k, 7))
    b[:, :2] = rng.uniform(-spread, spread, (k, 2))
    b[:, 2] = rng.uniform(0.8, 1.0, k)
    b[:, 3:5] = rng.uniform(0.3, 0.9, (k, 2))
    b[:, 5] = rng.uniform(1.5, 2.0, k)
    b[:, 6] = rng.uniform(-4.0, 4.0, k)
    return b


def _both(monkeypatch, fn, *args, **kwargs):
    """``fn(*args, **kwargs)`` compiled, then on the numpy path."""
    fast = fn(*args, **kwargs)
    with monkeypatch.context() as m:
        m.setattr(kernels, "HAVE_NUMBA", False)
        slow = fn(*args, **kwargs)
    return fast, slow


@needs_numba
def test_diou_kernels_equal_the_numpy_path(monkeypatch):
    rng = np.random.default_rng(3)
    a = _boxes(rng, 60, 0.6)
    for b in (_boxes(rng, 60, 0.6), a.copy(), a + np.array([0, 0, 0, 0, 0, 0, np.pi / 2])):  # overlapping,
        # identical, and a quarter turn (collinear edges)
        fast, slow = _both(monkeypatch, diou_pairs, a, b)
        np.testing.assert_array_equal(fast, slow)
        assert ((fast >= 0) & (fast <= 1)).all() and (fast > 0.6).any()  # overlapping pairs: the IoU part
        fast, slow = _both(monkeypatch, geometry_affinity, a[:12], b, np.linspace(0.2, 1.2, len(b)))
        np.testing.assert_array_equal(fast, slow)
        assert (fast == -1).any() and (fast >= 0).any()  # both sides of the gate


@needs_numba
def test_appearance_kernel_equals_the_numpy_path(monkeypatch):
    rng = np.random.default_rng(4)
    for _ in range(20):
        n, m, c, k, d = rng.integers(1, 10), rng.integers(1, 15), rng.integers(1, 5), 16, 24
        f = rng.normal(size=(n, c, d)).astype(np.float32) + 0.5
        f /= np.linalg.norm(f, axis=2, keepdims=True)
        b = rng.normal(size=(m, k, d)).astype(np.float32) + 0.5
        b /= np.linalg.norm(b, axis=2, keepdims=True)
        valid, bank_valid = rng.random((n, c)) < 0.7, rng.random((m, k)) < rng.uniform(0.1, 1.0)
        fallback, pairs = rng.uniform(-1, 1, (n, m)), rng.random((n, m)) < 0.6
        for top_k in (1, 3, 16):
            fast, slow = _both(monkeypatch, appearance_affinity, f, valid, b, bank_valid, top_k, fallback,
                               pairs=pairs, floor=0.6)
            np.testing.assert_array_equal(fast, slow)


@needs_numba
def test_kalman_kernel_equals_the_numpy_update(monkeypatch):
    rng = np.random.default_rng(5)
    for motion in ("cv", "ca"):
        model = KalmanModel.build(motion, 0.1, 2.0, 0.1)
        x, P = model.initiate(rng.normal(size=(7, 3)))
        for _ in range(5):
            x, P = model.predict(x, P)
            z = x[:, :3] + rng.normal(0, 0.1, (7, 3))
            (xf, Pf), (xs, Ps) = _both(monkeypatch, model.update, x, P, z)
            np.testing.assert_allclose(xf, xs, rtol=0, atol=1e-12)
            np.testing.assert_allclose(Pf, Ps, rtol=0, atol=1e-12)
            x, P = xf, Pf


def test_bank_ring_write_matches_a_row_by_row_write():
    rng = np.random.default_rng(6)
    bank = FeatureBank(5, 3, max_frames=100)
    ref_f, ref_t, nxt = np.zeros((5, 3), np.float32), np.full(5, -(2 ** 62)), 0
    for frame in range(12):
        f = rng.normal(size=(int(rng.integers(0, 8)), 3))  # float64 and more rows than slots, too
        bank.add(f, frame)
        for row in f[-5:]:
            ref_f[nxt], ref_t[nxt] = row, frame
            nxt = (nxt + 1) % 5
        np.testing.assert_array_equal(bank.features, ref_f)
        np.testing.assert_array_equal(bank.frames[bank.filled()], ref_t[ref_t > -(2 ** 62)])
    bank.add(np.ones(3, np.float32), 12)  # one feature as a vector
    assert bank.count(12) == 5 and (bank.features == 1).all(axis=1).sum() == 1
