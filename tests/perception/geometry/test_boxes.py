import numpy as np
import pytest

from perception.geometry.boxes import box_corners, diou3d, diou3d_matrix, iou3d


def test_identical_boxes():
    b = np.array([1.0, 2.0, 0.9, 0.6, 0.5, 1.8, 0.3])
    assert iou3d(b, b) == pytest.approx(1.0)
    assert diou3d(b, b) == pytest.approx(1.0)


def test_half_overlap_hand_computed():
    # unit cubes shifted by 0.5 m along x: intersection 0.5, union 1.5 -> IoU 1/3
    a = np.array([0.0, 0.0, 0.5, 1.0, 1.0, 1.0, 0.0])
    b = np.array([0.5, 0.0, 0.5, 1.0, 1.0, 1.0, 0.0])
    assert iou3d(a, b) == pytest.approx(1 / 3)
    # farthest corners: x from -0.5 to 1.0, y and z spans 1 -> rho^2 = 1.5^2 + 1 + 1 = 4.25
    g = 0.5 * (1 / 3 - 0.25 / 4.25 + 1)
    assert diou3d(a, b) == pytest.approx(g)


def test_rotated_overlap():
    # a square rotated by 45 degrees over the same square: intersection is a regular octagon
    a = np.array([0.0, 0.0, 0.5, 1.0, 1.0, 1.0, 0.0])
    b = np.array([0.0, 0.0, 0.5, 1.0, 1.0, 1.0, np.pi / 4])
    octagon = 2 * (np.sqrt(2) - 1)  # area of the intersection of the two unit squares
    assert iou3d(a, b) == pytest.approx(octagon / (2 - octagon))


def test_disjoint_boxes_far_apart_tend_to_zero():
    a = np.array([0.0, 0.0, 0.5, 1.0, 1.0, 1.0, 0.0])
    b = np.array([100.0, 0.0, 0.5, 1.0, 1.0, 1.0, 0.0])
    assert iou3d(a, b) == 0.0
    assert 0.0 <= diou3d(a, b) < 0.01


def test_matrix_matches_pairwise_and_range():
    rng = np.random.default_rng(3)
    a = np.c_[rng.uniform(-2, 2, (5, 2)), np.full(5, 0.9), np.full((5, 2), 0.6), np.full(5, 1.8),
              rng.uniform(-np.pi, np.pi, 5)]
    b = a + np.c_[rng.normal(0, 0.3, (5, 2)), np.zeros((5, 4)), rng.normal(0, 0.2, 5)]
    m = diou3d_matrix(a, b)
    for i in range(5):
        for j in range(5):
            assert m[i, j] == pytest.approx(diou3d(a[i], b[j]))
    assert np.all((m >= 0) & (m <= 1))


def test_corners_shape_and_extent():
    c = box_corners(np.array([0.0, 0.0, 1.0, 2.0, 1.0, 2.0, 0.0]))
    assert c.shape == (8, 3)
    assert np.allclose(c.min(axis=0), [-1.0, -0.5, 0.0])
    assert np.allclose(c.max(axis=0), [1.0, 0.5, 2.0])
