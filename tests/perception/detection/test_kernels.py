"""The detector's compiled node-to-court transform gives the numpy product's points."""

import numpy as np

from perception.detection import kernels
from perception.types import LidarNode


def test_compiled_transform_matches_the_node_transform():
    rng = np.random.default_rng(0)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    node = LidarNode("n", q, np.array([3.0, -2.0, 4.5]))
    pts = rng.uniform(-20, 20, (5000, 4)).astype(np.float32)
    got = kernels.to_court(pts, node.rotation, node.translation)
    np.testing.assert_allclose(got, node.to_court(pts), atol=1e-4)
    assert got.dtype == np.float32 and np.array_equal(got[:, 3], pts[:, 3])


def test_floor_fit_is_unchanged_by_the_sum_form_of_its_normal_equations():
    from perception.detection.floor import fit_floor

    rng = np.random.default_rng(1)
    xy = rng.uniform(-15, 15, (40000, 2))
    z = 0.01 * xy[:, 0] - 0.02 * xy[:, 1] + 0.05 + rng.normal(0, 0.005, len(xy))
    people = np.c_[rng.uniform(-5, 5, (3000, 2)), rng.uniform(0.2, 1.9, 3000)]
    fl = fit_floor(np.r_[np.c_[xy, z], people])
    assert abs(fl.a - 0.01) < 1e-3 and abs(fl.b + 0.02) < 1e-3 and abs(fl.c - 0.05) < 3e-3
