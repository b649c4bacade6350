"""The 3D left / right mirror check after the network (perception.pose.pose_mirror)."""

import numpy as np

from perception.pose.pose2d_flips import flip_left_right
from perception.pose.pose_mirror import MirrorCheck, evidence_terms, facing, unmirror_samples
from perception.skeleton import JOINT_NAMES

J = {n: i for i, n in enumerate(JOINT_NAMES)}


def walker(yaw: float = 0.0, at=(0.0, 0.0)) -> np.ndarray:
    """A (15, 3) skeleton facing +x turned by ``yaw``: knees bent forwards, elbows back, nose in front."""
    local = {  # x forward, y left, z up
        "neck": (0, 0, 1.45), "nose": (0.09, 0, 1.6), "mid_hip": (0, 0, 0.95),
        "l_shoulder": (0, 0.19, 1.42), "l_elbow": (-0.06, 0.22, 1.14), "l_wrist": (0.05, 0.22, 0.9),
        "l_hip": (0, 0.1, 0.95), "l_knee": (0.08, 0.11, 0.52), "l_ankle": (0, 0.11, 0.08),
    }
    for side in ("shoulder", "elbow", "wrist", "hip", "knee", "ankle"):
        x, y, z = local[f"l_{side}"]
        local[f"r_{side}"] = (x, -y, z)
    c, s = np.cos(yaw), np.sin(yaw)
    out = np.zeros((15, 3))
    for name, (x, y, z) in local.items():
        out[J[name]] = (at[0] + c * x - s * y, at[1] + s * x + c * y, z)
    return out


def test_facing_follows_the_labels():
    sk = walker(0.0)
    assert np.allclose(facing(sk[None]), [[1, 0, 0]], atol=1e-9)
    assert np.allclose(facing(flip_left_right(sk)[None]), [[-1, 0, 0]], atol=1e-9)
    assert np.allclose(facing(walker(np.pi / 2)[None]), [[0, 1, 0]], atol=1e-9)


def test_every_term_changes_sign_with_the_labels():
    sk = walker(0.3)[None]
    v = np.array([[1.2, 0.4, 0.0]])
    t = evidence_terms(sk, v, np.array([0.8]))
    tf = evidence_terms(flip_left_right(sk), v, np.array([-0.8]))
    assert np.all(t[0, 1:] > 0)
    assert np.allclose(t, -tf)


def test_a_mirrored_frame_in_a_walk_is_relabelled_exactly():
    check = MirrorCheck()
    v = np.array([[1.5, 0.0, 0.0]])
    conf = np.linspace(0.1, 0.9, 15)[None]
    for k in range(4):
        j, c, fl = check.apply([7], walker(0.0, (0.3 * k, 0))[None], conf, v, np.array([True]))
        assert not fl[0] and np.array_equal(j[0], walker(0.0, (0.3 * k, 0)))
    good = walker(0.0, (1.2, 0))
    j, c, fl = check.apply([7], flip_left_right(good)[None], flip_left_right(conf[..., None])[..., 0], v,
                           np.array([True]))
    assert fl[0]
    assert np.allclose(j[0], good) and np.allclose(c, conf)


def test_a_player_turning_round_is_not_relabelled():
    check = MirrorCheck()
    v = np.array([[1.0, 0.0, 0.0]])
    for _ in range(3):
        check.apply([3], walker(0.0)[None], np.ones((1, 15)), v, np.array([True]))
    # a fast turn, 120 degrees in one frame, the track's velocity lagging: its own body (knees, elbows,
    # nose) outweighs the history and travel terms (a 180-degree turn within one frame would not)
    turned = walker(2 * np.pi / 3)
    j, _, fl = check.apply([3], turned[None], np.ones((1, 15)), v, np.array([True]))
    assert not fl[0] and np.array_equal(j[0], turned)


def test_players_left_out_and_unplaced_skeletons_are_untouched():
    check = MirrorCheck()
    v = np.array([[1.5, 0.0, 0.0]] * 2)
    for _ in range(3):
        check.apply([1, 2], np.stack([walker(), walker()]), np.ones((2, 15)), v, np.array([True, True]))
    bad = flip_left_right(walker())
    nan = bad.copy()
    nan[J["l_wrist"]] = np.nan
    j, _, fl = check.apply([1, 2], np.stack([bad, nan]), np.ones((2, 15)), v, np.array([False, True]))
    assert not fl.any()
    assert np.array_equal(j[0], bad) and np.array_equal(j[1], nan, equal_nan=True)


def test_unmirror_samples_goes_frame_by_frame_per_player():
    frames = np.repeat(np.arange(5), 2)
    keys = np.tile([10, 20], 5)
    centres = np.stack([np.where(keys == 10, 0.3 * frames, -0.3 * frames), np.zeros(10), np.zeros(10)], 1)
    joints = np.stack([walker(0.0 if k == 10 else np.pi, (c[0], 0)) for k, c in zip(keys, centres, strict=True)])
    truth = joints.copy()
    joints[7] = flip_left_right(joints[7])  # player 20, frame 3
    order = np.random.default_rng(0).permutation(10)  # the samples' order does not matter
    j, c, fl = unmirror_samples(joints[order], np.ones((10, 15)), keys[order], frames[order], centres[order], 5.0)
    assert fl.sum() == 1 and order[np.flatnonzero(fl)[0]] == 7
    assert np.allclose(j, truth[order])


def test_the_2d_flip_fix_tells_a_whole_body_mirror_by_the_knees(rig, project_all):
    from perception.pose.pose2d_flips import resolve_left_right

    body = walker(0.7, (1.0, 2.0))
    c, s = np.cos(0.7), np.sin(0.7)
    body[J["nose"]] = body[J["neck"]] + [-0.03 * c, -0.03 * s, 0.15]  # a back-facing head: the nose behind
    clean = project_all(rig, body[None]).astype(np.float64)[0]
    mirrored = flip_left_right(clean)  # the same mirror in every view
    fixed, flipped = resolve_left_right(mirrored, rig.cameras)
    assert flipped.all() and np.allclose(fixed, clean)
    kept, none = resolve_left_right(mirrored, rig.cameras, facing_check="nose")
    assert not none.any() and np.allclose(kept, mirrored)


def test_the_check_runs_by_default_only_where_a_real_estimator_makes_the_2d():
    import pytest

    from perception.errors import ConfigError
    from perception.pose.config import PoseConfig, mirror_check_enabled

    assert not mirror_check_enabled(PoseConfig())  # the frame's own 2D (the simulated detector, files)
    assert mirror_check_enabled(PoseConfig(pose2d_source="mediapipe"))
    assert mirror_check_enabled(PoseConfig(mirror_check="on"))
    assert not mirror_check_enabled(PoseConfig(mirror_check="off", pose2d_source="mediapipe"))
    with pytest.raises(ConfigError, match="pose.mirror_check"):
        mirror_check_enabled(PoseConfig(mirror_check="yes"))
