"""The compiled multi-view consistency step (`perception.pose.consistency_kernels`) against its numpy path:
the same confidences, swaps, errors and agreeing views on scenes with gross errors, limb swaps, missing views
and uneven confidences; the DLT point solver against ``numpy.linalg.eigh``."""

from __future__ import annotations

import numpy as np
import pytest

import perception.pose.pose2d_consistency as pc
from perception.pose import consistency_kernels as ck
from perception.sim.rig import preset_rig
from perception.skeleton import FLIP_PAIRS

pytestmark = pytest.mark.skipif(not ck.HAVE_NUMBA, reason="numba is not installed (the numpy path is the only one)")


def _boxes(skeletons: np.ndarray) -> np.ndarray:
    c = skeletons.mean(axis=1)
    c[:, 2] = 0.9
    return np.concatenate([c, np.tile([0.6, 0.5, 1.8, 0.3], (len(c), 1))], axis=1)


def _damaged(rig, skeletons, seed: int) -> np.ndarray:
    """2D poses of the skeletons in every camera (outside the image: missing) with pixel noise, random
    confidences, a few dropped views, confident gross errors and single-view limb swaps."""
    rng = np.random.default_rng(seed)
    P, V = len(skeletons), len(rig.cameras)
    pose2d = np.zeros((P, V, 15, 3))
    for v, cam in enumerate(rig.cameras):
        for p in range(P):
            uv, z = cam.project(skeletons[p], return_depth=True)
            pose2d[p, v, :, :2] = uv + rng.normal(0, 1.0, uv.shape)
            pose2d[p, v, :, 2] = np.where(cam.in_image(uv, z), rng.uniform(0.3, 1.0, 15), 0.0)
    pose2d[..., 2] *= rng.random((P, V, 1)) > 0.15  # a view misses the player
    gross = rng.random((P, V, 15)) < 0.08
    pose2d[..., :2] += gross[..., None] * rng.normal(0, 40.0, (P, V, 15, 2))
    for p, v in zip(*np.nonzero(rng.random((P, V)) < 0.1), strict=True):
        a, b = FLIP_PAIRS[rng.integers(len(FLIP_PAIRS))]
        pose2d[p, v, [a, b]] = pose2d[p, v, [b, a]]
    return pose2d


def _skeletons(skeletons: np.ndarray, seed: int, players: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    pick = skeletons[rng.integers(len(skeletons), size=players)]
    shift = np.concatenate([rng.uniform(-8, 8, (players, 2)), np.zeros((players, 1))], axis=1)
    return pick - pick.mean(axis=1, keepdims=True) * [1, 1, 0] + shift[:, None, :]


@pytest.mark.parametrize("rig_name,seed", [("basketball-4", 1), ("basketball-4", 2), ("soccer-16", 3)])
def test_compiled_path_equals_the_numpy_path(monkeypatch, skeletons, rig_name, seed):
    rig = preset_rig(rig_name)
    sk = _skeletons(skeletons, seed, 8)
    pose2d, boxes = _damaged(rig, sk, seed), _boxes(sk)
    fast = pc.make_consistent(pose2d, rig.cameras, boxes)
    monkeypatch.setattr(pc, "HAVE_NUMBA", False)
    ref = pc.make_consistent(pose2d, rig.cameras, boxes)
    assert ref.lowered > 0 and ref.swapped > 0  # the scene exercises both decisions
    assert (fast.swapped, fast.lowered) == (ref.swapped, ref.lowered)
    assert np.array_equal(fast.agree, ref.agree)
    assert np.array_equal(np.isnan(fast.error), np.isnan(ref.error))
    assert np.abs(fast.pose2d - ref.pose2d).max() <= 1e-9
    fin = np.isfinite(ref.error)
    assert np.array_equal(fin, np.isfinite(fast.error))
    assert np.abs(fast.error[fin] - ref.error[fin]).max() <= 1e-9


def test_undistortion_equals_the_cameras(skeletons):
    rig = preset_rig("basketball-4")
    pose2d = _damaged(rig, _skeletons(skeletons, 4, 5), 4)
    dist = np.array([[-0.2, 0.05, 1e-3, -1e-3, 0.01]] * len(rig.cameras))
    cams = [type(c)(c.camera_id, c.K, c.R, c.T, c.width, c.height, d) for c, d in zip(rig.cameras, dist, strict=True)]
    xy = ck.undistort_views(pose2d, np.stack([c.K for c in cams]), dist, 20)
    for v, cam in enumerate(cams):
        seen = pose2d[:, v, :, 2] > 0
        assert np.array_equal(xy[:, v][seen], cam.undistort_normalized(pose2d[:, v][seen][:, :2]))
        assert (xy[:, v][~seen] == 0).all()


def test_point_solver_matches_eigh_and_survives_close_eigenvalues():
    rng = np.random.default_rng(0)
    for k in range(300):
        A = rng.normal(size=(4, 4))
        ev, vec = np.linalg.eigh(A @ A.T)
        ev = np.sort(ev)
        ev[0] = ev[1] * (1e-6 if k % 3 == 0 else 0.02 if k % 3 == 1 else 0.9)  # fast / slow / Jacobi
        M = (vec * ev) @ vec.T
        _, ref = np.linalg.eigh(M)
        want = ref[:3, 0] / ref[3, 0]
        X = np.empty(3)
        ck.least_vector(M, X, np.zeros((6, 4)))
        tol = 1e-7 if k % 3 == 2 else 1e-10  # close eigenvalues: the eigenvector itself is ill-conditioned
        assert np.abs(X - want).max() <= tol * max(1.0, np.abs(want).max())
