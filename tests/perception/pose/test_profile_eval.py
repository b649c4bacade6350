"""Body-profile scoring of ``courtside eval pose --profiles`` against the ground-truth poses."""

import numpy as np

from perception.evaluation.pose import profile_metrics


def _frames(skeletons, n=8, seed=0):
    rng = np.random.default_rng(seed)
    gt = np.concatenate([skeletons + rng.normal(0, 0.003, skeletons.shape) for _ in range(n)])
    pids = np.tile(np.arange(1, len(skeletons) + 1), n)
    fids = np.repeat(np.arange(n), len(skeletons))
    return gt, pids, fids


def test_perfect_poses_give_zero_profile_error(skeletons):
    gt, pids, fids = _frames(skeletons)
    m = profile_metrics(gt, np.ones(gt.shape[:2]), gt, pids, fids, min_frames=5)
    assert m["players"] >= 2 and m["published"] == m["players"]  # (a player in mid-stride gives no height)
    assert m["height_mae_mm"] == 0.0 and m["bone_mae_mm"] == 0.0 and 0 < m["confidence_mean"] <= 1


def test_scaled_poses_give_the_scaled_error(skeletons):
    gt, pids, fids = _frames(skeletons)
    foot = gt[:, :, 2:].min(axis=1, keepdims=True)
    pred = gt.copy()
    pred[:, :, 2:] = foot + 1.1 * (gt[:, :, 2:] - foot)  # 10 % taller, same footprint
    m = profile_metrics(pred, np.ones(gt.shape[:2]), gt, pids, fids, min_frames=5)
    span = np.median(gt[:, :, 2].max(1) - gt[:, :, 2].min(1))
    assert abs(m["height_mae_mm"] - 100.0 * span) < 15.0  # 10 % of the joint span, in mm
    assert m["bone_mae_mm"] > 5.0
    # low-confidence poses publish no profile
    none = profile_metrics(gt, np.zeros(gt.shape[:2]), gt, pids, fids, min_frames=5)
    assert none["published"] == 0 and np.isnan(none["height_mae_mm"])
