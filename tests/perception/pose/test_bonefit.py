"""Fitting poses to a player's own bone lengths (pose.bone_fit)."""

import numpy as np

from perception.pose import make_pose_estimator
from perception.pose.bonefit import fit_bone_lengths, fit_sequence, symmetric_lengths
from perception.pose.config import PoseConfig
from perception.skeleton import BONES, SYMMETRIC_BONES

from .test_estimator import _scene


def _lengths(x):
    return np.stack([np.linalg.norm(x[..., c, :] - x[..., p, :], axis=-1) for p, c in BONES], -1)


def test_the_fit_imposes_the_lengths_and_leaves_a_right_skeleton_alone(skeletons):
    true = _lengths(skeletons)
    np.testing.assert_allclose(fit_bone_lengths(skeletons, true), skeletons, atol=1e-9)
    rng = np.random.default_rng(0)
    noisy = skeletons + rng.normal(0, 0.03, skeletons.shape)
    fitted = fit_bone_lengths(noisy, true, iters=20)
    assert np.abs(_lengths(fitted) - true).max() < 2e-3  # every bone (not just the last swept) near its length
    err = lambda x: np.linalg.norm(x - skeletons, axis=-1).mean()  # noqa: E731
    assert err(fitted) < err(noisy)
    # a NaN length leaves that bone's joints to the other bones
    keep = true.copy()
    keep[:, :] = np.nan
    np.testing.assert_allclose(fit_bone_lengths(noisy, keep), noisy)


def test_a_sharp_joint_stays_and_the_uncertain_one_moves(skeletons):
    x = skeletons[:1].copy()
    p, c = BONES[3]  # l_shoulder -> l_elbow
    target = _lengths(x)
    x[0, c] += 0.1 * (x[0, c] - x[0, p]) / np.linalg.norm(x[0, c] - x[0, p])  # elbow 10 cm too far out
    mob = np.ones((1, 15))
    mob[0, p] = 1e-6
    out = fit_bone_lengths(x, target, mob, iters=1)
    assert np.linalg.norm(out[0, p] - x[0, p]) < 1e-4  # the sharp shoulder did not move
    assert abs(np.linalg.norm(out[0, c] - out[0, p]) - target[0, 3]) < 1e-6


def test_symmetric_lengths_average_left_and_right():
    L = np.arange(14, dtype=float)[None]
    s = symmetric_lengths(L)
    for a, b in SYMMETRIC_BONES:
        assert s[0, a] == s[0, b] == 0.5 * (a + b)
    L[0, 2] = np.nan
    assert symmetric_lengths(L)[0, 2] == symmetric_lengths(L)[0, 8] == 8.0


def test_fit_sequence_is_causal_and_converges_to_the_player_bones(skeletons):
    rng = np.random.default_rng(1)
    frames = 30
    gt = np.repeat(skeletons[None], frames, 0).reshape(-1, 15, 3)
    pid = np.tile([4, 5, 6], frames)
    fid = np.repeat(np.arange(frames), 3)
    noisy = gt + rng.normal(0, 0.025, gt.shape)
    out = fit_sequence(noisy, np.full((len(gt), 15), 0.9), None, pid, fid, min_frames=5)
    np.testing.assert_allclose(out[: 4 * 3], noisy[: 4 * 3])  # the first four frames of each player: no history
    err = lambda x: np.linalg.norm(x - gt[-30:], axis=-1).mean()  # noqa: E731
    assert err(out[-30:]) < 0.9 * err(noisy[-30:])
    true = symmetric_lengths(_lengths(skeletons))
    assert np.abs(_lengths(out[-3:]) - true).mean() < 0.012


def _jitter(pose2d, rng, px=0.3):
    out = pose2d.copy()
    out[..., :2] += rng.normal(0, px, out[..., :2].shape).astype(np.float32)
    return out


def test_the_stage_publishes_fitted_poses_and_profiles_of_the_raw_ones(rig, skeletons, project_all):
    frame, tracks = _scene(rig, skeletons, project_all)
    raw = make_pose_estimator(PoseConfig(bone_fit=False), rig, checkpoint=None, variant="triangulation")
    fit = make_pose_estimator(PoseConfig(bone_fit_min_frames=2), rig, checkpoint=None, variant="triangulation")
    rng = np.random.default_rng(2)
    for k in range(4):
        # a noisy 2D detector: the triangulated bones wobble frame to frame
        f = type(frame)(frame.frame_id + k, frame.t_capture_us + k * 50_000, frame.clouds, frame.images, frame.rig,
                        pose2d={c: _jitter(v, rng) for c, v in frame.pose2d.items()},
                        pose2d_ids=frame.pose2d_ids, clouds_in_court_frame=True)
        a, b = raw.step(f, tracks), fit.step(f, tracks)
        same = all(np.allclose(a.poses[t].joints, b.poses[t].joints) for t in a.poses)
        assert same == (k == 0)  # the first frame has one pose of history: nothing imposed yet
    for t in (10, 11, 12):  # both profiles saw the same raw poses
        np.testing.assert_allclose(raw.profile_tracker.bone_lengths(t, 1), fit.profile_tracker.bone_lengths(t, 1))
